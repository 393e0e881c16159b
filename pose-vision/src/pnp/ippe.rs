//! Plane-based starts: the homography from the points' best-fit plane to the image, and the two
//! rotations that IPPE (Collins & Bartoli, "Infinitesimal Plane-based Pose Estimation", IJCV
//! 2014) reads from it.
//!
//! A plane seen in perspective is consistent with two tilts of it, mirror images about the line
//! of sight (the flip ambiguity, see the domain notes); at a distance and near head-on both fit
//! the image almost equally well, and which one the noise favours is a coin toss. IPPE returns
//! both in closed form from the homography's first-order behaviour at one point (the plane's
//! centroid): the camera-frame plane's 2×2 Jacobian determines the rotation up to exactly that
//! reflection. Refining both and keeping the better minimum is what makes a planar or nearly
//! planar start land in the global minimum rather than in whichever the decomposition of `H`
//! happened to pick.

use nalgebra::{Matrix2, Matrix3, Rotation3, Vector2, Vector3};

use super::PnpError;
use super::linalg::normalised_dlt;
use super::shape::PointShape;

/// `|H₃₃|` (after the normalisations are undone, `H` scaled to unit norm) at most this: the
/// plane's centroid maps to infinity, i.e. the camera centre lies on the plane.
const CENTROID_AT_INFINITY: f64 = 1e-12;

/// The two IPPE rotations (object frame → camera frame) for object points whose best-fit plane
/// is `shape`'s first two principal axes; the out-of-plane coordinate is dropped.
///
/// # Errors
/// [`PnpError::Singular`] when the homography is not determined or maps the plane's centroid to
/// infinity.
pub(super) fn plane_rotations(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    shape: &PointShape,
) -> Result<[Rotation3<f64>; 2], PnpError> {
    let h = homography(object, image, shape)?;
    let [a, b] = ippe_rotations(&h)?;
    // The IPPE rotations act on plane coordinates `axes·(p − c)`; the centroid's offset goes into
    // the translation, fitted afterwards.
    let axes = Rotation3::from_matrix_unchecked(shape.axes);
    Ok([a * axes, b * axes])
}

/// The rotation that, with its own translation, puts the plane's points where `rotation` puts
/// them mirrored through the camera centre (`p_cam → −p_cam`), which projects them to the same
/// image: a half turn about the plane's normal. For points behind the camera it is the start
/// that puts them in front: a plane seen nearly edge-on has a homography so poorly determined
/// by the noise that its decomposition can land on that side.
pub(super) fn through_camera(rotation: &Rotation3<f64>, shape: &PointShape) -> Rotation3<f64> {
    let normal = Vector3::from(shape.axes.row(2).transpose());
    rotation
        * Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(normal), std::f64::consts::PI)
}

/// The homography from in-plane coordinates `q = (axes·(p − c))_xy` (centroid at `q = 0`) to
/// normalised image coordinates, by the normalised DLT, scaled so that `H₃₃ = 1`.
fn homography(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    shape: &PointShape,
) -> Result<Matrix3<f64>, PnpError> {
    let plane: Vec<Vector2<f64>> = object
        .iter()
        .map(|p| (shape.axes * (p - shape.centroid)).xy())
        .collect();
    let h: Matrix3<f64> = normalised_dlt(&plane, image, "the homography")?;
    let h = h / h.norm();
    if !(h[(2, 2)].is_finite() && h[(2, 2)].abs() > CENTROID_AT_INFINITY) {
        return Err(PnpError::Singular("the homography"));
    }
    Ok(h / h[(2, 2)])
}

/// IPPE's two rotations from a plane-to-image homography with `H₃₃ = 1` (IPPE's Algorithm 1).
///
/// With `v` the image of the plane origin and `J` the homography's 2×2 Jacobian there, a
/// rotation `Rᵥ` turns the optical axis onto the ray through `v`; in that rotated camera the
/// projection's Jacobian at the origin is `B`, and `A = B⁻¹J` is `1/z` times the upper-left 2×2
/// block of the plane's rotation. Its largest singular value is `1/z` (a rotation's 2×2 block
/// has largest singular value 1), so `R₂₂ = A/γ`; the block's completions to a rotation are the
/// two tilts, differing in the sign of the third row's first two entries and of the third
/// column's first two entries.
fn ippe_rotations(h: &Matrix3<f64>) -> Result<[Rotation3<f64>; 2], PnpError> {
    let v = Vector2::new(h[(0, 2)], h[(1, 2)]);
    let jac = Matrix2::new(
        h[(0, 0)] - h[(2, 0)] * v.x,
        h[(0, 1)] - h[(2, 1)] * v.x,
        h[(1, 0)] - h[(2, 0)] * v.y,
        h[(1, 1)] - h[(2, 1)] * v.y,
    );
    let rv = ray_rotation(&v);
    // B = [I₂ | −v]·Rᵥ[:, 0..2].
    let b = rv.fixed_view::<2, 2>(0, 0) - v * rv.fixed_view::<1, 2>(2, 0);
    let a = b
        .try_inverse()
        .map(|bi| bi * jac)
        .ok_or(PnpError::Singular("the homography"))?;
    // Largest singular value in closed form: the square root of AAᵀ's largest eigenvalue.
    let aat = a * a.transpose();
    let (mean, half_gap) = (
        0.5 * (aat[(0, 0)] + aat[(1, 1)]),
        (0.25 * (aat[(0, 0)] - aat[(1, 1)]).powi(2) + aat[(0, 1)].powi(2)).sqrt(),
    );
    let gamma = (mean + half_gap).sqrt();
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(PnpError::Singular("the homography"));
    }
    let r22 = a / gamma;
    // The two unit columns [R₂₂ e_j; b_j]: b_j² = 1 − ‖R₂₂ e_j‖², and b₁b₂ = h₁₂ makes them
    // orthogonal (h = I − R₂₂ᵀR₂₂ has rank 1 because R₂₂'s largest singular value is 1).
    let hm = Matrix2::identity() - r22.transpose() * r22;
    let b1 = hm[(0, 0)].max(0.0).sqrt();
    let b2 = hm[(1, 1)]
        .max(0.0)
        .sqrt()
        .copysign(if hm[(0, 1)] < 0.0 { -1.0 } else { 1.0 });
    let c1 = Vector3::new(r22[(0, 0)], r22[(1, 0)], b1);
    let c2 = Vector3::new(r22[(0, 1)], r22[(1, 1)], b2);
    let c3 = c1.cross(&c2);
    let first = Matrix3::from_columns(&[c1, c2, c3]);
    // The mirror image: third row's first two entries and third column's first two negated.
    let mut second = first;
    second[(2, 0)] = -b1;
    second[(2, 1)] = -b2;
    second[(0, 2)] = -c3.x;
    second[(1, 2)] = -c3.y;
    Ok([
        Rotation3::from_matrix_unchecked(rv * first),
        Rotation3::from_matrix_unchecked(rv * second),
    ])
}

/// The rotation about `ẑ × (v, 1)` that turns the optical axis onto the ray `(v, 1)`.
fn ray_rotation(v: &Vector2<f64>) -> Matrix3<f64> {
    let t = v.norm();
    if t == 0.0 {
        return Matrix3::identity();
    }
    let s = (1.0 + t * t).sqrt();
    let (cos, sin) = (1.0 / s, t / s);
    let k = Matrix3::new(0.0, 0.0, v.x, 0.0, 0.0, v.y, -v.x, -v.y, 0.0) / t;
    Matrix3::identity() + k * sin + k * k * (1.0 - cos)
}
