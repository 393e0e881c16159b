//! The paper's target seen near head-on to a face at 2–3 m through a wide lens (fx 600–1000 px,
//! 640×480), visible markers only, 0.3–1 px corner noise: the nearly coplanar point sets on
//! which the DLT's determinant sign test used to put every point behind the camera (in these
//! seeded views: 42 of the 92 with 20 points, 63 of 400 in all), and the six coplanar points on
//! which the single homography start landed in the worse flip minimum (50 of 300).
//!
//! The reference is the refinement started from the true pose: PnP must reach a minimum at
//! least as good, and the same one whenever that is the truth's.

use super::*;
use crate::detectability::{DetectionRule, seen_markers};
use crate::target::Target;
use crate::visibility::camera_looking_at_centre;

/// One seeded view: camera, true pose, noise level.
struct View {
    camera: Camera,
    truth: Pose,
    sigma: f64,
}

/// A camera within 5° of head-on to one of the target's five faces (chosen at random), at
/// 2–3 m, fx = fy in 600–1000 px, with a noise level in 0.3–1 px.
fn near_head_on(rng: &mut ChaCha8Rng) -> View {
    let fx = rng.random_range(600.0..1000.0);
    let camera = Camera::ideal(fx, 640, 480).unwrap();
    let off_deg = rng.random_range(0.0..5.0_f64);
    let around = rng.random_range(0.0..std::f64::consts::TAU);
    // Face 0 is the top (the axis, θ = 0); faces 1–4 the sides (θ = 90°, φ = 0, 90, 180, 270°).
    let face = rng.random_range(0..5);
    let (theta, phi) = if face == 0 {
        (off_deg.to_radians(), around)
    } else {
        let (dt, dp) = (off_deg * around.sin(), off_deg * around.cos());
        (
            (90.0 - dt.abs()).to_radians(),
            (90.0 * f64::from(face - 1) + dp).to_radians(),
        )
    };
    View {
        camera,
        truth: camera_looking_at_centre(theta, phi, rng.random_range(2000.0..3000.0)),
        sigma: rng.random_range(0.3..1.0),
    }
}

/// What the comparison with the truth-started refinement found over many views.
#[derive(Default)]
struct Tally {
    views: usize,
    /// Views where the truth's minimum is PnP's too (and was checked to be the same).
    same_minimum: usize,
    /// Views where PnP found a lower minimum than the truth's basin holds.
    lower_minimum: usize,
    /// Σ RMSE² / its expectation, for the noise-consistency check.
    rmse_ratio_sum: f64,
}

/// Solves one view and checks it against the refinement from the truth.
fn check_view(
    tally: &mut Tally,
    solver: &PnpSolver,
    view: &View,
    object: &[Vector3<f64>],
    rng: &mut ChaCha8Rng,
) {
    let image = add_noise(
        rng,
        &project_all(&view.camera, &view.truth, object),
        view.sigma,
    );
    let result = solver
        .solve(&view.camera, object, &image)
        .unwrap_or_else(|e| panic!("{} points: {e}", object.len()));
    let from_truth = solver
        .refine(&view.camera, object, &image, &view.truth)
        .unwrap();
    assert!(result.converged, "{:?}", result.termination);
    assert!(
        result.rmse_px <= from_truth.rmse_px * (1.0 + SAME_RMSE_REL),
        "{} points: PnP stopped at {} px, the truth's minimum is {} px",
        object.len(),
        result.rmse_px,
        from_truth.rmse_px
    );
    if result.rmse_px >= from_truth.rmse_px * (1.0 - SAME_RMSE_REL) {
        assert_same_minimum(&result, &from_truth);
        tally.same_minimum += 1;
    } else {
        tally.lower_minimum += 1;
    }
    // E‖r‖² = σ²·(2N − 6) at the minimum.
    let n = object.len() as f64;
    let expected = view.sigma * view.sigma * (2.0 * n - 6.0) / n;
    tally.rmse_ratio_sum += result.rmse_px * result.rmse_px / expected;
    tally.views += 1;
}

#[test]
fn near_head_on_views_of_the_paper_target_converge_to_the_best_minimum() {
    let target = Target::paper();
    let solver = PnpParams::default().check().unwrap();
    // Markers whose cells are at least 1 px (a refined detector's limit): near head-on at 2–3 m
    // that is the face's 4 planar markers and some of its 60° facets, the few-facet views being
    // the nearly coplanar ones.
    let visible = DetectionRule {
        min_cell_px: 1.0,
        max_view_angle_deg: 75.0,
        ..DetectionRule::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut tally = Tally::default();
    let mut by_count = std::collections::BTreeMap::<usize, usize>::new();
    while tally.views < 400 {
        let view = near_head_on(&mut rng);
        let object: Vec<Vector3<f64>> = seen_markers(&target, &view.camera, &view.truth, &visible)
            .iter()
            .flat_map(|m| target.markers()[m.index].corners)
            .collect();
        if object.len() < 4 {
            continue;
        }
        *by_count.entry(object.len()).or_default() += 1;
        check_view(&mut tally, &solver, &view, &object, &mut rng);
    }
    // The mix the issue describes: coplanar sets (16 points) and 4 planar markers with 1–2
    // facets (20, 24 points), where the old start failed.
    assert!(by_count[&16] > 100 && by_count[&20] > 50, "{by_count:?}");
    assert!(tally.same_minimum > 300, "{}", tally.same_minimum);
    assert_eq!(tally.same_minimum + tally.lower_minimum, 400);
    let mean_ratio = tally.rmse_ratio_sum / tally.views as f64;
    assert!(
        (0.9..1.1).contains(&mean_ratio),
        "mean RMSE² over its expectation {mean_ratio}"
    );
}

#[test]
fn the_first_six_points_of_the_paper_target_converge_to_the_best_minimum() {
    // Marker 0 and half of marker 1: six coplanar points 100 × 30 mm, a few pixels at 2–3 m,
    // where the flip ambiguity is a coin toss that only refining both IPPE starts wins.
    let object = Target::paper().object_points()[..6].to_vec();
    let solver = PnpParams::default().check().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut tally = Tally::default();
    for _ in 0..300 {
        let mut view = near_head_on(&mut rng);
        // The top face, where these points are.
        view.truth = camera_looking_at_centre(
            rng.random_range(0.0..5.0_f64).to_radians(),
            rng.random_range(0.0..std::f64::consts::TAU),
            view.truth.translation.norm(),
        );
        check_view(&mut tally, &solver, &view, &object, &mut rng);
    }
    // The two minima are near-equal, so the truth's basin holds the lower one only about two
    // times in three; PnP always finds the lower.
    assert!(
        tally.same_minimum > 100 && tally.lower_minimum > 30,
        "{} same, {} lower",
        tally.same_minimum,
        tally.lower_minimum
    );
    let mean_ratio = tally.rmse_ratio_sum / tally.views as f64;
    assert!(
        (0.8..1.2).contains(&mean_ratio),
        "mean RMSE² over its expectation {mean_ratio}"
    );
}
