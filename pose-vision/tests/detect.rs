//! The detector on rendered frames of the paper's target and on synthetic images: every
//! marker big enough is found with sub-pixel corners, nothing is misread, nothing panics.

use nalgebra::{Vector2, Vector3};
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::detect::{DetectedMarker, Detector, DetectorParams};
use pose_vision::render::{RenderParams, Rendered, render};
use pose_vision::{Camera, GrayImage, Pose, Target};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn detector() -> Detector {
    Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap()
}

/// A 640 × 480 camera with f = 800 px and mild barrel distortion.
fn camera() -> Camera {
    Camera::new(
        800.0,
        800.0,
        322.0,
        238.0,
        640,
        480,
        [-0.05, 0.02, 0.0, 0.0, 0.0],
    )
    .unwrap()
}

/// The poses of the rendered frames (roll, pitch, yaw in degrees; translation in mm).
const POSES: [([f64; 3], [f64; 3]); 3] = [
    ([180.0, 0.0, 0.0], [0.0, 0.0, 1000.0]),
    ([170.0, 12.0, 20.0], [30.0, -20.0, 900.0]),
    ([160.0, 25.0, 15.0], [40.0, -30.0, 650.0]),
];

fn frame((rpy, t): ([f64; 3], [f64; 3])) -> (Rendered, Pose) {
    let pose = Pose::from_rpy_deg(rpy[0], rpy[1], rpy[2], &Vector3::new(t[0], t[1], t[2]));
    let r = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera(),
        &pose,
        &RenderParams::default(),
    );
    (r.unwrap(), pose)
}

/// The shortest side of a quadrilateral, pixels.
fn shortest_side(c: &[Vector2<f64>; 4]) -> f64 {
    (0..4)
        .map(|k| (c[k] - c[(k + 1) % 4]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// The corner errors of the found markers that the renderer lists (all four corners visible)
/// with sides of at least 16 px, after checking that each of those is found and that every
/// other detection is a marker of the target facing the camera (partly hidden, too slanted).
fn corner_errors(r: &Rendered, pose: &Pose, found: &[DetectedMarker]) -> Vec<f64> {
    let ids: Vec<u32> = found.iter().map(|m| m.id).collect();
    let target = Target::paper();
    for f in found {
        let m = target.marker(f.id).expect("a marker of the target");
        let centre = pose.transform_point(&(m.corners.iter().sum::<Vector3<f64>>() / 4.0));
        assert!(
            (pose.rotation * m.normal).dot(&centre) < 0.0,
            "marker {} faces away",
            f.id
        );
    }
    let mut errors = Vec::new();
    for m in r
        .markers
        .iter()
        .filter(|m| shortest_side(&m.corners) >= 16.0)
    {
        let f = found.iter().find(|f| f.id == m.id);
        let f = f.unwrap_or_else(|| panic!("marker {} missed: {ids:?}", m.id));
        errors.extend((0..4).map(|k| (m.corners[k] - f.corners[k]).norm()));
    }
    errors
}

#[test]
fn rendered_frames_give_every_visible_marker_with_sub_pixel_corners() {
    let mut d = detector();
    let mut errors = Vec::new();
    for pose in POSES {
        let (r, pose) = frame(pose);
        let found = d.detect(&r.image);
        assert!(found.len() >= 6, "{} markers found", found.len());
        errors.extend(corner_errors(&r, &pose, &found));
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} corners: mean error {mean:.4} px, max {max:.4} px",
        errors.len()
    );
    assert!(mean < 0.1, "mean corner error {mean} px");
    assert!(max < 0.5, "max corner error {max} px");
}

#[test]
fn without_refinement_the_corners_are_the_contours() {
    let params = DetectorParams {
        refine_corners: false,
        ..DetectorParams::default()
    };
    let mut d = Detector::new(&DICT_4X4_100, params).unwrap();
    let (r, pose) = frame(POSES[0]);
    let errors = corner_errors(&r, &pose, &d.detect(&r.image));
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!("unrefined: mean corner error {mean:.4} px");
    assert!((0.2..1.5).contains(&mean), "{mean}");
}
