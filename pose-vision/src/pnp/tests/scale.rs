//! Units: the same view with the object in any unit from 1e-90 to 1e90 of the original gives the
//! same rotation and a scaled translation; beyond the supported range the error says so.

use super::*;

/// A noisy view of the two-plane target (mm) and its solution in those units.
fn reference_view() -> (Camera, Vec<Vector3<f64>>, Vec<Vector2<f64>>, PnpResult) {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let camera = distorted_camera();
    let object = two_plane_target();
    let truth = random_pose(&mut rng, 40.0);
    let image = add_noise(&mut rng, &project_all(&camera, &truth, &object), 0.5);
    let result = solve_pnp(&camera, &object, &image).unwrap();
    (camera, object, image, result)
}

fn scaled(object: &[Vector3<f64>], s: f64) -> Vec<Vector3<f64>> {
    object.iter().map(|p| p * s).collect()
}

#[test]
fn powers_of_two_scale_the_translation_exactly() {
    let (camera, object, image, reference) = reference_view();
    for e in [-300, -40, -1, 1, 40, 300] {
        let s = 2f64.powi(e);
        let result = solve_pnp(&camera, &scaled(&object, s), &image).unwrap();
        // The solver works in the same internal units whatever the caller's, bit for bit.
        assert_eq!(result.pose.rotation, reference.pose.rotation, "2^{e}");
        assert_eq!(
            result.pose.translation,
            reference.pose.translation * s,
            "2^{e}"
        );
        assert_eq!(result.rmse_px, reference.rmse_px);
        assert_eq!(result.iterations, reference.iterations);
        let (cov, cov_ref) = (result.covariance.unwrap(), reference.covariance.unwrap());
        assert_eq!(cov[(0, 0)], cov_ref[(0, 0)]);
        assert_eq!(cov[(0, 5)], cov_ref[(0, 5)] * s);
        assert_eq!(cov[(5, 5)], cov_ref[(5, 5)] * s * s);
    }
}

#[test]
fn any_unit_in_the_supported_range_gives_the_same_minimum() {
    let (camera, object, image, reference) = reference_view();
    let cov_ref = reference.covariance.unwrap();
    let sd_rotation = (cov_ref[(0, 0)] + cov_ref[(1, 1)] + cov_ref[(2, 2)]).sqrt();
    let sd_translation = (cov_ref[(3, 3)] + cov_ref[(4, 4)] + cov_ref[(5, 5)]).sqrt();
    for s in [1e-90, 1e-50, 1e-20, 1e-6, 1e-3, 1e3, 1e6, 1e20, 1e50, 1e90] {
        let result = solve_pnp(&camera, &scaled(&object, s), &image).unwrap();
        assert!(result.converged, "{s:e}: {:?}", result.termination);
        let angle = result.pose.angular_distance_rad(&reference.pose);
        let dt = (result.pose.translation / s - reference.pose.translation).norm();
        assert!(
            angle <= 1e-3 * sd_rotation && dt <= 1e-3 * sd_translation,
            "{s:e}: {angle:e} rad, {dt:e} mm"
        );
        assert!((result.rmse_px / reference.rmse_px - 1.0).abs() < 1e-9);
        let cov = result.covariance.unwrap();
        assert!((cov[(5, 5)] / (s * s) / cov_ref[(5, 5)] - 1.0).abs() < 1e-3);
    }
}

#[test]
fn magnitudes_beyond_the_supported_range_are_named_not_misdiagnosed() {
    let (camera, object, image, _) = reference_view();
    let err = solve_pnp(&camera, &scaled(&object, 1e200), &image).unwrap_err();
    assert!(
        matches!(err, PnpError::TooLarge { which: "object", index: 0, value } if value > 1e200),
        "{err}"
    );
    let message = err.to_string();
    assert!(
        message.contains("1e100") && !message.contains("coincide"),
        "{message}"
    );

    let err = solve_pnp(&camera, &scaled(&object, 1e-200), &image).unwrap_err();
    assert!(
        matches!(err, PnpError::TooSmall { size } if size < 1e-197),
        "{err}"
    );
    let message = err.to_string();
    assert!(
        message.contains("1e-100") && !message.contains("coincide"),
        "{message}"
    );

    let mut far = image.clone();
    far[3].x = 3e150;
    let err = solve_pnp(&camera, &object, &far).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::TooLarge {
                which: "image",
                index: 3,
                ..
            }
        ),
        "{err}"
    );

    // A focal length so small that the normalised rays leave the range.
    let tiny_focal = Camera::ideal(1e-99, 640, 480).unwrap();
    let err = solve_pnp(&tiny_focal, &object, &image).unwrap_err();
    assert!(
        matches!(
            err,
            PnpError::TooLarge {
                which: "normalised image",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn coincidence_is_judged_relative_to_the_coordinates() {
    let camera = Camera::telephoto_640x480();
    let truth = facing(2000.0);
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    // Spread 1e-5 about a point 1e6 from the origin: below the coordinates' rounding.
    let blob: Vec<_> = random_cloud(&mut rng)
        .iter()
        .map(|p| Vector3::new(1e6, 0.0, 0.0) + p * 4e-8)
        .collect();
    let image = vec![Vector2::new(320.0, 240.0); blob.len()];
    let err = solve_pnp(&camera, &blob, &image).unwrap_err();
    assert!(
        matches!(&err, PnpError::Degenerate(m) if m.contains("coincide")),
        "{err}"
    );
    // The paper-sized cloud in units of 1e-60: tiny, well shaped, solved.
    let cloud = random_cloud(&mut rng);
    let image = project_all(&camera, &truth, &cloud);
    let tiny: Vec<_> = cloud.iter().map(|p| p * 1e-60).collect();
    let result = solve_pnp(&camera, &tiny, &image).unwrap();
    assert!(result.pose.angular_distance_rad(&truth) < 1e-9);
    assert!((result.pose.translation / 1e-60 - truth.translation).norm() < 1e-6);
}
