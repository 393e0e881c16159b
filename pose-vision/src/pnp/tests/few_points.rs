//! Four or five points off a plane: too few for the DLT, enough for PnP.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

/// Four or five points in general position (a 250 mm cloud at 1–3 m, tilted up to 60°, exact
/// projections): every case reaches the true pose. The best P3P solution over the triples is
/// the truth when the image is exact; with the best-fit plane's starts alone (before P3P),
/// 98.6 % of fours and 99.4 % of fives reached it on 2 000 cases each, the rest ending in
/// another minimum 13–43 px RMS away.
#[test]
fn four_or_five_points_off_a_plane_reach_the_pose() {
    let camera = Camera::telephoto_640x480();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for n in [4, 5] {
        for case in 0..500 {
            let cloud = random_cloud(&mut rng);
            let truth = random_pose(&mut rng, 60.0);
            let image = project_all(&camera, &truth, &cloud[..n]);
            let r = solve_pnp(&camera, &cloud[..n], &image)
                .unwrap_or_else(|e| panic!("{n} points, case {case}: {e}"));
            let miss = (r.pose.translation - truth.translation).norm();
            assert!(miss < 1e-3, "{n} points, case {case}: {miss} mm off");
        }
    }
}

/// The same clouds with 0.5 px of noise: the solver's minimum is never above the one the
/// refinement from the true pose reaches (with five points, 4 free residuals; with four, 2).
/// Before P3P, on 2 000 such cases each, the plane's starts alone ended above it in 12 fours
/// and 3 fives and found no pose in 14 and 3 more (points behind the camera); now none of the
/// 2 000 does either.
#[test]
fn with_noise_four_or_five_points_reach_the_truths_minimum() {
    let camera = Camera::telephoto_640x480();
    let solver = PnpParams::default().check().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for n in [4, 5] {
        for case in 0..500 {
            let cloud = random_cloud(&mut rng);
            let truth = random_pose(&mut rng, 60.0);
            let image = add_noise(&mut rng, &project_all(&camera, &truth, &cloud[..n]), 0.5);
            let from_truth = solver.refine(&camera, &cloud[..n], &image, &truth).unwrap();
            let solved = solver
                .solve(&camera, &cloud[..n], &image)
                .unwrap_or_else(|e| panic!("{n} points, case {case}: {e}"));
            assert!(
                solved.rmse_px <= from_truth.rmse_px * (1.0 + SAME_RMSE_REL) + 1e-9,
                "{n} points, case {case}: {} px against the truth's {} px",
                solved.rmse_px,
                from_truth.rmse_px
            );
        }
    }
}
