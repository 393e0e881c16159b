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

pub mod iso9283;
pub mod orientation;
pub mod path;
pub mod profile;

pub use iso9283::{DiagonalPlane, TestBox, TestPlane, TestPoint};
pub use orientation::{OrientationParams, OrientationProgram};
pub use path::{PathShape, Segment, SegmentPath};
