//! Detections scored against what the renderer knows: each marker found in a rendered image
//! is a marker shown whole (its corners' errors against the true ones), a marker shown only in
//! part (its id right, some of its border hidden or outside the image), or a misread.
//!
//! ```
//! use nalgebra::Vector3;
//! use pose_vision::render::{RenderParams, Verdict, render, score};
//! use pose_vision::{Camera, DICT_4X4_100, Detector, DetectorParams, Pose, Target};
//! let (camera, target) = (Camera::bench_640x480(), Target::paper());
//! let pose = Pose::from_rpy_deg(175.0, 10.0, 30.0, &Vector3::new(0.0, 0.0, 900.0));
//! let rendered = render(&target, &DICT_4X4_100, &camera, &pose, &RenderParams::default())?;
//! let mut detector = Detector::new(&DICT_4X4_100, DetectorParams::default())?;
//! let found = detector.detect(&rendered.image);
//! let scored = score(&found, &rendered, &target, &camera, &pose);
//! assert!(scored.iter().all(|s| !matches!(s.verdict, Verdict::Misread)));
//! # Ok::<(), pose_vision::VisionError>(())
//! ```

use nalgebra::Vector2;

use super::Rendered;
use crate::camera::Camera;
use crate::detect::DetectedMarker;
use crate::pose::Pose;
use crate::target::Target;

/// What a detection is, against the truth.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// A marker the renderer lists ([`Rendered::markers`]: facing the camera, all four
    /// corners in the image and hidden by nothing).
    Whole {
        /// Distance of each detected corner (TL, TR, BR, BL) from its true image position, px.
        errors_px: [f64; 4],
        /// The true quadrilateral's [`marker_size_px`]: how well resolved the marker is.
        size_px: f64,
    },
    /// A marker of the target, facing the camera and found where it is, that the renderer
    /// does not list: a corner hidden behind another part of the target or outside the image.
    InPart {
        /// The largest distance of a detected corner from the marker's projected corner, px.
        worst_error_px: f64,
    },
    /// An id the target does not carry, a marker facing away from the camera, or a detection
    /// whose corners lie farther from its marker's on average than half the marker's longer
    /// diagonal: something else read as that id.
    Misread,
}

/// One detection and its verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// The id detected.
    pub id: u32,
    /// What the detection is.
    pub verdict: Verdict,
}

/// Scores each of `detected` (found in `rendered`, the image of `target` seen by `camera` at
/// `pose`), in their order.
///
/// A listed marker detected twice is scored twice; the markers listed and not detected are
/// the ones in `rendered.markers` whose ids no [`Verdict::Whole`] carries.
pub fn score(
    detected: &[DetectedMarker],
    rendered: &Rendered,
    target: &Target,
    camera: &Camera,
    pose: &Pose,
) -> Vec<Scored> {
    detected
        .iter()
        .map(|found| Scored {
            id: found.id,
            verdict: verdict(found, rendered, target, camera, pose),
        })
        .collect()
}

fn verdict(
    found: &DetectedMarker,
    rendered: &Rendered,
    target: &Target,
    camera: &Camera,
    pose: &Pose,
) -> Verdict {
    if let Some(shown) = rendered.markers.iter().find(|m| m.id == found.id) {
        let errors_px = distances(&found.corners, &shown.corners);
        if mean(&errors_px) <= 0.5 * longer_diagonal(&shown.corners) {
            return Verdict::Whole {
                errors_px,
                size_px: marker_size_px(&shown.corners),
            };
        }
        return Verdict::Misread;
    }
    let Some(marker) = target.markers().iter().find(|m| m.id == found.id) else {
        return Verdict::Misread;
    };
    // Facing the camera: the normal, in the camera frame, points back toward the centre.
    let facing = (pose.rotation * marker.normal).dot(&pose.transform_point(&marker.centre)) < 0.0;
    let mut projected = [Vector2::zeros(); 4];
    for (out, corner) in projected.iter_mut().zip(&marker.corners) {
        match camera.project(pose, corner) {
            Ok(uv) => *out = uv,
            Err(_) => return Verdict::Misread,
        }
    }
    let errors_px = distances(&found.corners, &projected);
    if !facing || mean(&errors_px) > 0.5 * longer_diagonal(&projected) {
        return Verdict::Misread;
    }
    Verdict::InPart {
        worst_error_px: errors_px.iter().copied().fold(0.0, f64::max),
    }
}

fn distances(a: &[Vector2<f64>; 4], b: &[Vector2<f64>; 4]) -> [f64; 4] {
    std::array::from_fn(|k| (a[k] - b[k]).norm())
}

fn mean(values: &[f64; 4]) -> f64 {
    values.iter().sum::<f64>() / 4.0
}

fn longer_diagonal(corners: &[Vector2<f64>; 4]) -> f64 {
    (corners[2] - corners[0])
        .norm()
        .max((corners[3] - corners[1]).norm())
}

/// The size of a quadrilateral (a marker's image), px: the smaller of its shortest side and
/// its smallest height (for each side, the distance from its line to the farther of the two
/// other corners). A square of side `s` has size `s`; a marker seen nearly edge-on has long
/// sides and a small size.
pub fn marker_size_px(corners: &[Vector2<f64>; 4]) -> f64 {
    (0..4)
        .map(|k| {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let side = (b - a).norm();
            let height = |p: Vector2<f64>| ((b - a).perp(&(p - a)) / side).abs();
            let farther = height(corners[(k + 2) % 4]).max(height(corners[(k + 3) % 4]));
            side.min(farther)
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::DICT_4X4_100;
    use crate::render::{RenderParams, render};

    fn scene() -> (Target, Camera, Pose, Rendered) {
        let (target, camera) = (Target::paper(), Camera::bench_640x480());
        let pose = Pose::from_rpy_deg(170.0, 12.0, 20.0, &Vector3::new(30.0, -20.0, 900.0));
        let params = RenderParams {
            supersampling: 1,
            ..RenderParams::default()
        };
        let rendered = render(&target, &DICT_4X4_100, &camera, &pose, &params).unwrap();
        assert!(rendered.markers.len() >= 4);
        (target, camera, pose, rendered)
    }

    #[test]
    fn the_true_corners_score_zero_and_a_shift_scores_its_length() {
        let (target, camera, pose, rendered) = scene();
        let shift = Vector2::new(0.3, -0.4);
        let detected: Vec<DetectedMarker> = rendered
            .markers
            .iter()
            .enumerate()
            .map(|(k, m)| DetectedMarker {
                id: m.id,
                corners: m.corners.map(|c| if k == 0 { c + shift } else { c }),
            })
            .collect();
        let scored = score(&detected, &rendered, &target, &camera, &pose);
        for (k, s) in scored.iter().enumerate() {
            let Verdict::Whole { errors_px, .. } = s.verdict else {
                panic!("{s:?}")
            };
            let expected = if k == 0 { 0.5 } else { 0.0 };
            assert!(
                errors_px.iter().all(|e| (e - expected).abs() < 1e-12),
                "{s:?}"
            );
        }
    }

    #[test]
    fn foreign_ids_far_corners_and_markers_facing_away_are_misreads() {
        let (target, camera, pose, rendered) = scene();
        let shown = &rendered.markers[0];
        let far = DetectedMarker {
            id: shown.id,
            corners: shown.corners.map(|c| c + Vector2::new(200.0, 0.0)),
        };
        let foreign = DetectedMarker {
            id: 99,
            corners: shown.corners,
        };
        assert!(target.markers().iter().all(|m| m.id != 99));
        // A marker whose front faces away from the camera, where its corners project.
        let away = target
            .markers()
            .iter()
            .find(|m| (pose.rotation * m.normal).dot(&pose.transform_point(&m.centre)) > 0.0)
            .unwrap();
        let behind = DetectedMarker {
            id: away.id,
            corners: away.corners.map(|c| camera.project(&pose, &c).unwrap()),
        };
        let scored = score(&[far, foreign, behind], &rendered, &target, &camera, &pose);
        assert!(
            scored.iter().all(|s| s.verdict == Verdict::Misread),
            "{scored:?}"
        );
    }

    #[test]
    fn a_facing_marker_the_renderer_does_not_list_is_in_part() {
        let (target, camera, pose, rendered) = scene();
        let unlisted = target
            .markers()
            .iter()
            .find(|m| {
                (pose.rotation * m.normal).dot(&pose.transform_point(&m.centre)) < 0.0
                    && rendered.markers.iter().all(|r| r.id != m.id)
            })
            .expect("a marker facing the camera, partly hidden");
        let corners = unlisted.corners.map(|c| camera.project(&pose, &c).unwrap());
        let mut moved = corners;
        moved[2] += Vector2::new(0.0, 1.5);
        let found = DetectedMarker {
            id: unlisted.id,
            corners: moved,
        };
        let scored = score(&[found], &rendered, &target, &camera, &pose);
        let Verdict::InPart { worst_error_px } = scored[0].verdict else {
            panic!("{scored:?}")
        };
        assert!((worst_error_px - 1.5).abs() < 1e-12);
    }
}
