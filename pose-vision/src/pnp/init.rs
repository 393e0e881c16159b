//! The public closed-form start and the checks and image preparation the starts share.

use nalgebra::{Vector2, Vector3};

use super::shape::{COLLINEAR_REL, PointShape};
use super::starts::Starts;
use super::{PnpError, check_input};
use crate::camera::Camera;
use crate::pose::Pose;

/// The closed-form pose with the default planarity threshold: of the starts the solver refines
/// first (see [`PnpSolver::solve`](super::PnpSolver::solve)), the one with the lowest
/// reprojection error. The solver's fallback starts, which it adds only when a refinement does
/// not converge, are not considered.
///
/// # Errors
/// [`PnpError`] for too few, mismatched, non-finite, out-of-range or degenerate points, points
/// behind the camera for every start, or a singular system.
pub fn initial_pose(
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Result<Pose, PnpError> {
    check_input(object, image)?;
    // In the caller's units: the closed forms are scale-free (Hartley's normalisation, the
    // relative shape tests), and within the supported magnitudes the translation fit's sums
    // stay far from overflow; only the refinement needs the internal units.
    let starts = Starts::new(
        camera,
        object,
        image,
        super::PnpParams::default().planarity_threshold,
    )?;
    let poses = starts.poses();
    let best = if poses.len() == 1 {
        &poses[0]
    } else {
        let cost = |pose: &Pose| reprojection_sq(camera, pose, object, image);
        poses
            .iter()
            .map(|pose| (cost(pose), pose))
            .reduce(|best, next| if next.0 < best.0 { next } else { best })
            .map_or(&poses[0], |(_, pose)| pose)
    };
    Ok(*best)
}

/// The checks that depend on the object points alone, as a batch applies them once for all its
/// cases: [`check_object_values`](super::check_object_values), at least 4 points, neither
/// coincident nor collinear.
///
/// # Errors
/// As [`initial_pose`], for those conditions.
pub(super) fn check_object(object: &[Vector3<f64>]) -> Result<(), PnpError> {
    super::check_object_values(object)?;
    check_count(object.len())?;
    PointShape::analyse(object).map(|_| ())
}

/// At least the 4 points any of the methods needs.
pub(super) fn check_count(n: usize) -> Result<(), PnpError> {
    if n < 4 {
        return Err(PnpError::TooFewPoints {
            method: "PnP",
            needed: 4,
            got: n,
        });
    }
    Ok(())
}

/// Undistorted normalised image coordinates (the rays `(x, y, 1)`), each within the supported
/// magnitude (a tiny focal length could push them out of it).
pub(super) fn normalised_image(
    camera: &Camera,
    image: &[Vector2<f64>],
) -> Result<Vec<Vector2<f64>>, PnpError> {
    // Without distortion, undistortion is the identity (exactly: Newton's first residual is 0).
    let normalised = if camera.distortion().iter().all(|&k| k == 0.0) {
        image
            .iter()
            .map(|uv| camera.pixel_to_normalized(uv))
            .collect::<Vec<_>>()
    } else {
        image
            .iter()
            .enumerate()
            .map(|(index, uv)| {
                camera
                    .undistort_pixel(uv)
                    .map_err(|source| PnpError::Undistort { index, source })
            })
            .collect::<Result<Vec<_>, _>>()?
    };
    super::check_points("normalised image", &normalised)?;
    Ok(normalised)
}

/// Rejects image points that coincide or lie on a line (a plane seen edge-on).
pub(super) fn check_image_spread(points: &[Vector2<f64>]) -> Result<(), PnpError> {
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vector2<f64>>() / n;
    let scatter = points.iter().fold(nalgebra::Matrix2::zeros(), |m, p| {
        let d = p - mean;
        m + d * d.transpose()
    });
    let eig = scatter.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if !(hi.is_finite() && hi > 0.0) || lo.max(0.0).sqrt() <= COLLINEAR_REL * hi.sqrt() {
        return Err(PnpError::Degenerate(
            "the image points are collinear or coincident (the target is seen edge-on)".to_owned(),
        ));
    }
    Ok(())
}

/// `‖r‖²` of a pose in pixels; infinite when a point is not in front of the camera.
fn reprojection_sq(
    camera: &Camera,
    pose: &Pose,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> f64 {
    object
        .iter()
        .zip(image)
        .map(|(p, uv)| {
            camera
                .project(pose, p)
                .map_or(f64::INFINITY, |q| (q - uv).norm_squared())
        })
        .sum()
}
