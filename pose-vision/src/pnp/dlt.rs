//! The 12-parameter DLT for non-coplanar points: `x ~ P·[X; 1]`, `P = s·[R | t]`.

use nalgebra::{Matrix3x4, Rotation3, Vector2, Vector3, Vector4};

use super::PnpError;
use super::linalg::{nearest_rotation, normalised_dlt};

/// The dof-corrected RMSE of the refined pose over that of the mirror-image DLT fit above which
/// the image is taken for a mirror image. Under the hypothesis of a valid view the squared ratio
/// is roughly F-distributed with `(2N − 6, 2N − 11)` degrees of freedom, whose 99.9 % quantile
/// stays below 6 (a ratio of 2.4) from [`WELL_DETERMINED_POINTS`] points on; on a mirrored object it
/// is the object's depth relief over the noise, typically 10 and more.
const MIRROR_RATIO: f64 = 3.0;

/// Fewer points than this leave the DLT's 11 parameters fewer than 11 redundant residuals, and
/// its fit follows the noise: its start is not trusted alone (with 8 points of two small
/// markers at 3 m it refines to a worse minimum now and then), and a mirror image is not judged
/// by its fit (valid views of 8 points reach a ratio of 3.4): the pose is returned as found.
pub(super) const WELL_DETERMINED_POINTS: usize = 11;

/// Pixels added to the mirror test's bound, far below any real corner noise, so that noise-free
/// views (both fits at rounding level) never count as mirrored.
const MIRROR_FLOOR_PX: f64 = 1e-3;

/// Whether `n` correspondences whose best pose has RMSE `pose_rmse_px` and whose mirror-image
/// DLT fit has RMSE `mirror_rmse_px` are a mirror image (see [`DltStart::mirror_residuals`]):
/// the pose's residual per degree of freedom clearly above the mirror fit's.
pub(super) fn is_mirror_image(pose_rmse_px: f64, mirror_rmse_px: f64, n: usize) -> bool {
    if n < WELL_DETERMINED_POINTS {
        return false;
    }
    let nf = n as f64;
    let pose_sigma = pose_rmse_px * (nf / (2.0 * nf - 6.0)).sqrt();
    let mirror_sigma = mirror_rmse_px * (nf / (2.0 * nf - 11.0)).sqrt();
    pose_sigma > MIRROR_RATIO * mirror_sigma + MIRROR_FLOOR_PX
}

/// What the DLT gives: a start rotation, and whether its projective fit is a mirror image.
pub(super) struct DltStart {
    /// The nearest rotation (SVD, det +1) to the left 3×3 block of `P`.
    pub rotation: Rotation3<f64>,
    /// When that block is a reflection (`det < 0` with the points in front): the sums of squared
    /// normalised residuals `(Σdx², Σdy²)` of the unconstrained `P`, which can represent one.
    pub mirror_residuals: Option<(f64, f64)>,
}

/// The DLT with Hartley normalisation, `P`'s sign chosen so that most points are in front of
/// the camera.
///
/// `P` is defined up to sign. The sign is taken from the points' depths, `P₃·[X; 1] = s·z`,
/// not from `det(P₁₂₃) > 0`: when the points are nearly coplanar the block's column along the
/// plane's normal is estimated from the small out-of-plane signal alone, noise can reverse it,
/// and then the determinant picks the wrong sign for the whole matrix. Near head-on views of the
/// paper's target at 2–3 m with 0.3–1 px noise (4 planar markers and one 60° facet visible) hit
/// this in 38–46 % of seeded views, every point then landing behind the camera. The depths are dominated
/// by the translation and keep their sign under that noise.
///
/// A block with `det < 0` once the depths are positive is a reflection. Usually that is noise in
/// the weakest column, which the nearest rotation absorbs; with small markers far away it happens
/// for well-spread points too (`σ3/σ2` up to 0.4 at 3 m, fx 600 px, 1 px). But it is also what
/// the image of a mirrored object (left-handed coordinates) or of points behind the camera gives,
/// which no pose explains. Only the refinement can tell the two apart, so the DLT reports the
/// reflection's own fit and the solver compares it with the refined pose's.
///
/// # Errors
/// [`PnpError::Singular`] when the DLT is not determined.
pub(super) fn dlt_start(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Result<DltStart, PnpError> {
    let mut p: Matrix3x4<f64> = normalised_dlt(object, image, "the DLT")?;
    let homogeneous = |x: &Vector3<f64>| Vector4::new(x.x, x.y, x.z, 1.0);
    let in_front = object
        .iter()
        .filter(|x| (p.row(2) * homogeneous(x))[0] > 0.0)
        .count();
    if 2 * in_front < object.len() {
        p = -p;
    }
    let block = p.fixed_columns::<3>(0).into_owned();
    let mirror_residuals = (block.determinant() < 0.0).then(|| {
        object
            .iter()
            .zip(image)
            .fold((0.0, 0.0), |(sx, sy), (x, xi)| {
                let q = p * homogeneous(x);
                let (dx, dy) = (q.x / q.z - xi.x, q.y / q.z - xi.y);
                (sx + dx * dx, sy + dy * dy)
            })
    });
    Ok(DltStart {
        rotation: nearest_rotation(&block, "the DLT")?,
        mirror_residuals,
    })
}
