//! Markers whose corners disagree with the pose the others give, left out of PnP.
//!
//! Two kinds of marker are read with the right id but corners a pixel or two off, while the
//! others' come out within a few hundredths of a pixel on rendered frames: one seen within some
//! 20° of edge-on (its sides 8–10 px across the slant), and one with an edge of its border
//! behind an edge of the body. Least squares takes every corner at its word, so four such
//! markers put a head-on pose 3.9 mm off where the others alone give a few hundredths. After the
//! first solve each marker's reprojection error is set against the markers' lower quartile; the
//! worst one, if far above it, is left out and the pose refined from where it stands, until
//! none is.

use nalgebra::{Vector2, Vector3};

use crate::camera::Camera;
use crate::detect::HiddenStrip;
use crate::error::{Result, VisionError};
use crate::pnp::{PnpResult, PnpSolver};

/// When a marker's corners are taken to disagree with the pose: its root-mean-square
/// reprojection error (px, over its four corners) is above both `factor` times the markers'
/// lower quartile and `floor_px`. The quartile rather than the median: the bad markers pull the
/// first pose toward them, which raises the others' errors — four of eleven (the head-on view)
/// raised the median to 0.43 px against their 1.0 px, the lower quartile only to 0.22.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierRule {
    /// Times the lower quartile of the markers' errors (default 3).
    pub factor: f64,
    /// Pixels below which no marker is left out, however small the lower quartile (default
    /// 0.2 px). It only matters on clean images: with the 0.1–0.3 px of noise a sub-pixel
    /// detector leaves on real ones, 3 × the quartile is the larger. At 0.5 px it kept small
    /// markers read in part (two corners 0.5–0.8 px off): on the accuracy study's 150 frames
    /// the 95th percentile of the position error was 2.39 mm, against 1.52 mm with 0.2 px
    /// (median 0.163 → 0.139 mm; on another 150 frames, seed 11: 1.36 → 1.24 mm, median
    /// 0.197 → 0.168 mm).
    pub floor_px: f64,
    /// Fewest markers kept (default 3): with fewer, the quartile says nothing.
    pub min_kept: usize,
    /// A marker along one side of whose black frame a strip seems hidden
    /// ([`crate::detect::hidden_strip`]: its corners then lie on the occluder's edge), wider
    /// than this fraction of a cell and than [`hidden_strip_px`](Self::hidden_strip_px), is
    /// left out before the first solve, if at least `min_kept` markers remain (default 0.1;
    /// infinite: never). On the accuracy study's 150 frames (default detector, before the
    /// candidates were sorted by outline) the defaults
    /// flag 54 of the 63 markers read in part with a corner more than 0.5 px off and none of
    /// those within 0.5 px, and 16 of the 1264 whole markers, 14 of them with a corner more
    /// than 0.5 px off and none of the 528 well resolved (18 px and more). A marker image
    /// scaled by nearest neighbour to a size that is not a multiple of 6 px has a frame side up
    /// to a pixel narrower than a cell, and may be flagged too.
    pub hidden_strip_cells: f64,
    /// See [`hidden_strip_cells`](Self::hidden_strip_cells) (default 0.4 px).
    pub hidden_strip_px: f64,
}

impl Default for OutlierRule {
    fn default() -> Self {
        Self {
            factor: 3.0,
            floor_px: 0.2,
            min_kept: 3,
            hidden_strip_cells: 0.1,
            hidden_strip_px: 0.4,
        }
    }
}

impl OutlierRule {
    /// The rule, checked.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for a factor below 1, a negative or non-finite floor,
    /// fewer than 2 markers kept, or a negative or NaN frame tolerance.
    pub fn check(self) -> Result<Self> {
        if !(self.factor.is_finite() && self.factor >= 1.0) {
            return Err(VisionError::invalid(
                "factor",
                self.factor,
                "finite and ≥ 1 (times the lower quartile of the marker errors)",
            ));
        }
        if !(self.floor_px.is_finite() && self.floor_px >= 0.0) {
            return Err(VisionError::invalid(
                "floor_px",
                self.floor_px,
                "finite and ≥ 0 px",
            ));
        }
        for (name, value) in [
            ("hidden_strip_cells", self.hidden_strip_cells),
            ("hidden_strip_px", self.hidden_strip_px),
        ] {
            if value.is_nan() || value < 0.0 {
                return Err(VisionError::invalid(
                    name,
                    value,
                    "≥ 0 (infinite to never leave a marker out for its frame)",
                ));
            }
        }
        if self.min_kept < 2 {
            return Err(VisionError::invalid(
                "min_kept",
                self.min_kept,
                "at least 2 markers, for a quartile to compare with",
            ));
        }
        Ok(self)
    }
}

/// Whether `rule` leaves out a marker with `strip` of its frame hidden.
pub(super) fn is_hidden_in_part(rule: &OutlierRule, strip: HiddenStrip) -> bool {
    strip.width_px > rule.hidden_strip_px
        && strip.width_px > rule.hidden_strip_cells * strip.cell_px
}

/// The pose from `first` (PnP on the markers `kept`, four points each in `object` and `image`)
/// with the markers `rule` finds out of line left out, one at a time, the worst first; and the
/// positions (in marker order) of those left out, the ones not in `kept` among them.
pub(super) fn refine_without_outliers(
    solver: &PnpSolver,
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    first: PnpResult,
    rule: &OutlierRule,
    mut kept: Vec<usize>,
) -> (PnpResult, Vec<usize>) {
    let mut best = first;
    let mut left_out: Vec<usize> = (0..object.len() / 4)
        .filter(|m| !kept.contains(m))
        .collect();
    while kept.len() > rule.min_kept {
        let Some(errors) = marker_errors(camera, &best, object, image, &kept) else {
            break;
        };
        let mut sorted = errors.clone();
        sorted.sort_by(f64::total_cmp);
        let typical = sorted[sorted.len() / 4];
        let (worst, &error) = errors
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("markers are kept");
        if error <= (rule.factor * typical).max(rule.floor_px) {
            break;
        }
        let without: Vec<usize> = kept.iter().copied().filter(|&m| m != kept[worst]).collect();
        let (points, pixels) = (corners_of(object, &without), corners_of(image, &without));
        match solver.refine(camera, &points, &pixels, &best.pose) {
            Ok(refined) => {
                left_out.push(kept[worst]);
                kept = without;
                best = refined;
            }
            // The refinement failed from a pose the others accept: keep what there was.
            Err(_) => break,
        }
    }
    left_out.sort_unstable();
    (best, left_out)
}

/// The four corners of each of `markers`, in order, from every marker's corners `all`.
pub(super) fn corners_of<T: Copy>(all: &[T], markers: &[usize]) -> Vec<T> {
    markers
        .iter()
        .flat_map(|&m| all[4 * m..4 * m + 4].iter().copied())
        .collect()
}

/// Each kept marker's root-mean-square reprojection error (px) at `result`'s pose; `None` when
/// a corner cannot be projected.
fn marker_errors(
    camera: &Camera,
    result: &PnpResult,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    kept: &[usize],
) -> Option<Vec<f64>> {
    kept.iter()
        .map(|&m| {
            let mut sum = 0.0;
            for i in 4 * m..4 * m + 4 {
                sum += (camera.project(&result.pose, &object[i]).ok()? - image[i]).norm_squared();
            }
            Some((sum / 4.0).sqrt())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pnp::PnpParams;
    use crate::pose::Pose;
    use crate::target::Target;
    use nalgebra::Vector3;

    /// Every marker of `object` (four corners each).
    fn all(object: &[Vector3<f64>]) -> Vec<usize> {
        (0..object.len() / 4).collect()
    }

    /// The rule run from `first` on every marker: the refined pose and the markers left out.
    fn run(
        solver: &PnpSolver,
        camera: &Camera,
        (object, image): (&[Vector3<f64>], &[Vector2<f64>]),
        first: PnpResult,
        rule: &OutlierRule,
    ) -> (PnpResult, Vec<usize>) {
        refine_without_outliers(solver, camera, object, image, first, rule, all(object))
    }

    /// The paper target's corners of markers `ids` projected at `truth`, with a small
    /// deterministic jitter (a detector's), and `shift` px added to the last two corners of the
    /// markers in `bad`.
    fn pairs(
        camera: &Camera,
        truth: &Pose,
        ids: &[u32],
        bad: &[u32],
        shift: f64,
    ) -> (Vec<Vector3<f64>>, Vec<Vector2<f64>>) {
        let target = Target::paper();
        let (mut object, mut image) = (Vec::new(), Vec::new());
        for (k, &id) in ids.iter().enumerate() {
            let marker = target.markers().iter().find(|m| m.id == id).unwrap();
            for (c, corner) in marker.corners.iter().enumerate() {
                let jitter = 0.03 * (((7 * k + 3 * c) % 5) as f64 - 2.0);
                let mut p = camera.project(truth, corner).unwrap() + Vector2::new(jitter, -jitter);
                if bad.contains(&id) && c >= 2 {
                    p += Vector2::new(shift, 0.6 * shift);
                }
                object.push(*corner);
                image.push(p);
            }
        }
        (object, image)
    }

    fn setting() -> (Camera, Pose, PnpSolver) {
        let camera = Camera::ideal(800.0, 640, 480).unwrap();
        let truth = Pose::from_rpy_deg(170.0, 12.0, 20.0, &Vector3::new(30.0, -20.0, 900.0));
        (camera, truth, PnpParams::default().check().unwrap())
    }

    const IDS: [u32; 9] = [0, 1, 2, 3, 4, 6, 7, 13, 37];

    #[test]
    fn markers_two_pixels_off_are_left_out_and_the_pose_recovers() {
        let (camera, truth, solver) = setting();
        let (object, image) = pairs(&camera, &truth, &IDS, &[6, 13], 2.0);
        let first = solver.solve(&camera, &object, &image).unwrap();
        let rule = OutlierRule::default().check().unwrap();
        let (refined, left_out) = run(&solver, &camera, (&object, &image), first.clone(), &rule);
        assert_eq!(left_out, [5, 7], "positions of ids 6 and 13");
        let error = |r: &PnpResult| (r.pose.translation - truth.translation).norm();
        assert!(error(&refined) < 0.1, "{} mm", error(&refined));
        assert!(
            error(&refined) < error(&first) / 3.0,
            "{} mm before",
            error(&first)
        );
        // What was left in agrees with the pose: the rule stops there.
        assert!(refined.rmse_px < 0.1, "{} px", refined.rmse_px);
    }

    #[test]
    fn a_marker_half_a_pixel_off_is_left_out_but_a_detector_s_noise_is_not() {
        let (camera, truth, solver) = setting();
        let rule = OutlierRule::default();
        let error = |r: &PnpResult| (r.pose.translation - truth.translation).norm();
        // Two corners of id 13 0.7 px off (a small marker read in part): 0.49 px root mean
        // square over its four corners, less after the first solve leans toward them — under
        // the old floor of 0.5 px, which kept it — and ten times the others'.
        let (object, image) = pairs(&camera, &truth, &IDS, &[13], 0.6);
        let first = solver.solve(&camera, &object, &image).unwrap();
        let (refined, left_out) = run(&solver, &camera, (&object, &image), first.clone(), &rule);
        assert_eq!(left_out, [7], "the position of id 13");
        assert!(error(&refined) < error(&first) / 2.0);
        // Every corner up to 0.3 px off in each coordinate: the lower quartile rises with the
        // noise, and the factor, not the floor, keeps every marker.
        let (object, image) = pairs(&camera, &truth, &IDS, &[], 0.0);
        let wobble = |i: usize, m: usize, d: f64| ((i * m) % 13) as f64 / d - 1.0;
        let noisy: Vec<Vector2<f64>> = image
            .iter()
            .enumerate()
            .map(|(i, p)| p + 0.3 * Vector2::new(wobble(i, 7, 6.0), wobble(i, 5, 6.0)))
            .collect();
        let first = solver.solve(&camera, &object, &noisy).unwrap();
        assert!(first.rmse_px > 0.15, "{} px", first.rmse_px);
        let (_, left_out) = run(&solver, &camera, (&object, &noisy), first, &rule);
        assert!(left_out.is_empty(), "{left_out:?}");
    }

    #[test]
    fn consistent_markers_are_all_kept_and_the_pose_is_untouched() {
        let (camera, truth, solver) = setting();
        let (object, image) = pairs(&camera, &truth, &IDS, &[], 0.0);
        let first = solver.solve(&camera, &object, &image).unwrap();
        let rule = OutlierRule::default();
        let (refined, left_out) = run(&solver, &camera, (&object, &image), first.clone(), &rule);
        assert!(left_out.is_empty());
        assert_eq!(refined, first);
    }

    #[test]
    fn markers_left_out_before_the_first_solve_are_reported() {
        // Ids 6 and 13 two pixels off; 6 left out beforehand (as for a hidden strip): the
        // rule then finds 13 alone, and both are reported.
        let (camera, truth, solver) = setting();
        let (object, image) = pairs(&camera, &truth, &IDS, &[6, 13], 2.0);
        let kept: Vec<usize> = all(&object).into_iter().filter(|&m| m != 5).collect();
        let first = solver
            .solve(
                &camera,
                &corners_of(&object, &kept),
                &corners_of(&image, &kept),
            )
            .unwrap();
        let rule = OutlierRule::default();
        let (refined, left_out) =
            refine_without_outliers(&solver, &camera, &object, &image, first, &rule, kept);
        assert_eq!(left_out, [5, 7]);
        assert!((refined.pose.translation - truth.translation).norm() < 0.1);
    }

    #[test]
    fn a_hidden_strip_counts_when_wider_than_both_tolerances() {
        let rule = OutlierRule::default();
        let strip = |width_px, cell_px| HiddenStrip { width_px, cell_px };
        // 0.1 of a cell and 0.4 px: the wider of the two applies.
        assert!(is_hidden_in_part(&rule, strip(0.45, 3.0)));
        assert!(!is_hidden_in_part(&rule, strip(0.35, 3.0)));
        assert!(!is_hidden_in_part(&rule, strip(0.9, 10.0)));
        assert!(is_hidden_in_part(&rule, strip(1.1, 10.0)));
        let never = OutlierRule {
            hidden_strip_cells: f64::INFINITY,
            ..rule
        };
        assert!(never.check().is_ok());
        assert!(!is_hidden_in_part(&never, strip(100.0, 3.0)));
    }

    #[test]
    fn never_fewer_markers_than_the_rule_keeps() {
        let (camera, truth, solver) = setting();
        let ids = [0, 1, 2, 3];
        let (object, image) = pairs(&camera, &truth, &ids, &[2, 3], 3.0);
        let first = solver.solve(&camera, &object, &image).unwrap();
        let rule = OutlierRule::default();
        let (_, left_out) = run(&solver, &camera, (&object, &image), first, &rule);
        assert!(left_out.len() <= 1, "{left_out:?}");
    }

    #[test]
    fn bad_rules_are_refused() {
        let bad = |rule: OutlierRule| rule.check().unwrap_err().to_string();
        let d = OutlierRule::default();
        assert!(bad(OutlierRule { factor: 0.5, ..d }).contains("factor"));
        assert!(
            bad(OutlierRule {
                floor_px: f64::NAN,
                ..d
            })
            .contains("floor_px")
        );
        assert!(bad(OutlierRule { min_kept: 1, ..d }).contains("min_kept"));
        for value in [-0.1, f64::NAN] {
            let cells = OutlierRule {
                hidden_strip_cells: value,
                ..d
            };
            assert!(bad(cells).contains("hidden_strip_cells"));
            let px = OutlierRule {
                hidden_strip_px: value,
                ..d
            };
            assert!(bad(px).contains("hidden_strip_px"));
        }
    }
}
