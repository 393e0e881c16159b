//! A simulator of the paper's experiment, from the robot's motion up to the camera's pose
//! estimates, so that every table can be regenerated on any machine.
//!
//! # The pipeline
//! Each stage is a pure function of the previous one's output and of plain-data parameters
//! (serde), with its own tests:
//!
//! 1. **Trajectory** ([`trajectory`]): time → the flange's pose and velocity in the robot's
//!    base frame, along 16 ISO 9283 trajectories with stops at the test points.
//! 2. **Rig** ([`rig`]): the frames of camera, laser tracker, camera target and probe, as they
//!    are and as calibration believes them.
//! 3. **Image** ([`simulate::Simulator::view`]): the true target's visible markers
//!    ([`crate::seen_markers`] on the printed target, [`printed`]) projected through the true
//!    camera, plus corner noise.
//! 4. **Estimate** ([`simulate::Simulator::estimate`]): PnP with the nominal camera and the CAD
//!    target ([`crate::pnp`]), with pose flips on single-plane views ([`flip`]).
//! 5. **Rows** ([`row`]): the estimate through the nominal registration into the tracker's user
//!    frame (x), beside the tracker's noisy measurement (y), one per synchronised sample.
//!
//! Errors come out of this pipeline — a calibration that is off, a printed target that is not
//! its CAD model, registrations that are off, noisy corners, a time offset between camera and
//! tracker ([`errors`]) — and are never added in pose space. Everything is in a [`Scenario`]
//! (JSON); [`simulate()`] runs one, deterministically for a seed at any thread count.
//!
//! ```
//! use pose_vision::experiment::{Scenario, simulate};
//!
//! let sim = simulate(&Scenario::ideal(), 50, 7)?;
//! let (x, y) = sim.xy();
//! assert_eq!(x.len(), 50);
//! assert!(x.iter().zip(&y).all(|(a, b)| (a[2] - b[2]).abs() < 1e-6));
//! # Ok::<(), pose_vision::VisionError>(())
//! ```
//!
//! # Frames and units
//! Positions in mm in the robot's **base frame**; the flange's orientation rotates flange-frame
//! vectors into the base frame; times in s from the start of the run; angles in radians inside
//! the geometry, degrees in parameters and reports.
//!
//! # Modules
//! - [`iso9283`]: the test box, its four diagonal planes, the test points P1–P5.
//! - [`path`]: lines and arcs, and the four path shapes through P1–P5.
//! - [`profile`]: the minimum-jerk motion profile of every move.
//! - [`orientation`]: the continuous orientation program about a facing orientation.
//! - [`trajectory`]: the run: parameters, the timeline, samples at any time, speeds.
//! - [`rig`]: the frames, the camera's placement, the facing orientation.
//! - [`field_of_view`]: the paper camera's focal length, derived from the field of view.
//! - [`errors`]: every error source, with its default and why.
//! - [`printed`]: the target as designed and as printed.
//! - [`flip`]: the mirrored pose of a planar view.
//! - [`row`]: poses as the data set's six numbers; the column names.
//! - [`scenario`]: every parameter as one JSON document.
//! - [`mod@simulate`]: the frames, in parallel; the data set.
//! - [`stats`]: per-axis MAE and standard deviation of the estimate's error.
//! - [`budget`]: each error source alone, for the error budget.
//!
//! The trajectory alone:
//!
//! ```
//! use nalgebra::Rotation3;
//! use pose_vision::experiment::{Run, TestPoint, TrajectoryParams};
//!
//! // The paper's run, the flange facing the base's axes.
//! let run = Run::new(&TrajectoryParams::default(), &Rotation3::identity())?;
//! let samples: Vec<_> = run.samples().collect();
//! assert_eq!(samples.len(), 63_551);
//! // 16 trajectories × 5 stops × 5 s at ≈ 10 Hz.
//! let stopped = samples.iter().filter(|s| s.stop.is_some()).count();
//! assert!((4000..=4080).contains(&stopped));
//! let at_p4 = samples.iter().find(|s| s.stop == Some(TestPoint::P4)).unwrap();
//! assert_eq!(at_p4.velocity_mm_s.norm(), 0.0);
//! # Ok::<(), pose_vision::VisionError>(())
//! ```

pub mod budget;
pub mod errors;
pub mod field_of_view;
pub mod flip;
pub mod imaging;
pub mod iso9283;
pub mod orientation;
pub mod path;
pub mod printed;
pub mod profile;
pub mod rig;
pub mod row;
pub mod scenario;
pub mod simulate;
pub mod stats;
pub mod trajectory;

pub use budget::{SourceEffect, source_effects};
pub use errors::{ErrorSources, Source};
pub use field_of_view::{FocalLimit, paper_camera, widest_focal_length};
pub use iso9283::{DiagonalPlane, TestBox, TestPlane, TestPoint};
pub use orientation::{OrientationParams, OrientationProgram};
pub use path::{PathShape, Segment, SegmentPath};
pub use rig::{Rig, RigParams};
pub use row::{COLUMNS, RowConvention};
pub use scenario::{PnpSettings, Scenario};
pub use simulate::{Frame, Missing, Simulation, Simulator, simulate};
pub use stats::AxisErrors;
pub use trajectory::{
    MotionSummary, Run, Sample, StopInfo, TrajectoryId, TrajectoryInfo, TrajectoryParams,
};
