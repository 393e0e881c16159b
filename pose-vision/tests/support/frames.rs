//! Rendered frames of the paper's target and the scoring of detections against the
//! renderer's true corners, shared by the detector's test files.

use nalgebra::{Vector2, Vector3};
use pose_vision::aruco::DICT_4X4_100;
use pose_vision::detect::DetectedMarker;
use pose_vision::render::{RenderParams, Rendered, Verdict, render, score};
use pose_vision::{Camera, Pose, Target};
use std::sync::OnceLock;

/// A 640 × 480 camera with f = 800 px and mild barrel distortion.
pub fn camera() -> Camera {
    Camera::bench_640x480()
}

/// The poses of the rendered frames (roll, pitch, yaw in degrees; translation in mm).
pub const POSES: [([f64; 3], [f64; 3]); 3] = [
    ([180.0, 0.0, 0.0], [0.0, 0.0, 1000.0]),
    ([170.0, 12.0, 20.0], [30.0, -20.0, 900.0]),
    ([160.0, 25.0, 15.0], [40.0, -30.0, 650.0]),
];

/// The frames of [`POSES`], rendered once for all tests.
pub fn frames() -> &'static [(Rendered, Pose)] {
    static FRAMES: OnceLock<Vec<(Rendered, Pose)>> = OnceLock::new();
    FRAMES.get_or_init(|| {
        POSES
            .iter()
            .map(|(rpy, t)| {
                let pose =
                    Pose::from_rpy_deg(rpy[0], rpy[1], rpy[2], &Vector3::new(t[0], t[1], t[2]));
                let params = RenderParams::default();
                let r = render(&Target::paper(), &DICT_4X4_100, &camera(), &pose, &params);
                (r.unwrap(), pose)
            })
            .collect()
    })
}

/// The shortest side of a quadrilateral, pixels.
pub fn shortest_side(c: &[Vector2<f64>; 4]) -> f64 {
    (0..4)
        .map(|k| (c[k] - c[(k + 1) % 4]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// The corner errors of the found markers that the renderer lists (all four corners visible)
/// with sides of at least `min_side` px, after checking that each of those is found and that
/// no detection is a misread ([`Verdict::Misread`]: every other detection is a marker of the
/// target facing the camera, partly hidden or too slanted to be listed).
pub fn corner_errors(
    r: &Rendered,
    pose: &Pose,
    found: &[DetectedMarker],
    min_side: f64,
) -> Vec<f64> {
    let scored = score(found, r, &Target::paper(), &camera(), pose);
    assert!(
        scored.iter().all(|s| s.verdict != Verdict::Misread),
        "{scored:?}"
    );
    let ids: Vec<u32> = found.iter().map(|m| m.id).collect();
    let mut errors = Vec::new();
    for m in r
        .markers
        .iter()
        .filter(|m| shortest_side(&m.corners) >= min_side)
    {
        let whole = scored.iter().find_map(|s| match &s.verdict {
            Verdict::Whole { errors_px, .. } if s.id == m.id => Some(errors_px),
            _ => None,
        });
        let whole = whole.unwrap_or_else(|| panic!("marker {} missed: {ids:?}", m.id));
        errors.extend(whole);
    }
    errors
}
