//! Seeded property tests: valid random views converge to the truth's minimum (or a lower one);
//! random, degenerate and hostile geometry never panics and always gives a named error or a
//! finite result.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
// Named, because proptest's prelude brings in its own `Rng`.
use rand::Rng;

use super::*;

/// A fixed seed and no failure files, so that every run tests the same cases.
fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

/// `n` points over a 250 mm square with an out-of-plane relief of `relief`·250 mm (0: coplanar).
fn slab(rng: &mut ChaCha8Rng, n: usize, relief: f64) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|_| {
            Vector3::new(
                rng.random_range(-125.0..125.0),
                rng.random_range(-125.0..125.0),
                relief * rng.random_range(-125.0..125.0),
            )
        })
        .collect()
}

/// Every number in a result is finite.
fn assert_finite(result: &PnpResult) {
    assert!(
        result.pose.params().iter().all(|v| v.is_finite()),
        "{result:?}"
    );
    assert!(result.rmse_px.is_finite(), "{result:?}");
    if let Some(cov) = result.covariance {
        assert!(cov.iter().all(|v| v.is_finite()), "{cov}");
    }
}

proptest! {
    #![proptest_config(config(96, 31))]
    #[test]
    fn valid_views_converge_to_the_truths_minimum(
        seed in any::<u64>(),
        n in 6usize..60,
        relief in prop_oneof![Just(0.0), 1e-4..0.05, 0.05..1.0],
        distance in 500.0..5000.0,
        fx in 400.0..2000.0,
        sigma in 0.0..1.0,
        tilt in 1.0..60.0,
        distorted in any::<bool>(),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let distortion = if distorted { [-0.12, 0.08, 0.001, -0.0015, 0.0] } else { [0.0; 5] };
        let camera = Camera::new(fx, fx, 319.5, 239.5, 640, 480, distortion).unwrap();
        let object = slab(&mut rng, n, relief);
        let mut truth = random_pose(&mut rng, tilt);
        truth.translation *= distance / truth.translation.z;
        let clean: Vec<_> = object.iter().filter_map(|p| camera.project(&truth, p).ok()).collect();
        // Valid views only: every point in front and in the image, spread over 20 px or more.
        prop_assume!(clean.len() == n && clean.iter().all(|uv| camera.is_inside_image(uv)));
        let (lo, hi) = clean.iter().fold((clean[0], clean[0]), |(lo, hi), uv| {
            (lo.inf(uv), hi.sup(uv))
        });
        prop_assume!((hi - lo).min() >= 20.0);
        let image = add_noise(&mut rng, &clean, sigma);

        let solver = PnpParams::default().check().unwrap();
        let result = solver.solve(&camera, &object, &image).unwrap();
        let from_truth = solver.refine(&camera, &object, &image, &truth).unwrap();
        prop_assert!(result.converged, "{:?}", result.termination);
        prop_assert!(
            result.rmse_px <= from_truth.rmse_px * (1.0 + SAME_RMSE_REL) + 1e-9,
            "{} px, the truth's minimum {} px", result.rmse_px, from_truth.rmse_px
        );
        if result.rmse_px >= from_truth.rmse_px * (1.0 - SAME_RMSE_REL) && sigma > 1e-3 {
            assert_same_minimum(&result, &from_truth);
        }
    }
}

/// Point sets of the kinds that break PnPs: coincident, collinear, nearly planar, behind the
/// camera, at huge and tiny scales, with NaN or infinite coordinates, with mismatched counts.
#[derive(Debug, Clone, Copy)]
enum Hostile {
    Coincident,
    Collinear,
    NearlyPlanar(f64),
    Behind,
    Straddling,
    Scaled(i32),
    NonFinite(usize, f64),
    Mismatched,
}

fn hostile() -> impl Strategy<Value = Hostile> {
    prop_oneof![
        Just(Hostile::Coincident),
        Just(Hostile::Collinear),
        (-14.0..-1.0f64).prop_map(|e| Hostile::NearlyPlanar(10f64.powf(e))),
        Just(Hostile::Behind),
        Just(Hostile::Straddling),
        (-320..320i32).prop_map(Hostile::Scaled),
        (
            0..20usize,
            prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
        )
            .prop_map(|(i, v)| Hostile::NonFinite(i, v)),
        Just(Hostile::Mismatched),
    ]
}

/// A view of `kind`: pinhole projections (negative depths included) of seeded points.
fn hostile_view(kind: Hostile, seed: u64, n: usize) -> (Vec<Vector3<f64>>, Vec<Vector2<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut object = match kind {
        Hostile::Coincident => vec![Vector3::new(10.0, -4.0, 7.0); n],
        Hostile::Collinear => (0..n)
            .map(|i| Vector3::new(3.0, -2.0, 1.0) * (i as f64) + Vector3::new(5.0, 5.0, 5.0))
            .collect(),
        Hostile::NearlyPlanar(relief) => slab(&mut rng, n, relief),
        _ => random_cloud(&mut rng).into_iter().take(n).collect(),
    };
    let mut pose = random_pose(&mut rng, 60.0);
    match kind {
        Hostile::Behind => pose.translation.z = -pose.translation.z,
        Hostile::Straddling => pose.translation.z = 60.0,
        _ => {}
    }
    let pinhole = |p: &Vector3<f64>| {
        let q = pose.transform_point(p);
        Vector2::new(900.0 * q.x / q.z + 319.5, 900.0 * q.y / q.z + 239.5)
    };
    let mut image: Vec<_> = object.iter().map(pinhole).collect();
    match kind {
        Hostile::Scaled(e) => object.iter_mut().for_each(|p| *p *= 10f64.powi(e)),
        Hostile::NonFinite(i, v) if i < n => object[i].y = v,
        Hostile::NonFinite(i, v) => image[i % n].x = v,
        Hostile::Mismatched => {
            image.pop();
        }
        _ => {}
    }
    (object, image)
}

/// Whatever PnP is given: a named error or a finite result.
fn assert_error_or_finite(outcome: &Result<PnpResult, PnpError>) {
    match outcome {
        Ok(result) => assert_finite(result),
        Err(e) => assert!(e.to_string().len() > 20, "{e:?}"),
    }
}

proptest! {
    #![proptest_config(config(512, 32))]
    #[test]
    fn hostile_geometry_gives_a_named_error_or_a_finite_result(
        kind in hostile(),
        seed in any::<u64>(),
        n in 4usize..40,
        distorted in any::<bool>(),
    ) {
        let camera = if distorted { distorted_camera() } else { Camera::telephoto_640x480() };
        let (object, image) = hostile_view(kind, seed, n);
        let solver = PnpParams::default().check().unwrap();
        let outcome = solver.solve(&camera, &object, &image);
        assert_error_or_finite(&outcome);
        match kind {
            Hostile::Coincident | Hostile::Collinear => prop_assert!(
                matches!(outcome, Err(PnpError::Degenerate(_))), "{outcome:?}"
            ),
            Hostile::NonFinite(..) => prop_assert!(
                matches!(outcome, Err(PnpError::NonFinite { .. })), "{outcome:?}"
            ),
            Hostile::Mismatched => prop_assert!(
                matches!(outcome, Err(PnpError::CountMismatch { .. })), "{outcome:?}"
            ),
            // Beyond the range, or beyond f64 (infinite, or all zero).
            Hostile::Scaled(e) if e > 98 => prop_assert!(
                matches!(
                    outcome,
                    Err(PnpError::TooLarge { which: "object", .. }
                        | PnpError::NonFinite { which: "object", .. })
                ),
                "{outcome:?}"
            ),
            Hostile::Scaled(e) if e < -103 => prop_assert!(
                matches!(
                    outcome,
                    Err(PnpError::TooSmall { .. } | PnpError::Degenerate(_))
                ),
                "{outcome:?}"
            ),
            _ => {}
        }
        assert_error_or_finite(&initial_pose(&camera, &object, &image).and_then(|start| {
            solver.refine(&camera, &object, &image, &start)
        }));
    }

    #[test]
    fn arbitrary_numbers_give_a_named_error_or_a_finite_result(
        object in prop::collection::vec(prop::array::uniform3(any::<f64>()), 0..12),
        image in prop::collection::vec(prop::array::uniform2(any::<f64>()), 0..12),
        start in prop::array::uniform6(any::<f64>()),
        focal_exp in -300..300i32,
        k1 in any::<f64>(),
    ) {
        let object: Vec<Vector3<f64>> = object.into_iter().map(Into::into).collect();
        let image: Vec<Vector2<f64>> = image.into_iter().map(Into::into).collect();
        let f = 10f64.powi(focal_exp);
        let k1 = if k1.is_finite() { k1 } else { 0.0 };
        let camera = Camera::new(f, f, 319.5, 239.5, 640, 480, [k1, 0.0, 0.0, 0.0, 0.0]).unwrap();
        let solver = PnpParams::default().check().unwrap();
        assert_error_or_finite(&solver.solve(&camera, &object, &image));
        let start = Pose::from_params(&start.into());
        assert_error_or_finite(&solver.refine(&camera, &object, &image, &start));
    }
}

#[test]
fn points_on_both_sides_of_the_camera_are_refused_as_behind_it() {
    let (object, image) = hostile_view(Hostile::Straddling, 33, 40);
    let err = solve_pnp(&Camera::telephoto_640x480(), &object, &image).unwrap_err();
    assert!(
        matches!(err, PnpError::BehindCamera { behind, total: 40 } if behind > 0 && behind < 40),
        "{err}"
    );
}
