//! Four or five points off a plane: too few for the DLT, enough for PnP.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;
/// Four or five points in general position (a 250 mm cloud at 1–3 m, tilted up to 60°, exact
/// projections): the best-fit plane's starts reach the true pose in nearly every case (on
/// 2 000 cases each: 98.6 % of fours, 99.4 % of fives; the rest end in another minimum or put
/// a point behind the camera). A pose that misses is never passed off as a fit: its RMSE is
/// pixels, where the truth's is zero.
#[test]
fn four_or_five_points_off_a_plane_mostly_reach_the_pose() {
    let camera = Camera::telephoto_640x480();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for n in [4, 5] {
        let cases = 500;
        let mut reached = 0;
        for _ in 0..cases {
            let cloud = random_cloud(&mut rng);
            let truth = random_pose(&mut rng, 60.0);
            let image = project_all(&camera, &truth, &cloud[..n]);
            let Ok(r) = solve_pnp(&camera, &cloud[..n], &image) else {
                continue;
            };
            if (r.pose.translation - truth.translation).norm() < 1e-3 {
                reached += 1;
            } else {
                assert!(
                    r.rmse_px > 1.0,
                    "{n} points: a wrong pose at {} px",
                    r.rmse_px
                );
            }
        }
        assert!(
            reached * 100 >= cases * 97,
            "{n} points: {reached} of {cases}"
        );
    }
}
