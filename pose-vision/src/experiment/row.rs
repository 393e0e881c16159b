//! The data set's rows: a probe pose in the tracker's user frame as the paper's six numbers.
//!
//! A row is `[Tx, Ty, Tz, roll, pitch, yaw]`: the probe origin in the tracker's user frame (mm)
//! and the Z-Y-X angles (degrees, as [`Pose`] defines them) of `R_ref⁻¹·R`, the probe's
//! orientation `R` relative to a **reference orientation** `R_ref`. The reference is the probe's
//! nominal orientation at the run's facing pose, so the angles are the excursions of the
//! orientation program (within ±25°/±20°/±25° with the paper's defaults), far from ±180° and
//! from gimbal lock. The camera's estimate (x) and the tracker's measurement (y) use the same
//! reference, so `x − y` is the estimate's error.

use nalgebra::Rotation3;

use crate::error::Result;
use crate::pose::{Pose, rpy_deg_from_rotation};

/// The data set's column names, in the order of [`super::simulate::Frame`]'s fields: time,
/// trajectory, test point, detected markers, the estimate x, the tracker's y.
pub const COLUMNS: [&str; 16] = [
    "t",
    "trajectory",
    "stop",
    "visible_markers",
    "x_tx",
    "x_ty",
    "x_tz",
    "x_roll",
    "x_pitch",
    "x_yaw",
    "y_tx",
    "y_ty",
    "y_tz",
    "y_roll",
    "y_pitch",
    "y_yaw",
];

/// Converts poses to rows about a reference orientation (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowConvention {
    reference: Rotation3<f64>,
}

impl RowConvention {
    /// Rows relative to `reference` (probe → tracker user frame).
    pub fn new(reference: Rotation3<f64>) -> Self {
        Self { reference }
    }

    /// The reference orientation.
    pub fn reference(&self) -> &Rotation3<f64> {
        &self.reference
    }

    /// `[Tx, Ty, Tz, roll, pitch, yaw]` of a probe pose (probe → tracker user frame).
    ///
    /// # Errors
    /// [`crate::VisionError::GimbalLock`] when the relative pitch is within
    /// [`crate::pose::GIMBAL_LOCK_TOL_DEG`] of ±90°.
    pub fn row(&self, pose: &Pose) -> Result<[f64; 6]> {
        self.row_with_tolerance(pose, crate::pose::GIMBAL_LOCK_TOL_DEG)
    }

    fn row_with_tolerance(&self, pose: &Pose, tolerance_deg: f64) -> Result<[f64; 6]> {
        let [roll, pitch, yaw] =
            rpy_deg_from_rotation(&(self.reference.inverse() * pose.rotation), tolerance_deg)?;
        let t = pose.translation;
        Ok([t.x, t.y, t.z, roll, pitch, yaw])
    }

    /// [`RowConvention::row`] without the gimbal-lock test, for the tracker's measurements, which
    /// a checked scenario keeps within 55° of the reference (45° of orientation program and 10°
    /// of registration); only a non-finite pose gives NaN angles.
    pub fn row_unchecked(&self, pose: &Pose) -> [f64; 6] {
        let t = pose.translation;
        // A tolerance below zero never reports gimbal lock; the error is left for NaN input.
        self.row_with_tolerance(pose, -1.0)
            .unwrap_or([t.x, t.y, t.z, f64::NAN, f64::NAN, f64::NAN])
    }

    /// The pose of a row (the inverse of [`RowConvention::row`]).
    pub fn pose(&self, row: &[f64; 6]) -> Pose {
        let [x, y, z, roll, pitch, yaw] = *row;
        let relative = Pose::from_rpy_deg(roll, pitch, yaw, &[x, y, z].into());
        Pose::new(self.reference * relative.rotation, relative.translation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_from_rpy_deg;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    #[test]
    fn rows_are_angles_about_the_reference_and_invert() {
        let reference = rotation_from_rpy_deg(170.0, -35.0, 60.0);
        let rows = RowConvention::new(reference);
        let pose = Pose::new(
            reference * rotation_from_rpy_deg(10.0, -20.0, 5.0),
            Vector3::new(1.0, -2.0, 1800.0),
        );
        let row = rows.row(&pose).unwrap();
        let expected = [1.0, -2.0, 1800.0, 10.0, -20.0, 5.0];
        for (a, b) in row.iter().zip(&expected) {
            assert_relative_eq!(a, b, epsilon = 1e-9);
        }
        assert_eq!(rows.row_unchecked(&pose), row);
        let back = rows.pose(&row);
        assert!(back.angular_distance_rad(&pose) < 1e-12);
        assert_relative_eq!(back.translation, pose.translation, epsilon = 1e-12);
        // At the reference itself the angles are zero, wherever the reference is.
        let at_reference = rows.row(&Pose::new(reference, Vector3::zeros())).unwrap();
        assert!(at_reference[3..].iter().all(|a| a.abs() < 1e-12));
    }

    #[test]
    fn gimbal_lock_is_reported_for_estimates() {
        let rows = RowConvention::new(Rotation3::identity());
        let locked = Pose::from_rpy_deg(0.0, 90.0, 0.0, &Vector3::zeros());
        assert!(rows.row(&locked).is_err());
        assert!(rows.row_unchecked(&locked)[4].is_finite());
    }
}
