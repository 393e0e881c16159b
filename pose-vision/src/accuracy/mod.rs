//! The detector's accuracy measured on rendered frames: the target rendered at seeded poses
//! under three imaging conditions, detected by one or more detector configurations, and each
//! detection scored against the renderer's truth ([`crate::render::score`]); then the pose
//! estimated from the detections by three paths ([`PosePath`]) and scored against the true
//! pose, so that what the corners' errors cost the pose is measured too.
//!
//! The poses are ours, chosen to cover what a camera watching the paper's target sees: roll
//! 180 ± 30° (the target's +z face toward the camera), pitch ± 30°, any yaw, the target's
//! centre within ± 100 mm across and ± 75 mm down of the optical axis, at a distance drawn
//! uniformly from [`StudyParams::distance_mm`]. Frame `k` is clean when `k % 3 == 0`, has
//! Gaussian noise of σ = 3 gray levels when `k % 3 == 1`, and a blur of σ = 0.6 px with noise
//! of σ = 2 when `k % 3 == 2` ([`Condition`]).
//!
//! ```
//! use pose_vision::accuracy::{StudyParams, measure_accuracy};
//! use pose_vision::{Camera, DetectorParams, Target};
//! let study = StudyParams { frames: 3, ..StudyParams::default() };
//! let reports = measure_accuracy(
//!     &Target::paper(),
//!     &Camera::bench_640x480(),
//!     &study,
//!     &[DetectorParams::default()],
//! )?;
//! let total = reports[0].total();
//! assert_eq!(total.frames, 3);
//! assert_eq!(total.misread, 0);
//! # Ok::<(), pose_vision::VisionError>(())
//! ```

mod study;
mod tally;

use crate::aruco::DICT_4X4_100;
use crate::camera::Camera;
use crate::detect::{DetectedMarker, Detector, DetectorParams};
use crate::error::{Result, VisionError};
use crate::frame::FrameSolver;
use crate::pnp::PnpParams;
use crate::render::{Verdict, marker_size_px, render, score};
use crate::target::Target;
use serde::Serialize;

pub use study::{Condition, StudyFrame, StudyParams, study_frames};
pub use tally::{PoseErrors, PosePath, Tally};

/// At most this many frames a study (some 100 minutes of rendering on two cores: 150 frames
/// take about 1.5 minutes).
pub const MAX_FRAMES: usize = 10_000;

/// A corner farther than this from its true position (px) counts as off.
pub const OFF_PX: f64 = 0.5;

/// A corner farther than this from its true position (px) counts as grossly off: the
/// refinement latched onto another edge.
pub const GROSS_PX: f64 = 4.0;

/// A listed marker at least this large in the image ([`marker_size_px`]: its shortest side
/// and smallest height) counts as resolved, three pixels a cell: the detector should read
/// every one. (OpenCV's default gates pass markers of a few pixels, but cells of a pixel or
/// two are not read reliably by it or by ours.)
pub const RESOLVED_PX: f64 = 18.0;

/// Fewest markers a frame's pose is estimated from, as in `examples/pixels_to_pose.rs` (one
/// marker alone can give either of two mirrored poses; `sins pose` asks for 1 by default).
pub const MIN_MARKERS: usize = 2;

/// One detector configuration's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyReport {
    /// The configuration.
    pub detector: DetectorParams,
    /// The tallies of the frames of each condition, in [`Condition::ALL`]'s order.
    pub by_condition: [Tally; 3],
}

impl AccuracyReport {
    /// The tally of every frame.
    pub fn total(&self) -> Tally {
        let mut total = Tally::default();
        for tally in &self.by_condition {
            total.add(tally);
        }
        total
    }
}

/// The two configurations the README's figures compare: the default detector and the one
/// decimated by 2.
pub fn default_and_decimated() -> [DetectorParams; 2] {
    [
        DetectorParams::default(),
        DetectorParams {
            decimation: 2,
            ..DetectorParams::default()
        },
    ]
}

/// Renders the frames of `study` (`target` seen by `camera`, markers of DICT_4X4_100), runs
/// each of `detectors` on each, scores the detections, and estimates and scores the pose by
/// each [`PosePath`].
///
/// Each frame is rendered once and detected by every configuration in turn, so the reports
/// compare the configurations on the same images.
///
/// # Errors
/// As [`StudyParams::check`], [`Detector::new`], [`render`] and [`FrameSolver::new`].
pub fn measure_accuracy(
    target: &Target,
    camera: &Camera,
    study: &StudyParams,
    detectors: &[DetectorParams],
) -> Result<Vec<AccuracyReport>> {
    let frames = study_frames(study)?;
    let pnp = || PnpParams::default().check().map_err(VisionError::from);
    let solver = |params: &DetectorParams, rule: bool| -> Result<FrameSolver> {
        let detector = Detector::new(&DICT_4X4_100, params.clone())?;
        let frames = FrameSolver::new(detector, target.clone(), *camera, pnp()?, MIN_MARKERS)?;
        if rule {
            Ok(frames)
        } else {
            frames.with_outlier_rule(None)
        }
    };
    // Per configuration: the frame solver with the outlier rule (which also detects), and one
    // without it.
    let mut runs = detectors
        .iter()
        .map(|params| Ok((solver(params, true)?, solver(params, false)?)))
        .collect::<Result<Vec<_>>>()?;
    let mut reports: Vec<AccuracyReport> = detectors
        .iter()
        .map(|params| AccuracyReport {
            detector: params.clone(),
            by_condition: Default::default(),
        })
        .collect();
    for (k, frame) in frames.iter().enumerate() {
        let params = frame.condition.render_params(frame.noise_seed);
        let rendered = render(target, &DICT_4X4_100, camera, &frame.pose, &params)?;
        for ((with_rule, without_rule), report) in runs.iter_mut().zip(&mut reports) {
            let result = with_rule.solve(&rendered.image)?;
            let tally = &mut report.by_condition[k % 3];
            tally.frames += 1;
            tally.listed += rendered.markers.len();
            tally.listed_resolved += rendered
                .markers
                .iter()
                .filter(|m| marker_size_px(&m.corners) >= RESOLVED_PX)
                .count();
            tally.detect_seconds += result.detect_seconds;
            let scored = score(&result.detected, &rendered, target, camera, &frame.pose);
            for s in &scored {
                tally.count(&s.verdict);
            }
            let whole: Vec<DetectedMarker> = result
                .detected
                .iter()
                .zip(&scored)
                .filter(|(_, s)| matches!(s.verdict, Verdict::Whole { .. }))
                .map(|(m, _)| m.clone())
                .collect();
            let poses = [
                result.pose,
                without_rule
                    .solve_detected(&rendered.image, result.detected)
                    .pose,
                without_rule.solve_detected(&rendered.image, whole).pose,
            ];
            if let [Ok(a), Ok(b), Ok(c)] = &poses {
                for (errors, estimate) in tally.pose.iter_mut().zip([a, b, c]) {
                    let pose = &estimate.pose;
                    errors
                        .translation_mm
                        .push((pose.translation - frame.pose.translation).norm());
                    errors
                        .rotation_deg
                        .push(pose.angular_distance_deg(&frame.pose));
                }
            }
        }
    }
    Ok(reports)
}
