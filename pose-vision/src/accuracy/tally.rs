//! What the study counts: the detections' verdicts, their corner errors and the poses'
//! errors, per set of frames.

use serde::Serialize;

use super::{GROSS_PX, OFF_PX, RESOLVED_PX};
use crate::render::Verdict;

/// How a frame's pose is estimated from its detections (PnP with the true camera and
/// target, [`crate::pnp::PnpParams::default`], at least [`super::MIN_MARKERS`] markers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PosePath {
    /// Every marker detected, those with a strip of their frame hidden and those out of line
    /// with the others left out ([`crate::frame::OutlierRule`]'s default): the frame solver's
    /// path, `sins pose`'s.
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
    /// Listed markers of at least [`RESOLVED_PX`] ([`crate::render::marker_size_px`]).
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
    pub(super) fn count(&mut self, verdict: &Verdict) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::AccuracyReport;
    use crate::detect::DetectorParams;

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
