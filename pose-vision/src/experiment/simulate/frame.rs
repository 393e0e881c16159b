//! What a simulated frame holds: the markers imaged, the view, the estimate or why it is
//! missing, and the data-set row.

use nalgebra::Vector2;
use serde::Serialize;

use crate::experiment::iso9283::TestPoint;
use crate::experiment::trajectory::Sample;
use crate::pnp::PnpResult;
use crate::pose::Pose;

/// A detected marker in the image.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagedMarker {
    /// Index into the target's markers.
    pub index: usize,
    /// Its dictionary id.
    pub id: u32,
    /// The detected corners TL, TR, BR, BL (px): the true projection plus corner noise.
    pub corners_px: [Vector2<f64>; 4],
    /// The true projection's shortest side (px).
    pub side_px: f64,
}

/// What the camera sees in a frame (stage 2).
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The flange when the image is taken (`t + time_offset_s`).
    pub image_sample: Sample,
    /// The true target's pose in the true camera frame then.
    pub target_in_camera: Pose,
    /// The markers found, in marker order.
    pub markers: Vec<ImagedMarker>,
    /// Distinct non-parallel planes among them.
    pub planes: usize,
}

/// Why a frame has no estimate.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum Missing {
    /// Fewer markers detected than `pnp.min_markers`.
    #[error("{seen} markers detected, {needed} needed")]
    TooFewMarkers {
        /// Markers detected.
        seen: usize,
        /// The scenario's minimum.
        needed: usize,
    },
    /// PnP failed; its message.
    #[error("PnP failed: {0}")]
    Pnp(String),
    /// PnP's pose does not explain the image: its reprojection RMSE is above
    /// `pnp.max_rmse_px` (a wrong local minimum).
    #[error("reprojection RMSE {rmse_px:.3} px above the limit {limit_px} px")]
    Residual {
        /// The pose's RMSE (px).
        rmse_px: f64,
        /// The scenario's limit (px).
        limit_px: f64,
    },
    /// The estimate is within the gimbal-lock tolerance of pitch ±90° relative to the
    /// reference, so it has no roll/pitch/yaw.
    #[error("estimate at gimbal lock: {0}")]
    GimbalLock(String),
}

impl Missing {
    /// A short name of the reason's kind, for counts.
    pub fn kind(&self) -> &'static str {
        match self {
            Missing::TooFewMarkers { .. } => "too few markers",
            Missing::Pnp(_) => "PnP failed",
            Missing::Residual { .. } => "reprojection error",
            Missing::GimbalLock(_) => "gimbal lock",
        }
    }
}

/// The camera's estimate of a frame (stage 3).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// PnP's result: the target's pose in the camera frame as the nominal camera sees it.
    pub pnp: PnpResult,
    /// Whether LM started from the mirrored pose of a single-plane view.
    pub flipped_start: bool,
}

/// One synchronised sample of the data set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Sample index in the run.
    pub index: usize,
    /// Time (s).
    pub t: f64,
    /// Trajectory index, 0–15.
    pub trajectory: usize,
    /// The test point while stopped at it.
    pub stop: Option<TestPoint>,
    /// Markers detected.
    pub visible_markers: usize,
    /// Distinct non-parallel planes among them.
    pub planes: usize,
    /// Whether LM started from a single-plane view's mirrored pose.
    pub flipped_start: bool,
    /// x: the camera's estimate of the probe pose in the tracker's user frame, `[Tx, Ty, Tz]`
    /// mm and `[roll, pitch, yaw]` degrees about the reference orientation ([`crate::experiment::row`]).
    pub estimate: Option<[f64; 6]>,
    /// y: the tracker's measurement of the same.
    pub truth: [f64; 6],
    /// PnP's reprojection RMSE (px).
    pub rmse_px: Option<f64>,
    /// Why there is no estimate.
    pub missing: Option<Missing>,
}
