//! PnP tests on seeded synthetic correspondences: the shared helpers and the core cases here,
//! the paper target's near head-on views, scale handling and random geometry in the submodules.

mod few_points;
mod near_planar;
mod properties;
mod scale;

use nalgebra::{Matrix6, Rotation3, Unit, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::pose::Pose;

fn distorted_camera() -> Camera {
    Camera::new(
        1480.0,
        1510.0,
        322.0,
        236.5,
        640,
        480,
        [-0.12, 0.08, 0.001, -0.0015, 0.0],
    )
    .unwrap()
}

/// The target's +z side facing a camera `z` away along the optical axis.
fn facing(z: f64) -> Pose {
    Pose::new(
        Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        Vector3::new(0.0, 0.0, z),
    )
}

/// Corners of 30 mm squares centred at `centres` on the plane through the origin spanned by
/// `u` and `v`.
fn squares(
    centres: &[(f64, f64)],
    u: Vector3<f64>,
    v: Vector3<f64>,
    offset: Vector3<f64>,
) -> Vec<Vector3<f64>> {
    let h = 15.0;
    centres
        .iter()
        .flat_map(|&(a, b)| {
            [(-h, h), (h, h), (h, -h), (-h, -h)]
                .map(|(du, dv)| offset + u * (a + du) + v * (b + dv))
        })
        .collect()
}

/// 40 marker corners on one plane (z = 0), spanning 250 mm.
fn one_plane_target() -> Vec<Vector3<f64>> {
    let centres: Vec<(f64, f64)> = (0..10)
        .map(|i| {
            (
                -100.0 + 50.0 * f64::from(i % 5),
                if i < 5 { -50.0 } else { 50.0 },
            )
        })
        .collect();
    squares(&centres, Vector3::x(), Vector3::y(), Vector3::zeros())
}

/// 40 marker corners on two planes: 5 markers on z = 0 and 5 on a facet at 60° to it.
fn two_plane_target() -> Vec<Vector3<f64>> {
    let face: Vec<(f64, f64)> = (0..5)
        .map(|i| (-100.0 + 50.0 * f64::from(i), -50.0))
        .collect();
    let mut points = squares(&face, Vector3::x(), Vector3::y(), Vector3::zeros());
    let (s, c) = 60f64.to_radians().sin_cos();
    points.extend(squares(
        &face,
        Vector3::x(),
        Vector3::new(0.0, c, s),
        Vector3::new(0.0, 20.0, 0.0),
    ));
    points
}

/// 40 points uniform in a 250 mm cube.
fn random_cloud(rng: &mut ChaCha8Rng) -> Vec<Vector3<f64>> {
    (0..40)
        .map(|_| Vector3::from_fn(|_, _| rng.random_range(-125.0..125.0)))
        .collect()
}

/// A pose at 1–3 m with the target's +z side facing the camera, tilted by up to `max_tilt_deg`.
fn random_pose(rng: &mut ChaCha8Rng, max_tilt_deg: f64) -> Pose {
    let axis = Unit::new_normalize(Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)));
    let tilt = Rotation3::from_axis_angle(&axis, rng.random_range(0.0..max_tilt_deg).to_radians());
    let facing = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let z = rng.random_range(1000.0..3000.0);
    let t = Vector3::new(
        rng.random_range(-0.04..0.04) * z,
        rng.random_range(-0.03..0.03) * z,
        z,
    );
    Pose::new(tilt * facing, t)
}

fn project_all(camera: &Camera, pose: &Pose, object: &[Vector3<f64>]) -> Vec<Vector2<f64>> {
    object
        .iter()
        .map(|p| camera.project(pose, p).unwrap())
        .collect()
}

fn add_noise(rng: &mut ChaCha8Rng, image: &[Vector2<f64>], sigma: f64) -> Vec<Vector2<f64>> {
    let normal = Normal::new(0.0, sigma).unwrap();
    image
        .iter()
        .map(|uv| uv + Vector2::new(normal.sample(rng), normal.sample(rng)))
        .collect()
}

/// RMSEs of refinements that stop at the same minimum from different starts agree to this,
/// relative: the refinement stops on a relative cost decrease of 1e-8 (`PnpParams::default`),
/// and in the flattest valleys seen (nearly planar sets far away) the cost still left was up to
/// 4e-7 of the RMSE. Distinct minima differ by 1e-3 and more.
const SAME_RMSE_REL: f64 = 1e-6;

/// Two refinements reached the same minimum: RMSEs equal to [`SAME_RMSE_REL`], poses apart by at
/// most 1e-2 of `b`'s standard deviations (rotation and translation). The refinement stops on a
/// relative cost decrease of 1e-8 (`PnpParams::default`), which leaves it short of the minimum
/// by ~1e-4 standard deviations on well-conditioned views and up to ~2e-3 on the flattest
/// (near head-on at 3 m, 8° standard deviation), from whichever side its start lies; distinct
/// minima are standard deviations apart.
fn assert_same_minimum(a: &PnpResult, b: &PnpResult) {
    let cov = b.covariance.expect("a covariance at the minimum");
    let sd_rotation = (cov[(0, 0)] + cov[(1, 1)] + cov[(2, 2)]).sqrt();
    let sd_translation = (cov[(3, 3)] + cov[(4, 4)] + cov[(5, 5)]).sqrt();
    let angle = a.pose.angular_distance_rad(&b.pose);
    let dt = (a.pose.translation - b.pose.translation).norm();
    let dcost = (a.rmse_px - b.rmse_px).abs() / b.rmse_px;
    assert!(
        angle <= 1e-2 * sd_rotation && dt <= 1e-2 * sd_translation && dcost <= SAME_RMSE_REL,
        "not the same minimum: {angle:e} rad (sd {sd_rotation:e}), {dt:e} (sd \
         {sd_translation:e}), RMSE {} vs {} px",
        a.rmse_px,
        b.rmse_px
    );
}

fn assert_same_pose(a: &Pose, b: &Pose, rel: f64) {
    let angle = a.angular_distance_rad(b);
    let dt = (a.translation - b.translation).norm() / b.translation.norm();
    assert!(
        angle < rel && dt < rel,
        "angle {angle:e} rad, relative translation {dt:e}"
    );
}

#[test]
fn noise_free_correspondences_give_the_exact_pose() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let camera = distorted_camera();
    for object in [
        random_cloud(&mut rng),
        two_plane_target(),
        one_plane_target(),
    ] {
        for _ in 0..5 {
            let truth = random_pose(&mut rng, 50.0);
            let image = project_all(&camera, &truth, &object);
            let result = solve_pnp(&camera, &object, &image).unwrap();
            assert_same_pose(&result.pose, &truth, 1e-9);
            assert!(result.converged, "{:?}", result.termination);
            assert!(result.rmse_px < 1e-6, "{}", result.rmse_px);
        }
    }
}

#[test]
fn closed_form_start_is_close_without_noise() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let camera = distorted_camera();
    for object in [random_cloud(&mut rng), one_plane_target()] {
        let truth = random_pose(&mut rng, 50.0);
        let image = project_all(&camera, &truth, &object);
        assert_same_pose(
            &initial_pose(&camera, &object, &image).unwrap(),
            &truth,
            1e-8,
        );
    }
}

#[test]
fn noisy_random_poses_converge_from_the_closed_form_start() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let camera = distorted_camera();
    let solver = PnpParams::default().check().unwrap();
    // (points, maximum tilt, bound on the rotation error). One plane only is ill-conditioned
    // near the flip ambiguity (see the flip test), hence its looser bound; the closed-form
    // start lands in the basin of the truth for the others.
    let cases = [
        (random_cloud(&mut rng), 80.0, 1.0, true),
        (two_plane_target(), 50.0, 1.0, true),
        (one_plane_target(), 50.0, 15.0, false),
    ];
    for (object, max_tilt_deg, max_err_deg, unique_basin) in cases {
        let (mut worst_deg, mut worst_rel_t) = (0.0_f64, 0.0_f64);
        for _ in 0..100 {
            let truth = random_pose(&mut rng, max_tilt_deg);
            let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 0.5);
            let result = solver.solve(&camera, &object, &image).unwrap();
            assert!(result.converged, "{:?}", result.termination);
            // Per-point RMSE of 0.5 px noise per coordinate: 0.5·√2·√(74/80) ≈ 0.68 px, ±4σ.
            assert!((0.45..0.92).contains(&result.rmse_px), "{}", result.rmse_px);
            if unique_basin {
                assert!(result.iterations <= 10, "{} iterations", result.iterations);
                let from_truth = solver.refine(&camera, &object, &image, &truth).unwrap();
                assert_same_minimum(&result, &from_truth);
            }
            worst_deg = worst_deg.max(result.pose.angular_distance_deg(&truth));
            worst_rel_t = worst_rel_t
                .max((result.pose.translation - truth.translation).norm() / truth.translation.z);
        }
        // 0.5 px at fx ≈ 1500 on a 250 mm target at ≤ 3 m.
        assert!(worst_deg < max_err_deg, "worst rotation error {worst_deg}°");
        assert!(worst_rel_t < 0.02, "worst translation error {worst_rel_t}");
    }
}

/// The start on the other side of the flip ambiguity: the target's normal reflected about the
/// line of sight, i.e. the tilt about the axis `normal × sight` reversed, about the target's
/// centre.
fn mirrored(pose: &Pose, centre: &Vector3<f64>) -> Pose {
    let c_cam = pose.transform_point(centre);
    let sight = c_cam.normalize();
    let normal = pose.rotation * Vector3::z();
    let tilt = normal.angle(&-sight);
    let axis = Unit::new_normalize(normal.cross(&-sight));
    let flip = Rotation3::from_axis_angle(&axis, 2.0 * tilt);
    let rotation = flip * pose.rotation;
    Pose::new(rotation, c_cam - rotation * centre)
}

#[test]
fn one_plane_target_shows_the_flip_ambiguity_and_two_planes_do_not() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let camera = Camera::telephoto_640x480();
    let solver = PnpParams::default().check().unwrap();
    // Nearly facing the camera and far away, where perspective barely tells the two tilts
    // apart (at larger tilts or closer, the second minimum's cost grows: see the paper's design).
    let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), 10f64.to_radians());
    let facing = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let truth = Pose::new(tilt * facing, Vector3::new(30.0, -20.0, 3000.0));

    let object = one_plane_target();
    let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 0.5);
    let a = solver.solve(&camera, &object, &image).unwrap();
    let b = solver
        .refine(
            &camera,
            &object,
            &image,
            &mirrored(&a.pose, &Vector3::zeros()),
        )
        .unwrap();
    assert!(
        a.converged && b.converged,
        "{:?} {:?}",
        a.termination,
        b.termination
    );
    let separation = a.pose.angular_distance_deg(&b.pose);
    assert!(separation > 10.0, "the minima are only {separation}° apart");
    let ratio = b.rmse_px / a.rmse_px;
    assert!(
        (0.95..1.05).contains(&ratio),
        "costs differ: {} vs {} px",
        a.rmse_px,
        b.rmse_px
    );

    let object = two_plane_target();
    let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 0.5);
    let a = solver.solve(&camera, &object, &image).unwrap();
    let b = solver
        .refine(
            &camera,
            &object,
            &image,
            &mirrored(&a.pose, &Vector3::zeros()),
        )
        .unwrap();
    assert!(a.pose.angular_distance_deg(&truth) < 1.0);
    // From the mirrored start the refinement either returns to the same minimum or stops at a
    // much worse one: no second near-equal minimum.
    let same = a.pose.angular_distance_deg(&b.pose) < 1e-6;
    assert!(
        same || b.rmse_px > 3.0 * a.rmse_px,
        "second minimum at {} px vs {} px",
        b.rmse_px,
        a.rmse_px
    );
}

#[test]
fn covariance_is_symmetric_positive_definite_and_matches_the_scatter() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let camera = distorted_camera();
    let object = two_plane_target();
    let truth = random_pose(&mut rng, 40.0);
    let clean = project_all(&camera, &truth, &object);
    let solver = PnpParams::default().check().unwrap();
    let trials = 300;
    let mut results = Vec::new();
    for _ in 0..trials {
        let image = add_noise(&mut rng, &clean, 0.5);
        results.push(solver.solve(&camera, &object, &image).unwrap());
    }
    let cov = results[0].covariance.unwrap();
    assert!((cov - cov.transpose()).amax() <= 1e-12 * cov.amax());
    assert!(cov.cholesky().is_some(), "not positive definite: {cov}");
    // Empirical scatter of [rvec; tvec] against the mean predicted covariance.
    let params: Vec<_> = results.iter().map(|r| r.pose.params()).collect();
    let mean = params.iter().sum::<nalgebra::Vector6<f64>>() / trials as f64;
    let scatter = params.iter().fold(Matrix6::zeros(), |m, p| {
        m + (p - mean) * (p - mean).transpose()
    }) / (trials as f64 - 1.0);
    let predicted = results
        .iter()
        .map(|r| r.covariance.unwrap())
        .sum::<Matrix6<f64>>()
        / trials as f64;
    for i in 0..6 {
        let ratio = (scatter[(i, i)] / predicted[(i, i)]).sqrt();
        assert!(
            (0.8..1.25).contains(&ratio),
            "parameter {i}: std ratio {ratio}"
        );
    }
}

#[test]
fn degenerate_inputs_get_named_errors() {
    let camera = Camera::telephoto_640x480();
    let truth = facing(2000.0);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cloud = random_cloud(&mut rng);
    let image = project_all(&camera, &truth, &cloud);

    let err = solve_pnp(&camera, &cloud[..3], &image[..3]).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::TooFewPoints {
                needed: 4,
                got: 3,
                ..
            }
        ),
        "{err}"
    );
    // Four or five points off a plane are too few for the DLT, not for PnP: the best-fit
    // plane's starts, refined, give the pose of exact projections.
    for n in [4, 5] {
        let pose = solve_pnp(&camera, &cloud[..n], &image[..n]).unwrap();
        let moved = (pose.pose.translation - truth.translation).norm();
        assert!(moved < 1e-6, "{n} points: the translation is {moved} off");
    }
    let err = solve_pnp(&camera, &cloud, &image[..39]).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::CountMismatch {
                object: 40,
                image: 39
            }
        ),
        "{err}"
    );

    let mut bad = image.clone();
    bad[7].y = f64::NAN;
    let err = solve_pnp(&camera, &cloud, &bad).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::NonFinite {
                which: "image",
                index: 7
            }
        ),
        "{err}"
    );
    let mut bad = cloud.clone();
    bad[3].x = f64::INFINITY;
    let err = solve_pnp(&camera, &bad, &image).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::NonFinite {
                which: "object",
                index: 3
            }
        ),
        "{err}"
    );

    let line: Vec<_> = (0..10)
        .map(|i| Vector3::new(1.0, 2.0, 3.0) * f64::from(i))
        .collect();
    let err = solve_pnp(&camera, &line, &project_all(&camera, &truth, &line)).unwrap_err();
    assert!(
        matches!(&err, PnpError::Degenerate(m) if m.contains("collinear")),
        "{err}"
    );
    let same = vec![Vector3::new(5.0, 5.0, 5.0); 10];
    let err = solve_pnp(&camera, &same, &project_all(&camera, &truth, &same)).unwrap_err();
    assert!(
        matches!(&err, PnpError::Degenerate(m) if m.contains("coincide")),
        "{err}"
    );

    // A plane seen edge-on: its image is a line.
    let edge_on = Pose::new(
        Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        truth.translation,
    );
    let plane = one_plane_target();
    let err = solve_pnp(&camera, &plane, &project_all(&camera, &edge_on, &plane)).unwrap_err();
    assert!(
        matches!(&err, PnpError::Degenerate(m) if m.contains("image points")),
        "{err}"
    );

    // Every point behind the camera: a pinhole "image" with negative depths, which is the image
    // of the object's mirror image in front of it.
    let behind = Pose::new(truth.rotation, Vector3::new(0.0, 0.0, -2000.0));
    let image_behind: Vec<_> = cloud
        .iter()
        .map(|p| {
            let q = behind.transform_point(p);
            Vector2::new(1500.0 * q.x / q.z + 319.5, 1500.0 * q.y / q.z + 239.5)
        })
        .collect();
    let err = solve_pnp(&camera, &cloud, &image_behind).unwrap_err();
    assert!(
        matches!(err, PnpError::MirrorImage { rmse_px, mirror_rmse_px }
            if rmse_px > 1.0 && mirror_rmse_px < 1e-6),
        "{err}"
    );
    assert!(err.to_string().contains("handedness"), "{err}");
    // The same cloud mirrored (x → −x, a left-handed copy) seen from the front.
    let left_handed: Vec<_> = cloud.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
    let err = solve_pnp(&camera, &left_handed, &image).unwrap_err();
    assert!(matches!(err, PnpError::MirrorImage { .. }), "{err}");

    // Four planar points with three on a line leave the homography undetermined.
    let square: Vec<_> = [(0.0, 0.0), (50.0, 0.0), (100.0, 0.0), (0.0, 80.0)]
        .iter()
        .map(|&(x, y)| Vector3::new(x, y, 0.0))
        .collect();
    let err = solve_pnp(&camera, &square, &project_all(&camera, &truth, &square)).unwrap_err();
    assert!(matches!(err, PnpError::Singular("the homography")), "{err}");

    // Every error converts into the crate's error with the same message.
    let vision: VisionError = PnpError::Singular("the DLT").into();
    assert!(vision.to_string().contains("singular system in the DLT"));
}

#[test]
fn normal_equations_match_finite_differences() {
    use sins_solvers::lm::LeastSquaresProblem;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let camera = distorted_camera();
    let object = two_plane_target();
    let truth = random_pose(&mut rng, 40.0);
    let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 2.0);
    let problem = ReprojectionProblem::new(&camera, &object, &image).unwrap();
    let p = truth.params();
    let ne = problem.normal_equations(&p).unwrap();
    for i in 0..6 {
        let h = if i < 3 { 1e-7 } else { 1e-4 };
        let mut dp = nalgebra::Vector6::zeros();
        dp[i] = h;
        let plus = problem.normal_equations(&(p + dp)).unwrap().cost;
        let minus = problem.normal_equations(&(p - dp)).unwrap().cost;
        let fd = (plus - minus) / (2.0 * h);
        assert!(
            (fd - ne.jtr[i]).abs() <= 1e-5 * ne.jtr[i].abs().max(1.0),
            "{i}: {fd} vs {}",
            ne.jtr[i]
        );
    }
}

#[test]
fn left_jacobian_gives_the_rodrigues_derivative() {
    use crate::pose::rotate_rodrigues;
    let p = Vector3::new(80.0, -60.0, 40.0);
    for r in [
        Vector3::new(0.2, -0.3, 0.1),
        Vector3::new(1e-4, 2e-4, -3e-4),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(2.8, 0.5, -0.4),
        Vector3::new(3.1, 0.0, 0.05),
    ] {
        let (q, exact) = rotate_rodrigues(&r, &p);
        let ours = -q.cross_matrix() * super::refine::left_jacobian(&r);
        assert!(
            (ours - exact).amax() <= 1e-12 * p.norm(),
            "r = {r}: {ours} vs {exact}"
        );
        // And against central finite differences directly.
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = 1e-6;
            let fd = (rotate_rodrigues(&(r + e), &p).0 - rotate_rodrigues(&(r - e), &p).0) / 2e-6;
            let an = ours.column(k).into_owned();
            assert!(
                (an - fd).norm() <= 1e-6 * an.norm().max(1.0),
                "r = {r}, {k}: {an} vs {fd}"
            );
        }
    }
}

#[test]
fn fused_normal_equations_equal_the_per_point_jacobians() {
    use sins_solvers::lm::LeastSquaresProblem;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    // 70 points: more than one chunk of the fused pass, and an odd number of rows per chunk.
    let object: Vec<_> = (0..70)
        .map(|_| {
            Vector3::new(
                rng.random_range(-120.0..120.0),
                rng.random_range(-120.0..120.0),
                rng.random_range(-120.0..120.0),
            )
        })
        .collect();
    for camera in [Camera::telephoto_640x480(), distorted_camera()] {
        let truth = random_pose(&mut rng, 40.0);
        let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 2.0);
        let problem = ReprojectionProblem::new(&camera, &object, &image).unwrap();
        let p = truth.params();
        let ne = problem.normal_equations(&p).unwrap();
        let (mut jtj, mut jtr, mut cost) =
            (nalgebra::Matrix6::zeros(), nalgebra::Vector6::zeros(), 0.0);
        for (xo, uv) in object.iter().zip(&image) {
            let pr = camera.project_params(&p, xo).unwrap();
            let r = pr.uv - uv;
            cost += 0.5 * r.norm_squared();
            jtj += pr.d_params.transpose() * pr.d_params;
            jtr += pr.d_params.transpose() * r;
        }
        assert!((ne.cost - cost).abs() <= 1e-12 * cost);
        assert!(
            (ne.jtj - jtj).amax() <= 1e-10 * jtj.amax(),
            "{} vs {}",
            ne.jtj,
            jtj
        );
        assert!(
            (ne.jtr - jtr).amax() <= 1e-10 * jtr.amax().max(1.0),
            "{} vs {}",
            ne.jtr,
            jtr
        );
    }
}
