//! Rigid poses and rotation parametrisations, with the one convention of the workspace.
//!
//! # Convention
//! A [`Pose`] maps object (target) coordinates into camera coordinates:
//!
//! ```text
//! p_cam = R · p_obj + t
//! ```
//!
//! Roll, pitch and yaw are Z-Y-X Tait–Bryan angles in **degrees**:
//! `R = Rz(yaw) · Ry(pitch) · Rx(roll)`. The Rodrigues vector `r = θ·k` (radians, axis `k`) is the
//! one OpenCV uses for `rvec`. Translations carry the units of the points (mm in this workspace).

use std::ops::Mul;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3, Vector6};

use crate::error::{Result, VisionError};

/// Default gimbal-lock tolerance of [`Pose::rpy_deg`]: |pitch| within this many degrees of 90°
/// is reported as [`VisionError::GimbalLock`]. At 0.1° from the pole an error of 1e-3 in the
/// matrix already moves roll/yaw by about 0.6°, which is the size of the errors the paper models.
pub const GIMBAL_LOCK_TOL_DEG: f64 = 0.1;

/// Below this θ² the Rodrigues coefficients use their Taylor series (exact to f64 precision
/// there), because the closed forms cancel catastrophically near θ = 0.
const SERIES_THETA2: f64 = 1e-4;

/// Coefficients of `R(r) = I + a·[r]× + b·[r]×²` and of their gradients `∇a = c·r`, `∇b = d·r`,
/// with `a = sinθ/θ`, `b = (1−cosθ)/θ²`, `c = a'(θ)/θ`, `d = b'(θ)/θ`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RodriguesCoeffs {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
}

impl RodriguesCoeffs {
    pub(crate) fn new(r: &Vector3<f64>) -> Self {
        let t2 = r.norm_squared();
        if t2 < SERIES_THETA2 {
            let t4 = t2 * t2;
            Self {
                a: 1.0 - t2 / 6.0 + t4 / 120.0,
                b: 0.5 - t2 / 24.0 + t4 / 720.0,
                c: -1.0 / 3.0 + t2 / 30.0 - t4 / 840.0,
                d: -1.0 / 12.0 + t2 / 180.0 - t4 / 6720.0,
            }
        } else {
            let t = t2.sqrt();
            let (s, co) = t.sin_cos();
            let a = s / t;
            let b = (1.0 - co) / t2;
            Self {
                a,
                b,
                c: (co - a) / t2,
                d: (a - 2.0 * b) / t2,
            }
        }
    }

    /// The rotation matrix `I + a·K + b·K²`.
    pub(crate) fn matrix(&self, r: &Vector3<f64>) -> Matrix3<f64> {
        let k = r.cross_matrix();
        Matrix3::identity() + k * self.a + k * k * self.b
    }

    /// `∂(R(r)·p)/∂r`, exact, from differentiating `p + a·(r×p) + b·r×(r×p)`.
    pub(crate) fn d_rotated_d_r(&self, r: &Vector3<f64>, p: &Vector3<f64>) -> Matrix3<f64> {
        let rxp = r.cross(p);
        let rxrxp = r.cross(&rxp);
        let rp = r.dot(p);
        let d_rxrxp = r * p.transpose() + Matrix3::identity() * rp - p * r.transpose() * 2.0;
        rxp * (r.transpose() * self.c) - p.cross_matrix() * self.a
            + rxrxp * (r.transpose() * self.d)
            + d_rxrxp * self.b
    }
}

/// The rotation of a Rodrigues vector (radians), exact near θ = 0.
pub fn rotation_from_rodrigues(r: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(RodriguesCoeffs::new(r).matrix(r))
}

/// `R(r)·p` and its exact Jacobian `∂(R(r)·p)/∂r` (3×3), for Levenberg–Marquardt on `rvec`.
pub fn rotate_rodrigues(r: &Vector3<f64>, p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let co = RodriguesCoeffs::new(r);
    (co.matrix(r) * p, co.d_rotated_d_r(r, p))
}

/// The Rodrigues vector of a rotation, with θ ∈ [0, π].
///
/// Goes through the unit quaternion (Shepperd's branch-wise extraction in nalgebra), which is
/// accurate near θ = 0 and near θ = π, where the trace formula `acos((tr R − 1)/2)` loses half the
/// digits and the axis from `R − Rᵀ` vanishes.
pub fn rodrigues_from_rotation(rot: &Rotation3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(rot);
    // q and −q are the same rotation; w ≥ 0 picks θ ≤ π.
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let n = v.norm();
    // θ = 2·atan2(n, w); the scale θ/n tends to 2/w as n → 0.
    let scale = if n < 1e-12 {
        2.0 / w
    } else {
        2.0 * n.atan2(w) / n
    };
    v * scale
}

/// `R = Rz(yaw)·Ry(pitch)·Rx(roll)` from roll, pitch, yaw in degrees.
pub fn rotation_from_rpy_deg(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Rotation3<f64> {
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), roll_deg.to_radians());
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch_deg.to_radians());
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
    rz * ry * rx
}

/// `[roll, pitch, yaw]` in degrees (Z-Y-X) of a rotation, pitch ∈ [−90°, 90°], roll and yaw in
/// (−180°, 180°].
///
/// # Errors
/// [`VisionError::GimbalLock`] when |pitch| is within `tolerance_deg` of 90°: there only
/// roll − yaw (or roll + yaw) is determined, and any split would be arbitrary.
pub fn rpy_deg_from_rotation(rot: &Rotation3<f64>, tolerance_deg: f64) -> Result<[f64; 3]> {
    let m = rot.matrix();
    // atan2 of −R20 against the column norm is accurate at every pitch, unlike asin(−R20).
    let pitch = (-m[(2, 0)]).atan2(m[(0, 0)].hypot(m[(1, 0)]));
    let pitch_deg = pitch.to_degrees();
    // A NaN matrix lands here too: no angles can be read from it.
    let margin = 90.0 - pitch_deg.abs();
    if margin.is_nan() || margin <= tolerance_deg {
        return Err(VisionError::GimbalLock {
            pitch_deg,
            tolerance_deg,
        });
    }
    let roll = m[(2, 1)].atan2(m[(2, 2)]);
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    Ok([roll.to_degrees(), pitch_deg, yaw.to_degrees()])
}

/// Angle (radians, in [0, π]) of the relative rotation `aᵀ·b`, computed from the quaternion so
/// that small angles keep full precision.
pub fn angular_distance(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let q = UnitQuaternion::from_rotation_matrix(&(a.inverse() * b));
    2.0 * q.imag().norm().atan2(q.w.abs())
}

/// The farthest the tools place the target from the camera (mm): 1 km, far beyond any robot
/// cell, where a 250 mm target is a few pixels even through a telephoto lens. Beyond it a
/// rendered frame or a visibility sweep would be numbers without meaning (at 1e20 mm every
/// corner projects onto the principal point).
pub const MAX_DISTANCE_MM: f64 = 1e6;

/// The largest magnitude of an angle given in degrees that a pose is built from (ten thousand
/// degrees, some 28 turns). Far beyond it an angle has lost the digits that place it within a
/// turn: at 1e17° a step of one unit in the last place is more than a turn.
pub const MAX_ANGLE_DEG: f64 = 1e4;

/// A rigid transform from the object (target) frame to the camera frame: `p_cam = R·p_obj + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `R`: rotates object-frame vectors into the camera frame.
    pub rotation: Rotation3<f64>,
    /// `t`: the object origin in camera coordinates (units of the points, mm here).
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    /// A pose from its rotation and translation.
    pub fn new(rotation: Rotation3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// The identity transform.
    pub fn identity() -> Self {
        Self::new(Rotation3::identity(), Vector3::zeros())
    }

    /// From a Rodrigues vector `rvec` (radians) and a translation `tvec` (OpenCV's pair).
    pub fn from_rodrigues(rvec: &Vector3<f64>, tvec: &Vector3<f64>) -> Self {
        Self::new(rotation_from_rodrigues(rvec), *tvec)
    }

    /// From the 6-vector `[rx, ry, rz, tx, ty, tz]` that [`crate::Camera::project_params`] and the
    /// PnP refinement use.
    pub fn from_params(p: &Vector6<f64>) -> Self {
        Self::from_rodrigues(
            &p.fixed_rows::<3>(0).into_owned(),
            &p.fixed_rows::<3>(3).into(),
        )
    }

    /// `[rx, ry, rz, tx, ty, tz]`: Rodrigues vector (θ ≤ π) then translation.
    pub fn params(&self) -> Vector6<f64> {
        let r = self.rodrigues();
        let t = self.translation;
        Vector6::new(r.x, r.y, r.z, t.x, t.y, t.z)
    }

    /// From a unit quaternion and a translation.
    pub fn from_quaternion(q: &UnitQuaternion<f64>, translation: &Vector3<f64>) -> Self {
        Self::new(q.to_rotation_matrix(), *translation)
    }

    /// From roll, pitch, yaw in degrees (Z-Y-X, see the module docs) and a translation.
    pub fn from_rpy_deg(roll_deg: f64, pitch_deg: f64, yaw_deg: f64, t: &Vector3<f64>) -> Self {
        Self::new(rotation_from_rpy_deg(roll_deg, pitch_deg, yaw_deg), *t)
    }

    /// The rotation matrix `R`.
    pub fn matrix(&self) -> Matrix3<f64> {
        *self.rotation.matrix()
    }

    /// The Rodrigues vector of `R` (radians, θ ∈ [0, π]).
    pub fn rodrigues(&self) -> Vector3<f64> {
        rodrigues_from_rotation(&self.rotation)
    }

    /// The unit quaternion of `R`.
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&self.rotation)
    }

    /// `[roll, pitch, yaw]` in degrees with the default tolerance [`GIMBAL_LOCK_TOL_DEG`].
    ///
    /// # Errors
    /// [`VisionError::GimbalLock`], see [`rpy_deg_from_rotation`].
    pub fn rpy_deg(&self) -> Result<[f64; 3]> {
        rpy_deg_from_rotation(&self.rotation, GIMBAL_LOCK_TOL_DEG)
    }

    /// `R·p + t`.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The inverse transform (camera → object): `Rᵀ`, `−Rᵀ·t`.
    pub fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self::new(r, -(r * self.translation))
    }

    /// `self ∘ other`: first `other`, then `self` (`(a * b).transform_point(p) = a(b(p))`).
    pub fn compose(&self, other: &Pose) -> Self {
        Self::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    /// Angle between the two rotations in radians, in [0, π].
    pub fn angular_distance_rad(&self, other: &Pose) -> f64 {
        angular_distance(&self.rotation, &other.rotation)
    }

    /// Angle between the two rotations in degrees, in [0, 180].
    pub fn angular_distance_deg(&self, other: &Pose) -> f64 {
        self.angular_distance_rad(other).to_degrees()
    }
}

impl Mul for Pose {
    type Output = Pose;
    fn mul(self, rhs: Pose) -> Pose {
        self.compose(&rhs)
    }
}

impl Mul<&Pose> for &Pose {
    type Output = Pose;
    fn mul(self, rhs: &Pose) -> Pose {
        self.compose(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn rvec_strategy() -> impl Strategy<Value = Vector3<f64>> {
        // Axis from a random vector, angle up to π: covers all rotations.
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, 0.0..PI)
            .prop_filter("axis needs length", |(x, y, z, _)| {
                x * x + y * y + z * z > 1e-3
            })
            .prop_map(|(x, y, z, t)| Vector3::new(x, y, z).normalize() * t)
    }

    #[test]
    fn yaw_90_maps_x_to_y() {
        let p = Pose::from_rpy_deg(0.0, 0.0, 90.0, &Vector3::zeros());
        assert_relative_eq!(
            p.transform_point(&Vector3::x()),
            Vector3::y(),
            epsilon = 1e-15
        );
    }

    #[test]
    fn roll_and_pitch_closed_forms() {
        let roll = Pose::from_rpy_deg(90.0, 0.0, 0.0, &Vector3::zeros());
        assert_relative_eq!(
            roll.transform_point(&Vector3::y()),
            Vector3::z(),
            epsilon = 1e-15
        );
        let pitch = Pose::from_rpy_deg(0.0, 90.0, 0.0, &Vector3::zeros());
        assert_relative_eq!(
            pitch.transform_point(&Vector3::z()),
            Vector3::x(),
            epsilon = 1e-15
        );
    }

    #[test]
    fn rpy_order_matches_nalgebra_euler() {
        // nalgebra's from_euler_angles(roll, pitch, yaw) is documented as Rz·Ry·Rx as well.
        let ours = rotation_from_rpy_deg(10.0, -20.0, 30.0);
        let theirs = Rotation3::from_euler_angles(
            10f64.to_radians(),
            -20f64.to_radians(),
            30f64.to_radians(),
        );
        assert_relative_eq!(ours.matrix(), theirs.matrix(), epsilon = 1e-15);
    }

    #[test]
    fn gimbal_lock_is_detected() {
        for pitch in [90.0, -90.0, 89.95, -89.999] {
            let p = Pose::from_rpy_deg(10.0, pitch, 20.0, &Vector3::zeros());
            assert!(
                matches!(p.rpy_deg(), Err(VisionError::GimbalLock { .. })),
                "pitch {pitch}"
            );
        }
        let ok = Pose::from_rpy_deg(10.0, 89.8, 20.0, &Vector3::zeros());
        let rpy = ok.rpy_deg().unwrap();
        assert_relative_eq!(rpy[1], 89.8, epsilon = 1e-9);
    }

    #[test]
    fn rodrigues_known_values_and_pi() {
        let r = Vector3::new(0.0, 0.0, PI / 2.0);
        let rot = rotation_from_rodrigues(&r);
        assert_relative_eq!(rot * Vector3::x(), Vector3::y(), epsilon = 1e-15);
        // Exactly π about a skew axis: the sign of the axis is free, the rotation is not.
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        let rot = rotation_from_rodrigues(&(axis * PI));
        let back = rodrigues_from_rotation(&rot);
        assert_relative_eq!(back.norm(), PI, epsilon = 1e-12);
        assert_relative_eq!(back.normalize().dot(&axis).abs(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(
            rotation_from_rodrigues(&back).matrix(),
            rot.matrix(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn rodrigues_tiny_angles_keep_precision() {
        for t in [0.0, 1e-15, 1e-9, 1e-5, 9.99e-3, 1.01e-2] {
            let r = Vector3::new(0.3, -0.4, 0.5).normalize() * t;
            let back = rodrigues_from_rotation(&rotation_from_rodrigues(&r));
            assert!((back - r).norm() <= 1e-15 + 1e-12 * t, "θ = {t}: {back:?}");
        }
        // The series branch agrees with the closed form at the switch.
        let r = Vector3::new(0.0, 0.0, 9.9e-3);
        let closed = Rotation3::from_scaled_axis(r);
        assert_relative_eq!(
            rotation_from_rodrigues(&r).matrix(),
            closed.matrix(),
            epsilon = 1e-16
        );
    }

    #[test]
    fn rotation_jacobian_matches_finite_differences() {
        let p = Vector3::new(30.0, -20.0, 100.0);
        for r in [
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(1e-3, 2e-3, -1e-3),
            Vector3::zeros(),
            Vector3::new(0.0, 3.0, 0.1),
        ] {
            let (_, j) = rotate_rodrigues(&r, &p);
            let h = 1e-6;
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = h;
                let fd = (rotate_rodrigues(&(r + e), &p).0 - rotate_rodrigues(&(r - e), &p).0)
                    / (2.0 * h);
                assert_relative_eq!(
                    j.column(k).into_owned(),
                    fd,
                    epsilon = 1e-6,
                    max_relative = 1e-6
                );
            }
        }
    }

    #[test]
    fn compose_and_inverse_identities() {
        let a = Pose::from_rpy_deg(10.0, 20.0, -30.0, &Vector3::new(1.0, 2.0, 3.0));
        let b = Pose::from_rodrigues(&Vector3::new(0.3, 0.1, -0.7), &Vector3::new(-5.0, 0.0, 9.0));
        let p = Vector3::new(4.0, -1.0, 2.5);
        assert_relative_eq!(
            (a * b).transform_point(&p),
            a.transform_point(&b.transform_point(&p)),
            epsilon = 1e-12
        );
        let id = a * a.inverse();
        assert_relative_eq!(id.matrix(), Matrix3::identity(), epsilon = 1e-15);
        assert_relative_eq!(id.translation, Vector3::zeros(), epsilon = 1e-14);
        assert_relative_eq!(
            a.inverse().transform_point(&a.transform_point(&p)),
            p,
            epsilon = 1e-13
        );
        assert_relative_eq!(a.angular_distance_deg(&a), 0.0, epsilon = 1e-12);
        let c = Pose::from_rpy_deg(0.0, 0.0, 25.0, &Vector3::zeros());
        assert_relative_eq!(
            Pose::identity().angular_distance_deg(&c),
            25.0,
            epsilon = 1e-12
        );
    }

    proptest! {
        #[test]
        fn rodrigues_matrix_quaternion_round_trip(r in rvec_strategy()) {
            let pose = Pose::from_rodrigues(&r, &Vector3::zeros());
            let back = pose.rodrigues();
            // Same rotation (axis sign may flip only at θ = π).
            prop_assert!(pose.angular_distance_rad(&Pose::from_rodrigues(&back, &Vector3::zeros())) < 1e-12);
            if r.norm() < PI - 1e-6 {
                prop_assert!((back - r).norm() < 1e-11);
            }
            let via_q = Pose::from_quaternion(&pose.quaternion(), &Vector3::zeros());
            prop_assert!((via_q.matrix() - pose.matrix()).norm() < 1e-14);
        }

        #[test]
        fn rpy_round_trip(roll in -179.0..179.0f64, pitch in -89.0..89.0f64, yaw in -179.0..179.0f64) {
            let pose = Pose::from_rpy_deg(roll, pitch, yaw, &Vector3::zeros());
            let rpy = pose.rpy_deg().unwrap();
            prop_assert!((rpy[0] - roll).abs() < 1e-9);
            prop_assert!((rpy[1] - pitch).abs() < 1e-9);
            prop_assert!((rpy[2] - yaw).abs() < 1e-9);
            // And through the other parametrisations.
            let again = Pose::from_rodrigues(&pose.rodrigues(), &Vector3::zeros()).rpy_deg().unwrap();
            prop_assert!((again[0] - roll).abs() < 1e-8 && (again[2] - yaw).abs() < 1e-8);
        }

        #[test]
        fn angular_distance_is_the_relative_angle(r in rvec_strategy(), s in rvec_strategy()) {
            let a = Pose::from_rodrigues(&r, &Vector3::zeros());
            let b = Pose::from_rodrigues(&s, &Vector3::zeros());
            let rel = (a.inverse() * b).rodrigues().norm();
            prop_assert!((a.angular_distance_rad(&b) - rel).abs() < 1e-10);
            prop_assert!((a.angular_distance_rad(&b) - b.angular_distance_rad(&a)).abs() < 1e-12);
        }
    }
}
