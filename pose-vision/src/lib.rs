//! The vision side of SINS: the camera that produces the pose estimates X that the sparse model
//! corrects.
//!
//! - [`pose`]: [`Pose`] with the one convention of the workspace, `p_cam = R·p_obj + t`, and
//!   conversions between rotation matrix, Rodrigues vector, unit quaternion and roll/pitch/yaw
//!   in degrees (Z-Y-X, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`), with gimbal lock reported.
//! - [`aruco`]: OpenCV's DICT_4X4_100, bit-identical, decoding by its error-correction rule, and
//!   marker images pixel-identical to its `generateImageMarker`; [`image`]: [`GrayImage`].
//! - [`camera`]: [`Camera`], a pinhole with OpenCV's Brown–Conrady distortion, pixel-centre
//!   coordinates, projection with analytic Jacobians, undistortion, JSON.
//! - [`detect`]: an ArUco detector with OpenCV's pipeline and defaults, sub-pixel corners
//!   ([`Detector`]).
//! - [`accuracy`]: the detector measured on rendered frames at seeded poses, each detection
//!   scored against the renderer's truth (corner errors, markers read in part, misreads).
//! - [`detectability`]: which markers OpenCV's ArUco detector finds in an image, by its geometric
//!   gates ([`DetectionRule`]).
//! - [`frame`]: one image to the target's pose: detection, markers matched to the target by id,
//!   PnP ([`frame::FrameSolver`]).
//! - [`render`]: the grayscale image of the target at a pose through the camera model, by
//!   supersampled ray casting (wedges included), with the true image position of every visible
//!   corner; gain, lighting gradient, blur, noise and textured backdrops; marker-free clutter
//!   images for detector tests; detections scored against its truth ([`render::score`]).
//! - [`sheet`]: print-ready SVG sheets of the target's faces at true scale in mm.
//! - [`target`]: the paper's camera target (5 faces × 8 DICT_4X4_100 markers, 4 of them on 60°
//!   facets) built by code, and [`TargetBuilder`] for other designs.
//! - [`visibility`]: the sweep that checks the paper's claim that every direction within 90° of
//!   the target's axis, at 1–3 m, shows markers on two non-parallel planes — a table over
//!   distance and focal length, with the detector gate that makes it fail where it does.
//!
//! Units: mm and degrees at file and CLI boundaries, radians inside the geometry.
#![warn(missing_docs)]

pub mod accuracy;
pub mod aruco;
pub mod camera;
pub mod detect;
pub mod detectability;
pub mod error;
pub mod experiment;
pub mod frame;
pub mod image;
pub mod pnp;
pub mod pose;
pub mod render;
pub mod sheet;
pub mod target;
pub mod visibility;

pub use aruco::{Bits4x4, DICT_4X4_100, Dictionary};
pub use camera::{Camera, ParamProjector, Projection};
pub use detect::{DetectedMarker, Detector, DetectorParams};
pub use detectability::{DetectionRule, Gate, SeenMarker, judge_markers, seen_markers};
pub use error::{Result, VisionError};
pub use image::GrayImage;
pub use pnp::{PnpError, PnpParams, PnpResult, PnpSolver, solve_pnp};
pub use pose::Pose;
pub use target::{Face, Marker, Target, TargetBuilder};
pub use visibility::{
    MeasureParams, VisibilityParams, VisibilityReport, analyse as analyse_visibility,
    analyse_measured as analyse_visibility_measured,
};
