//! Every id of the dictionary, in all four rotations, seen through a perspective warp: the
//! detector reads the id and puts corner 0 at the marker's top-left, with sub-pixel corners.
//!
//! The reference is independent of the renderer (see `support/warp.rs`).

#[path = "support/warp.rs"]
mod warp;

use pose_vision::aruco::DICT_4X4_100;
use pose_vision::detect::{Detector, DetectorParams};

#[test]
fn all_ids_in_all_rotations_through_a_perspective_warp() {
    let mut detector = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let errors = warp::corner_errors_through_warps(&mut detector);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let worst = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} corners: mean error {mean:.3} px, largest {worst:.3} px",
        errors.len()
    );
    assert!(worst < 0.1, "largest corner error {worst}");
    assert!(mean < 0.03, "mean corner error {mean}");
}
