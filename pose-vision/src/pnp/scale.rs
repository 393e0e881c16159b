//! Solving in units where the object points are of size one.
//!
//! PnP is scale-covariant: scaling the object points by `s` scales the translation by `s` and
//! leaves the rotation and the image alone. The solver uses that to work in units where the
//! largest object coordinate lies in `[0.5, 1)`, whatever the caller's units. The reason is the
//! refinement's conditioning: the rotation columns of the Jacobian grow with the points' size
//! and the translation columns do not, so in raw units their `JᵀJ` diagonals differ by about
//! the size squared, and beyond sizes of about 1e±5 the smaller one falls under the solver's
//! relative diagonal floor (`LmParams::diag_floor`, 1e-12) and is damped as if it were a
//! different problem. The factor is a power of two, so scaling and unscaling are exact.

use nalgebra::Vector3;

use super::PnpResult;
use crate::pose::Pose;

/// A power-of-two unit for the object points.
#[derive(Debug, Clone, Copy)]
pub(super) struct UnitScale {
    /// The size of one internal unit in the caller's units (a power of two).
    unit: f64,
}

impl UnitScale {
    /// The unit for finite points with a largest coordinate `m` in `(0, f64::MAX]`: `2^e` with
    /// `m/2^e ∈ [0.5, 1)`. Points all at the origin keep the unit 1 (they are refused as
    /// coincident later).
    pub fn of(object: &[Vector3<f64>]) -> Self {
        let size = object.iter().fold(0.0_f64, |m, p| m.max(p.amax()));
        if !(size > 0.0 && size.is_finite()) {
            return Self { unit: 1.0 };
        }
        // ⌊log2(size)⌋ + 1, corrected for the rounding of log2 near powers of two.
        let mut exp = size.log2().floor() as i32 + 1;
        if size / pow2(exp) >= 1.0 {
            exp += 1;
        } else if size / pow2(exp) < 0.5 {
            exp -= 1;
        }
        Self { unit: pow2(exp) }
    }

    /// Object points in internal units.
    pub fn points(&self, object: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        object.iter().map(|p| p / self.unit).collect()
    }

    /// A pose in the caller's units taken to internal units.
    pub fn pose_in(&self, pose: &Pose) -> Pose {
        Pose::new(pose.rotation, pose.translation / self.unit)
    }

    /// A pose in internal units taken to the caller's units.
    pub fn pose_out(&self, pose: &Pose) -> Pose {
        Pose::new(pose.rotation, pose.translation * self.unit)
    }

    /// A result in internal units taken to the caller's units: the translation and the
    /// translation rows and columns of the covariance.
    pub fn result_out(&self, mut result: PnpResult) -> PnpResult {
        result.pose = self.pose_out(&result.pose);
        if let Some(cov) = result.covariance.as_mut() {
            for i in 0..6 {
                for j in 0..6 {
                    let k = i32::from(i >= 3) + i32::from(j >= 3);
                    cov[(i, j)] *= self.unit.powi(k);
                }
            }
        }
        result
    }
}

/// `2^e` for the exponents [`UnitScale::of`] produces (normal range, so exact).
fn pow2(e: i32) -> f64 {
    2.0_f64.powi(e)
}
