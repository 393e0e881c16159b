//! Which markers of a camera target a detector finds in an image: the geometric gates of
//! OpenCV's ArUco detector (the paper used it), applied to the projected markers.
//!
//! A marker is found when all of these hold, each a field of [`DetectionRule`] with OpenCV's
//! default where OpenCV has one:
//! 1. **front-facing**: the angle between its normal and the direction to the camera is at most
//!    `max_view_angle_deg` (OpenCV has no such gate; beyond ~80° the quad degenerates and the
//!    gates below reject it anyway — the bound keeps grazing views out of the count);
//! 2. **not hidden by the body**: no segment from a corner to the camera centre passes through
//!    the target's body box;
//! 3. **large enough**: its perimeter in pixels is at least `min_perimeter_rate` (0.03) and at
//!    most `max_perimeter_rate` (4.0) times the image's larger side;
//! 4. **a proper quad**: no two corners closer than `min_corner_distance_rate` (0.05) times the
//!    perimeter;
//! 5. **inside the image**: every corner at least `min_distance_to_border_px` (3) from the
//!    border;
//! 6. **its bits readable**: the detector warps the marker to `perspective_remove_pixel_per_cell`
//!    (4) pixels per cell; the bits survive when a cell spans at least `min_cell_px` pixels of
//!    the source image along the marker's shortest side (each bit then rests on real pixels
//!    rather than on interpolation between neighbours).
//!
//! [`seen_markers`] lists the markers found; [`judge_markers`] also names, for each one missed,
//! the first [`Gate`] that rejected it.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::pose::Pose;
use crate::target::{Marker, Target};
use crate::visibility::segment_hits_box;

/// The detector's gates (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionRule {
    /// Largest angle between a marker's normal and the direction to the camera, degrees.
    pub max_view_angle_deg: f64,
    /// Smallest perimeter, as a fraction of the image's larger side (OpenCV's
    /// `minMarkerPerimeterRate`).
    pub min_perimeter_rate: f64,
    /// Largest perimeter, as a fraction of the image's larger side (`maxMarkerPerimeterRate`).
    pub max_perimeter_rate: f64,
    /// Smallest distance between two corners, as a fraction of the perimeter
    /// (`minCornerDistanceRate`).
    pub min_corner_distance_rate: f64,
    /// Smallest distance of a corner from the image border, pixels (`minDistanceToBorder`).
    pub min_distance_to_border_px: f64,
    /// Pixels per cell of the detector's warped marker (`perspectiveRemovePixelPerCell`).
    pub perspective_remove_pixel_per_cell: u32,
    /// Smallest source-image pixels a cell must span along the marker's shortest side for its
    /// bits to be read.
    pub min_cell_px: f64,
    /// Cells across a marker, its black border included (6 for DICT_4X4_*).
    pub cells_across: u32,
}

impl Default for DetectionRule {
    /// OpenCV's defaults; the viewing angle and the cell size are ours (see the module docs).
    fn default() -> Self {
        Self {
            max_view_angle_deg: 80.0,
            min_perimeter_rate: 0.03,
            max_perimeter_rate: 4.0,
            min_corner_distance_rate: 0.05,
            min_distance_to_border_px: 3.0,
            perspective_remove_pixel_per_cell: 4,
            min_cell_px: 1.0,
            cells_across: 6,
        }
    }
}

impl DetectionRule {
    /// Checks every field.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the field and its range.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_view_angle_deg > 0.0 && self.max_view_angle_deg < 90.0) {
            return Err(VisionError::invalid(
                "max_view_angle_deg",
                self.max_view_angle_deg,
                "must be in (0, 90) degrees",
            ));
        }
        for (name, v) in [
            ("min_perimeter_rate", self.min_perimeter_rate),
            ("min_corner_distance_rate", self.min_corner_distance_rate),
            ("min_distance_to_border_px", self.min_distance_to_border_px),
            ("min_cell_px", self.min_cell_px),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(VisionError::invalid(name, v, "must be finite and ≥ 0"));
            }
        }
        if !(self.max_perimeter_rate.is_finite()
            && self.max_perimeter_rate > self.min_perimeter_rate)
        {
            return Err(VisionError::invalid(
                "max_perimeter_rate",
                self.max_perimeter_rate,
                format!(
                    "must be finite and above min_perimeter_rate = {}",
                    self.min_perimeter_rate
                ),
            ));
        }
        for (name, v) in [
            ("cells_across", self.cells_across),
            (
                "perspective_remove_pixel_per_cell",
                self.perspective_remove_pixel_per_cell,
            ),
        ] {
            if v == 0 {
                return Err(VisionError::invalid(name, v, "must be ≥ 1"));
            }
        }
        Ok(())
    }
}

/// A marker the detector finds, with its true image corners.
#[derive(Debug, Clone, PartialEq)]
pub struct SeenMarker {
    /// Index into [`Target::markers`].
    pub index: usize,
    /// The marker's dictionary id.
    pub id: u32,
    /// Corners TL, TR, BR, BL in pixels (pixel-centre coordinates), as projected.
    pub corners_px: [Vector2<f64>; 4],
    /// Shortest side in pixels.
    pub shortest_side_px: f64,
    /// Angle between the marker's normal and the direction to the camera, degrees.
    pub view_angle_deg: f64,
}

/// A gate of the [module documentation](self), in the order they are applied: a missed marker
/// is reported with the first one it fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Gate {
    /// Turned away from the camera by more than `max_view_angle_deg`.
    ViewAngle,
    /// A corner's line of sight to the camera passes through the body.
    Hidden,
    /// A corner is not in front of the camera.
    BehindCamera,
    /// Perimeter outside `min_perimeter_rate ..= max_perimeter_rate` × the image's larger side.
    Perimeter,
    /// Two corners closer than `min_corner_distance_rate` × the perimeter.
    CornerDistance,
    /// A corner nearer the image border than `min_distance_to_border_px`, or outside.
    Border,
    /// Fewer than `min_cell_px` pixels per cell along the shortest side.
    CellSize,
}

/// Every marker of `target`, in marker order: found by a detector with `rule` in the image of
/// `camera` at `pose` (target → camera), or the first [`Gate`] that rejects it. This is
/// [`seen_markers`] with the reasons kept, for analyses that must say why a marker is missed.
pub fn judge_markers(
    target: &Target,
    camera: &Camera,
    pose: &Pose,
    rule: &DetectionRule,
) -> Vec<Result<SeenMarker, Gate>> {
    let camera_centre = pose.inverse().translation;
    let half = target.half_extents();
    let larger_side = f64::from(camera.width().max(camera.height()));
    let cos_max = rule.max_view_angle_deg.to_radians().cos();
    let judge = |(index, marker): (usize, &Marker)| {
        let to_camera = (camera_centre - marker.centre).normalize();
        let cos_view = marker.normal.dot(&to_camera);
        if cos_view.is_nan() || cos_view < cos_max {
            return Err(Gate::ViewAngle);
        }
        if marker
            .corners
            .iter()
            .any(|c| segment_hits_box(c, &camera_centre, &half))
        {
            return Err(Gate::Hidden);
        }
        let mut corners_px = [Vector2::zeros(); 4];
        for (px, corner) in corners_px.iter_mut().zip(&marker.corners) {
            *px = camera
                .project(pose, corner)
                .map_err(|_| Gate::BehindCamera)?;
        }
        let sides: [f64; 4] =
            std::array::from_fn(|i| (corners_px[(i + 1) % 4] - corners_px[i]).norm());
        let perimeter: f64 = sides.iter().sum();
        let shortest_side_px = sides.iter().copied().fold(f64::INFINITY, f64::min);
        let diagonals = [
            (corners_px[2] - corners_px[0]).norm(),
            (corners_px[3] - corners_px[1]).norm(),
        ];
        let closest_corners = diagonals.iter().copied().fold(shortest_side_px, f64::min);
        // Each image gate's verdict, in the order of the module docs.
        let image_gates = [
            (
                perimeter >= rule.min_perimeter_rate * larger_side
                    && perimeter <= rule.max_perimeter_rate * larger_side,
                Gate::Perimeter,
            ),
            (
                closest_corners >= rule.min_corner_distance_rate * perimeter,
                Gate::CornerDistance,
            ),
            (
                corners_px
                    .iter()
                    .all(|p| inside_with_margin(camera, p, rule.min_distance_to_border_px)),
                Gate::Border,
            ),
            (
                shortest_side_px / f64::from(rule.cells_across) >= rule.min_cell_px,
                Gate::CellSize,
            ),
        ];
        if let Some(&(_, gate)) = image_gates.iter().find(|(passes, _)| !passes) {
            return Err(gate);
        }
        Ok(SeenMarker {
            index,
            id: marker.id,
            corners_px,
            shortest_side_px,
            view_angle_deg: cos_view.clamp(-1.0, 1.0).acos().to_degrees(),
        })
    };
    target.markers().iter().enumerate().map(judge).collect()
}

/// The markers of `target` that a detector with `rule` finds in the image of `camera` at
/// `pose` (target → camera), in marker order. `target` is the physical target: pass the one
/// whose markers sit where they really are.
pub fn seen_markers(
    target: &Target,
    camera: &Camera,
    pose: &Pose,
    rule: &DetectionRule,
) -> Vec<SeenMarker> {
    judge_markers(target, camera, pose, rule)
        .into_iter()
        .filter_map(Result::ok)
        .collect()
}

/// Whether `p` lies at least `margin` pixels inside the image (pixel centres 0 … width − 1).
fn inside_with_margin(camera: &Camera, p: &Vector2<f64>, margin: f64) -> bool {
    let (w, h) = (f64::from(camera.width()), f64::from(camera.height()));
    p.x >= margin && p.y >= margin && p.x <= w - 1.0 - margin && p.y <= h - 1.0 - margin
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::visibility::camera_looking_at_centre;
    use nalgebra::Vector3;

    fn camera(f: f64) -> Camera {
        Camera::ideal(f, 640, 480).unwrap()
    }

    #[test]
    fn head_on_face_shows_its_planar_markers_and_perimeter_gate_bites_with_distance() {
        let target = Target::paper();
        let rule = DetectionRule::default();
        let near = camera_looking_at_centre(0.0, 0.0, 1000.0);
        let seen = seen_markers(&target, &camera(500.0), &near, &rule);
        // Head on, the top face's 4 planar markers face the camera; its 60° facets are at 60°.
        assert!(seen.len() >= 4, "{seen:?}");
        assert!(seen.iter().all(|m| m.view_angle_deg <= 80.0));
        // A 30 mm marker at distance d spans about 30·f/d pixels; the perimeter gate needs
        // 0.03·640 = 19.2 px, so 4.8 px a side: at f = 500 that fails beyond ~3.1 m.
        let far = camera_looking_at_centre(0.0, 0.0, 3500.0);
        assert!(seen_markers(&target, &camera(500.0), &far, &rule).is_empty());
        // The planar markers face the camera: 30 mm at the face's depth (125 mm nearer than
        // the centre) spans 30·f/z pixels.
        let planar: Vec<_> = seen.iter().filter(|m| m.view_angle_deg < 10.0).collect();
        assert_eq!(planar.len(), 4, "{seen:?}");
        for m in planar {
            let expected = 30.0 * 500.0 / 875.0;
            assert!(
                (m.shortest_side_px - expected).abs() < 0.05 * expected,
                "{m:?}"
            );
        }
    }

    #[test]
    fn every_gate_removes_markers_on_its_own() {
        let target = Target::paper();
        let pose = camera_looking_at_centre(0.3, 0.4, 1500.0);
        let cam = camera(600.0);
        let all = seen_markers(&target, &cam, &pose, &DetectionRule::default()).len();
        assert!(all > 0);
        let stricter = [
            DetectionRule {
                min_cell_px: 100.0,
                ..DetectionRule::default()
            },
            DetectionRule {
                min_perimeter_rate: 1.0,
                ..DetectionRule::default()
            },
            DetectionRule {
                max_view_angle_deg: 1.0,
                ..DetectionRule::default()
            },
        ];
        for rule in stricter {
            assert!(
                seen_markers(&target, &cam, &pose, &rule).len() < all,
                "{rule:?}"
            );
        }
        // Markers near the border are cut by the border margin, and no kept one is within it.
        let off_centre = Pose::new(
            pose.rotation,
            pose.translation + Vector3::new(500.0, 0.0, 0.0),
        );
        let near_border = seen_markers(&target, &cam, &off_centre, &DetectionRule::default());
        let margin = DetectionRule {
            min_distance_to_border_px: 150.0,
            ..DetectionRule::default()
        };
        let kept = seen_markers(&target, &cam, &off_centre, &margin);
        assert!(
            kept.len() < near_border.len(),
            "{} {}",
            kept.len(),
            near_border.len()
        );
        assert!(
            kept.iter()
                .flat_map(|m| m.corners_px)
                .all(|p| p.x <= 639.0 - 150.0)
        );
    }

    /// Head on to the top face at distance `d` from the centre, its four planar markers are
    /// fronto-parallel at depth `d − 125` mm, so each side spans exactly `30·f/(d − 125)` px.
    fn planar_top_verdicts(d: f64, rule: &DetectionRule) -> Vec<Result<SeenMarker, Gate>> {
        let pose = camera_looking_at_centre(0.0, 0.0, d);
        let mut v = judge_markers(&Target::paper(), &camera(500.0), &pose, rule);
        v.truncate(4);
        v
    }

    #[test]
    fn gates_bite_where_the_closed_forms_say() {
        // Perimeter alone (no cell gate): 4·side ≥ 0.03·640 = 19.2 px, side ≥ 4.8 px, so
        // 30·500/(d − 125) ≥ 4.8 holds up to d = 3250 mm.
        let perimeter_only = DetectionRule {
            min_cell_px: 0.0,
            ..DetectionRule::default()
        };
        for m in planar_top_verdicts(3240.0, &perimeter_only) {
            let m = m.unwrap();
            assert!(
                (m.shortest_side_px - 30.0 * 500.0 / 3115.0).abs() < 1e-9,
                "{m:?}"
            );
        }
        assert!(
            planar_top_verdicts(3260.0, &perimeter_only)
                .iter()
                .all(|v| *v == Err(Gate::Perimeter))
        );
        // The default cell gate, 1 px per cell of 6, needs a 6 px side: d ≤ 2625 mm.
        let rule = DetectionRule::default();
        assert!(planar_top_verdicts(2615.0, &rule).iter().all(Result::is_ok));
        assert!(
            planar_top_verdicts(2635.0, &rule)
                .iter()
                .all(|v| *v == Err(Gate::CellSize))
        );
    }

    #[test]
    fn judge_reports_the_first_gate_and_agrees_with_seen_markers() {
        let target = Target::paper();
        let pose = camera_looking_at_centre(0.3, 0.4, 1500.0);
        let cam = camera(600.0);
        let rule = DetectionRule::default();
        let verdicts = judge_markers(&target, &cam, &pose, &rule);
        assert_eq!(verdicts.len(), target.markers().len());
        let found: Vec<SeenMarker> = verdicts.iter().filter_map(|v| v.clone().ok()).collect();
        assert_eq!(found, seen_markers(&target, &cam, &pose, &rule));
        // The camera is above the +x/+y quadrant: the −x face's planar markers turn away.
        assert!(verdicts[24..28].iter().all(|v| *v == Err(Gate::ViewAngle)));
        // A cell gate no marker can pass turns every found marker into a cell-size miss and
        // leaves the others' reasons alone.
        let strict = DetectionRule {
            min_cell_px: 100.0,
            ..rule
        };
        for (before, after) in verdicts
            .iter()
            .zip(judge_markers(&target, &cam, &pose, &strict))
        {
            match before {
                Ok(_) => assert_eq!(after, Err(Gate::CellSize)),
                Err(gate) => assert_eq!(after, Err(*gate)),
            }
        }
    }

    #[test]
    fn validation_names_the_field() {
        let bad = DetectionRule {
            min_cell_px: f64::NAN,
            ..DetectionRule::default()
        };
        match bad.validate() {
            Err(VisionError::InvalidParameter { name, .. }) => assert_eq!(name, "min_cell_px"),
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
        assert!(DetectionRule::default().validate().is_ok());
    }
}
