//! A simulator of the paper's experiment, from the robot's motion up to the camera's pose
//! estimates, so that every table can be regenerated on any machine.
//!
//! # The pipeline
//! Each stage is a pure function of the previous one's output and of plain-data parameters
//! (serde), with its own tests:
//!
//! 1. **Trajectory** (here): time → the flange's pose and velocity in the robot's base frame,
//!    along 16 ISO 9283 trajectories with stops at the test points.
//! 2. Rig (to come): the frames of camera, laser tracker and camera target, nominal and true.
//! 3. Projection (to come): the target's visible marker corners into the camera's pixels.
//! 4. Corner noise (to come), then PnP with the nominal calibration ([`crate::pnp`]).
//! 5. Dataset (to come): the camera's estimate and the tracker's truth as one row per
//!    synchronised sample.
//!
//! Errors come out of this pipeline (a calibration that is off, noisy corners, a time offset
//! between camera and tracker), never added in pose space.
//!
//! # Frames and units
//! Positions in mm in the robot's **base frame**; the flange's orientation rotates flange-frame
//! vectors into the base frame; times in s from the start of the run; angles in radians inside
//! the geometry, degrees in parameters and reports.
//!
//! # This stage
//! - [`iso9283`]: the test box, its four diagonal planes, the test points P1–P5.
//! - [`path`]: lines and arcs, and the four path shapes through P1–P5.
//! - [`profile`]: the minimum-jerk motion profile of every move.
//! - [`orientation`]: the continuous orientation program about a facing orientation.
//! - [`trajectory`]: the run: parameters, the timeline, samples at any time, speeds.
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

pub mod errors;
pub mod field_of_view;
pub mod flip;
pub mod iso9283;
pub mod orientation;
pub mod path;
pub mod printed;
pub mod profile;
pub mod rig;
pub mod row;
pub mod stats;
pub mod trajectory;

pub use errors::{ErrorSources, Source};
pub use field_of_view::{FocalLimit, paper_camera, widest_focal_length};
pub use iso9283::{DiagonalPlane, TestBox, TestPlane, TestPoint};
pub use orientation::{OrientationParams, OrientationProgram};
pub use path::{PathShape, Segment, SegmentPath};
pub use rig::{Rig, RigParams};
pub use row::{COLUMNS, RowConvention};
pub use stats::AxisErrors;
pub use trajectory::{
    MotionSummary, Run, Sample, StopInfo, TrajectoryId, TrajectoryInfo, TrajectoryParams,
};
