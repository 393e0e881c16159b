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

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::aruco::DICT_4X4_100;
use crate::camera::Camera;
use crate::detect::{DetectedMarker, Detector, DetectorParams};
use crate::error::{Result, VisionError};
use crate::frame::FrameSolver;
use crate::pnp::PnpParams;
use crate::pose::Pose;
use crate::render::{RenderParams, Verdict, marker_size_px, render, score};
use crate::target::Target;

/// At most this many frames a study (about 3 minutes of rendering on two cores).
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

/// Fewest markers a frame's pose is estimated from (as `sins pose` asks by default).
pub const MIN_MARKERS: usize = 2;

/// What the study renders.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyParams {
    /// Frames rendered (1 to [`MAX_FRAMES`]).
    pub frames: usize,
    /// Seed of the poses and of each frame's noise.
    pub seed: u64,
    /// Range of the target's distance from the camera along the optical axis, mm.
    pub distance_mm: [f64; 2],
}

impl Default for StudyParams {
    fn default() -> Self {
        Self {
            frames: 150,
            seed: 7,
            distance_mm: [500.0, 2000.0],
        }
    }
}

impl StudyParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `frames` or `distance_mm`.
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(VisionError::invalid(
                "frames",
                self.frames,
                format!("1 to {MAX_FRAMES}"),
            ));
        }
        let [near, far] = self.distance_mm;
        if !(near.is_finite() && far.is_finite() && 0.0 < near && near <= far) {
            return Err(VisionError::invalid(
                "distance_mm",
                format!("{near}–{far} mm"),
                "a finite range 0 < near ≤ far, e.g. 500–2000 mm",
            ));
        }
        Ok(())
    }
}

/// The imaging condition of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Condition {
    /// The renderer's defaults: 4 × 4 supersampling, no blur, no noise.
    Clean,
    /// Gaussian noise of σ = 3 gray levels.
    Noisy,
    /// A blur of σ = 0.6 px, then noise of σ = 2 gray levels.
    Blurred,
}

impl Condition {
    /// The three conditions, in the order frames cycle through them.
    pub const ALL: [Condition; 3] = [Condition::Clean, Condition::Noisy, Condition::Blurred];

    /// The render parameters of this condition, the noise seeded by `seed`.
    pub fn render_params(self, seed: u64) -> RenderParams {
        let (blur_sigma_px, noise_sigma) = match self {
            Condition::Clean => (0.0, 0.0),
            Condition::Noisy => (0.0, 3.0),
            Condition::Blurred => (0.6, 2.0),
        };
        RenderParams {
            blur_sigma_px,
            noise_sigma,
            seed,
            ..RenderParams::default()
        }
    }
}

/// One frame of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFrame {
    /// The target's pose in the camera frame.
    pub pose: Pose,
    /// How it is imaged.
    pub condition: Condition,
    /// The seed of its noise.
    pub noise_seed: u64,
}

/// The frames of `study`, in order (deterministic for its seed).
///
/// # Errors
/// As [`StudyParams::check`].
pub fn study_frames(study: &StudyParams) -> Result<Vec<StudyFrame>> {
    study.check()?;
    let mut rng = ChaCha8Rng::seed_from_u64(study.seed);
    let [near, far] = study.distance_mm;
    Ok((0..study.frames)
        .map(|k| {
            let roll = 180.0 + rng.random_range(-30.0..=30.0);
            let pitch = rng.random_range(-30.0..=30.0);
            let yaw = rng.random_range(0.0..360.0);
            let position = Vector3::new(
                rng.random_range(-100.0..=100.0),
                rng.random_range(-75.0..=75.0),
                rng.random_range(near..=far),
            );
            StudyFrame {
                pose: Pose::from_rpy_deg(roll, pitch, yaw, &position),
                condition: Condition::ALL[k % 3],
                noise_seed: rng.random(),
            }
        })
        .collect())
}

/// How a frame's pose is estimated from its detections (PnP with the true camera and
/// target, [`PnpParams::default`], at least [`MIN_MARKERS`] markers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PosePath {
    /// Every marker detected, those out of line with the others left out
    /// ([`crate::frame::OutlierRule`]'s default): the frame solver's path, `sins pose`'s.
    OutlierRule,
    /// Every marker detected, none left out: OpenCV's pipeline.
    AllMarkers,
    /// Only the detections of markers the renderer shows whole, none left out: what a
    /// detector that skipped every partly hidden marker would give.
    WholeMarkers,
}

impl PosePath {
    /// The three paths, in the order of [`Tally::pose`].
    pub const ALL: [PosePath; 3] = [
        PosePath::OutlierRule,
        PosePath::AllMarkers,
        PosePath::WholeMarkers,
    ];
}

/// The pose errors of a set of frames, one entry per frame, in frame order.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PoseErrors {
    /// Distance of the estimated position from the true one, mm.
    pub translation_mm: Vec<f64>,
    /// Angle between the estimated and the true rotation, degrees.
    pub rotation_deg: Vec<f64>,
}

impl PoseErrors {
    /// The `q`-quantile (0 to 1, nearest rank) of the position errors, mm; NaN when empty.
    pub fn translation_quantile_mm(&self, q: f64) -> f64 {
        quantile(&self.translation_mm, q)
    }

    /// The `q`-quantile (0 to 1, nearest rank) of the rotation errors, degrees; NaN when
    /// empty.
    pub fn rotation_quantile_deg(&self, q: f64) -> f64 {
        quantile(&self.rotation_deg, q)
    }
}

/// The nearest-rank `q`-quantile of `values` (NaN when empty).
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * sorted.len() as f64).ceil() as usize;
    sorted
        .get(rank.saturating_sub(1))
        .copied()
        .unwrap_or(f64::NAN)
}

/// Counts and sums over a set of frames.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    /// Frames rendered.
    pub frames: usize,
    /// Markers the renderer lists (shown whole).
    pub listed: usize,
    /// Of those, the ones detected.
    pub found: usize,
    /// Listed markers of at least [`RESOLVED_PX`] ([`marker_size_px`]).
    pub listed_resolved: usize,
    /// Of those, the ones detected.
    pub found_resolved: usize,
    /// Sum of the found markers' corner errors, px.
    pub corner_error_sum_px: f64,
    /// Sum of the corner errors of the found markers of at least [`RESOLVED_PX`], px.
    pub resolved_error_sum_px: f64,
    /// The largest corner error of a found marker, px.
    pub max_corner_error_px: f64,
    /// Corners of found markers more than [`OFF_PX`] off.
    pub corners_off: usize,
    /// Corners of found markers more than [`GROSS_PX`] off.
    pub corners_gross: usize,
    /// Markers detected that the renderer shows only in part ([`Verdict::InPart`]).
    pub in_part: usize,
    /// Of those, the ones with a corner more than [`OFF_PX`] off.
    pub in_part_off: usize,
    /// Detections that are misreads ([`Verdict::Misread`]).
    pub misread: usize,
    /// Time spent detecting, s (the calls alone, one after another on one thread).
    pub detect_seconds: f64,
    /// The pose errors of each [`PosePath`] (in [`PosePath::ALL`]'s order), over the frames
    /// that all three paths could pose, so that they compare on the same frames.
    pub pose: [PoseErrors; 3],
}

impl Tally {
    /// The mean corner error of the found markers, px (NaN when none was found).
    pub fn mean_corner_error_px(&self) -> f64 {
        self.corner_error_sum_px / (4 * self.found) as f64
    }

    /// The mean corner error of the found markers of at least [`RESOLVED_PX`], px (NaN when
    /// none was found).
    pub fn mean_resolved_error_px(&self) -> f64 {
        self.resolved_error_sum_px / (4 * self.found_resolved) as f64
    }

    /// The share of the listed markers found (NaN when none was listed).
    pub fn recall(&self) -> f64 {
        self.found as f64 / self.listed as f64
    }

    /// The share of the resolved listed markers found (NaN when none was listed).
    pub fn recall_resolved(&self) -> f64 {
        self.found_resolved as f64 / self.listed_resolved as f64
    }

    /// The mean time of a detection call, ms.
    pub fn mean_detect_ms(&self) -> f64 {
        1e3 * self.detect_seconds / self.frames as f64
    }

    /// Adds `other`'s counts and sums to these.
    pub fn add(&mut self, other: &Tally) {
        self.frames += other.frames;
        self.listed += other.listed;
        self.found += other.found;
        self.listed_resolved += other.listed_resolved;
        self.found_resolved += other.found_resolved;
        self.corner_error_sum_px += other.corner_error_sum_px;
        self.resolved_error_sum_px += other.resolved_error_sum_px;
        self.max_corner_error_px = self.max_corner_error_px.max(other.max_corner_error_px);
        self.corners_off += other.corners_off;
        self.corners_gross += other.corners_gross;
        self.in_part += other.in_part;
        self.in_part_off += other.in_part_off;
        self.misread += other.misread;
        self.detect_seconds += other.detect_seconds;
        for (mine, theirs) in self.pose.iter_mut().zip(&other.pose) {
            mine.translation_mm.extend(&theirs.translation_mm);
            mine.rotation_deg.extend(&theirs.rotation_deg);
        }
    }

    /// Counts one verdict.
    fn count(&mut self, verdict: &Verdict) {
        match verdict {
            Verdict::Whole { errors_px, size_px } => {
                self.found += 1;
                let resolved = *size_px >= RESOLVED_PX;
                self.found_resolved += usize::from(resolved);
                for &e in errors_px {
                    if resolved {
                        self.resolved_error_sum_px += e;
                    }
                    self.corner_error_sum_px += e;
                    self.max_corner_error_px = self.max_corner_error_px.max(e);
                    self.corners_off += usize::from(e > OFF_PX);
                    self.corners_gross += usize::from(e > GROSS_PX);
                }
            }
            Verdict::InPart { worst_error_px } => {
                self.in_part += 1;
                self.in_part_off += usize::from(*worst_error_px > OFF_PX);
            }
            Verdict::Misread => self.misread += 1,
        }
    }
}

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
                without_rule.solve_detected(result.detected).pose,
                without_rule.solve_detected(whole).pose,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_follow_the_seed_and_cycle_through_the_conditions() {
        let study = StudyParams {
            frames: 7,
            ..StudyParams::default()
        };
        let a = study_frames(&study).unwrap();
        assert_eq!(a, study_frames(&study).unwrap());
        let other = study_frames(&StudyParams {
            seed: 8,
            ..study.clone()
        })
        .unwrap();
        assert_ne!(a[0].pose, other[0].pose);
        let conditions: Vec<Condition> = a.iter().map(|f| f.condition).collect();
        assert_eq!(
            conditions[..4],
            [
                Condition::Clean,
                Condition::Noisy,
                Condition::Blurred,
                Condition::Clean
            ]
        );
        for f in &a {
            let z = f.pose.translation.z;
            assert!((500.0..=2000.0).contains(&z), "{z}");
        }
    }

    #[test]
    fn bad_study_parameters_are_named() {
        for (study, name) in [
            (
                StudyParams {
                    frames: 0,
                    ..StudyParams::default()
                },
                "frames",
            ),
            (
                StudyParams {
                    frames: MAX_FRAMES + 1,
                    ..StudyParams::default()
                },
                "frames",
            ),
            (
                StudyParams {
                    distance_mm: [0.0, 10.0],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
            (
                StudyParams {
                    distance_mm: [900.0, 800.0],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
            (
                StudyParams {
                    distance_mm: [1.0, f64::INFINITY],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
        ] {
            let err = study_frames(&study).unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
    }

    #[test]
    fn tallies_add_up_to_the_total() {
        let a = Tally {
            frames: 2,
            listed: 10,
            found: 8,
            corner_error_sum_px: 3.2,
            max_corner_error_px: 0.4,
            misread: 1,
            ..Tally::default()
        };
        let b = Tally {
            frames: 1,
            listed: 4,
            found: 4,
            corner_error_sum_px: 0.8,
            max_corner_error_px: 0.9,
            corners_off: 1,
            ..Tally::default()
        };
        let report = AccuracyReport {
            detector: DetectorParams::default(),
            by_condition: [a, b, Tally::default()],
        };
        let total = report.total();
        assert_eq!(
            (
                total.frames,
                total.listed,
                total.found,
                total.misread,
                total.corners_off
            ),
            (3, 14, 12, 1, 1)
        );
        assert!((total.mean_corner_error_px() - 4.0 / 48.0).abs() < 1e-15);
        assert_eq!(total.max_corner_error_px, 0.9);
        assert!((total.recall() - 12.0 / 14.0).abs() < 1e-15);
    }

    #[test]
    fn pose_errors_merge_and_give_nearest_rank_quantiles() {
        let errors = |mm: &[f64]| PoseErrors {
            translation_mm: mm.to_vec(),
            rotation_deg: mm.iter().map(|v| v / 10.0).collect(),
        };
        let mut a = Tally::default();
        a.pose[1] = errors(&[4.0, 1.0]);
        let mut b = Tally::default();
        b.pose[1] = errors(&[3.0, 2.0, 5.0]);
        a.add(&b);
        let e = &a.pose[1];
        assert_eq!(e.translation_mm, [4.0, 1.0, 3.0, 2.0, 5.0]);
        assert_eq!(e.translation_quantile_mm(0.5), 3.0);
        assert_eq!(e.translation_quantile_mm(0.0), 1.0);
        assert_eq!(e.translation_quantile_mm(0.8), 4.0);
        assert_eq!(e.translation_quantile_mm(1.0), 5.0);
        assert!((e.rotation_quantile_deg(1.0) - 0.5).abs() < 1e-15);
        assert!(a.pose[0].translation_quantile_mm(0.5).is_nan());
    }
}
