//! The orientation program: how the flange's orientation changes along the run.
//!
//! The paper says only that the orientation "changed continuously". Our program: the flange's
//! orientation in the base frame is
//!
//! ```text
//! R(ρ) = F · Rz(yaw(ρ)) · Ry(pitch(ρ)) · Rx(roll(ρ)),    sin(angle_a(ρ)) = sin(A_a) · sin(2π·c_a·ρ + φ_a)
//! ```
//!
//! - `F` is the nominal **facing** orientation, supplied by the caller (the rig chooses it so
//!   that the camera target faces the camera); the offsets turn the flange about its own axes.
//! - `ρ ∈ [0, 16]` is the run's **progress**: trajectory `k` runs from `ρ = k` to `k + 1` in
//!   proportion to the path length it has covered. The orientation is therefore a smooth
//!   function of path position: constant while the robot stops, and its rate is zero wherever
//!   the motion is at rest, so it is C² in time like the position.
//! - `c_a` cycles per trajectory, different and incommensurate for the three angles by default,
//!   so each trajectory starts at other phases and the 16 see different orientation sequences;
//!   the orientation is not a function of the position alone, which keeps the angles and the
//!   position of the data apart for a regression.
//!
//! Each angle swings smoothly between `±A_a`; it is a sinusoid in its sine rather than in
//! itself (within 0.3° of `A_a·sin(…)` at the default 25°, 1.9° at 45°) because the rotation
//! matrix needs only the angles' sines and cosines, `cos = √(1 − sin²)` for angles within ±45°,
//! which halves the trigonometry of sampling a run — the bulk of its cost.
//!
//! `F⁻¹·R` has Z-Y-X angles exactly `(roll, pitch, yaw)` and `|pitch| ≤ A_pitch ≤ 45°`, so the
//! offset is never within 45° of gimbal lock. The amplitudes are capped at 45° because the
//! paper's target is only claimed to be readable within ±90° of its axis, and the direction
//! from the camera to the target also swings by some 30° across the workspace: 45° of tilt on
//! top of that still leaves a margin.

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, VisionError};

/// Largest amplitude of an angle offset (degrees): see the [module docs](self).
pub const MAX_AMPLITUDE_DEG: f64 = 45.0;

/// Most cycles of an angle per trajectory; more would wobble the flange back and forth every
/// few hundred mm of path, which is not a robot test motion.
pub const MAX_CYCLES_PER_TRAJECTORY: f64 = 10.0;

/// The names of the three angles, for messages.
const AXES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Parameters of the orientation program, each `[roll, pitch, yaw]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrientationParams {
    /// Amplitude `A` of each angle about the facing orientation (degrees, in [0, 45]).
    pub amplitude_deg: [f64; 3],
    /// Cycles `c` of each angle per trajectory (in [0, 10]).
    pub cycles_per_trajectory: [f64; 3],
    /// Phase `φ` of each angle at the start of the run (degrees).
    pub phase_deg: [f64; 3],
}

impl Default for OrientationParams {
    /// ±25° roll, ±20° pitch, ±25° yaw; √2, φ (the golden ratio) and √3 cycles per trajectory,
    /// so no two trajectories repeat a phase; all phases 0, so the run starts at `F`.
    fn default() -> Self {
        Self {
            amplitude_deg: [25.0, 20.0, 25.0],
            cycles_per_trajectory: [1.414, 1.618, 1.732],
            phase_deg: [0.0; 3],
        }
    }
}

/// The three offset angles `[roll, pitch, yaw]` at one progress.
#[derive(Debug, Default)]
struct Offsets {
    sin: [f64; 3],
    cos: [f64; 3],
    /// Derivatives with respect to progress (radians per unit of progress).
    slope: [f64; 3],
}

/// A checked orientation program about a facing orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationProgram {
    facing: Rotation3<f64>,
    /// `sin(A)`.
    amplitude_sin: [f64; 3],
    /// `2π·c`: radians of phase per unit of progress.
    frequency: [f64; 3],
    phase: [f64; 3],
}

impl OrientationProgram {
    /// Checks the parameters and the facing orientation.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `orientation.amplitude_deg[i]`,
    /// `orientation.cycles_per_trajectory[i]` or `orientation.phase_deg[i]`, or `facing` when
    /// it is not a finite proper rotation (orthonormal to 1e-9, determinant +1).
    pub fn new(params: &OrientationParams, facing: &Rotation3<f64>) -> Result<Self> {
        let check =
            |field: &str, values: [f64; 3], ok: &dyn Fn(f64) -> bool, expected: &str| match values
                .iter()
                .position(|v| !ok(*v))
            {
                Some(i) => Err(VisionError::invalid(
                    format!("orientation.{field}[{i}]"),
                    values[i],
                    format!("{} {expected}", AXES[i]),
                )),
                None => Ok(()),
            };
        let in_range = |hi: f64| move |v: f64| (0.0..=hi).contains(&v);
        check(
            "amplitude_deg",
            params.amplitude_deg,
            &in_range(MAX_AMPLITUDE_DEG),
            "amplitude in [0°, 45°]",
        )?;
        check(
            "cycles_per_trajectory",
            params.cycles_per_trajectory,
            &in_range(MAX_CYCLES_PER_TRAJECTORY),
            "cycles per trajectory in [0, 10]",
        )?;
        check(
            "phase_deg",
            params.phase_deg,
            &|v: f64| v.is_finite(),
            "phase finite (degrees)",
        )?;
        let m = facing.matrix();
        let orthonormal = (m.transpose() * m - Matrix3::identity()).amax() < 1e-9;
        if !(orthonormal && m.determinant() > 0.0) {
            return Err(VisionError::invalid(
                "facing",
                format!("{m:?}"),
                "a proper rotation: finite, orthonormal, determinant +1",
            ));
        }
        Ok(Self {
            facing: *facing,
            amplitude_sin: params.amplitude_deg.map(|a| a.to_radians().sin()),
            frequency: params.cycles_per_trajectory.map(|c| TAU * c),
            phase: params.phase_deg.map(f64::to_radians),
        })
    }

    /// The facing orientation `F`.
    pub fn facing(&self) -> &Rotation3<f64> {
        &self.facing
    }

    /// The offsets `[roll, pitch, yaw]` at `progress`.
    fn angles(&self, progress: f64) -> Offsets {
        let mut out = Offsets::default();
        for a in 0..3 {
            let (sin_u, cos_u) = (self.frequency[a] * progress + self.phase[a]).sin_cos();
            let sin = self.amplitude_sin[a] * sin_u;
            // |angle| ≤ 45°: the cosine is positive and at least 1/√2.
            let cos = (1.0 - sin * sin).sqrt();
            out.sin[a] = sin;
            out.cos[a] = cos;
            // d/dρ asin(k·sin u) = k·u'·cos u / cos(angle).
            out.slope[a] = self.amplitude_sin[a] * self.frequency[a] * cos_u / cos;
        }
        out
    }

    /// The offsets `[roll, pitch, yaw]` from `F` at run progress `progress` (degrees).
    pub fn offset_rpy_deg(&self, progress: f64) -> [f64; 3] {
        self.angles(progress).sin.map(|s| s.asin().to_degrees())
    }

    /// The orientation `R` at `progress` and its angular velocity (rad/s, base frame) when the
    /// progress advances at `progress_rate` per second.
    pub fn evaluate(&self, progress: f64, progress_rate: f64) -> (Rotation3<f64>, Vector3<f64>) {
        let Offsets {
            sin: [sr, sp, sy],
            cos: [cr, cp, cy],
            slope,
        } = self.angles(progress);
        let [droll, dpitch, dyaw] = slope.map(|s| s * progress_rate);
        // Rz(ψ)·Ry(θ)·Rx(φ) written out from the sines and cosines.
        let offset = Rotation3::from_matrix_unchecked(Matrix3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        ));
        // Spatial angular velocity of Rz(ψ)·Ry(θ)·Rx(φ): ψ̇·z + θ̇·Rz(ψ)·y + φ̇·Rz(ψ)·Ry(θ)·x.
        let omega = Vector3::new(
            -dpitch * sy + droll * cy * cp,
            dpitch * cy + droll * sy * cp,
            dyaw - droll * sp,
        );
        (self.facing * offset, self.facing * omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{rodrigues_from_rotation, rotation_from_rpy_deg, rpy_deg_from_rotation};
    use approx::assert_relative_eq;

    fn facing() -> Rotation3<f64> {
        rotation_from_rpy_deg(170.0, -35.0, 60.0)
    }

    #[test]
    fn offsets_are_the_closed_form_and_read_back_as_rpy() {
        let params = OrientationParams::default();
        let prog = OrientationProgram::new(&params, &facing()).unwrap();
        for i in 0..=400 {
            let rho = 16.0 * i as f64 / 400.0;
            let got = prog.offset_rpy_deg(rho);
            let axes = params
                .amplitude_deg
                .iter()
                .zip(&params.cycles_per_trajectory);
            for (g, (amplitude, cycles)) in got.iter().zip(axes) {
                let k = amplitude.to_radians().sin();
                let want = (k * (TAU * cycles * rho).sin()).asin().to_degrees();
                assert_relative_eq!(*g, want, epsilon = 1e-12);
                assert!(g.abs() <= amplitude + 1e-12);
            }
            let (r, _) = prog.evaluate(rho, 0.0);
            let [roll, pitch, yaw] = got;
            let reference = facing() * rotation_from_rpy_deg(roll, pitch, yaw);
            assert_relative_eq!(r.matrix(), reference.matrix(), epsilon = 1e-14);
            let rpy = rpy_deg_from_rotation(&(facing().inverse() * r), 1.0).unwrap();
            assert_relative_eq!(Vector3::from(rpy), Vector3::from(got), epsilon = 1e-9);
        }
        // Phase 0: the run starts at the facing orientation.
        let (r0, _) = prog.evaluate(0.0, 1.0);
        assert_relative_eq!(r0.matrix(), facing().matrix(), epsilon = 1e-15);
    }

    /// ω from the closed form against the rotation's finite difference: `R(ρ+h)·R(ρ−h)ᵀ ≈
    /// exp([ω]×·2h/ρ̇)`.
    #[test]
    fn angular_velocity_matches_finite_differences() {
        let prog = OrientationProgram::new(&OrientationParams::default(), &facing()).unwrap();
        let rate = 0.003; // progress per second
        for i in 0..50 {
            let rho = 0.317 * i as f64;
            let (_, omega) = prog.evaluate(rho, rate);
            let dt = 1e-3;
            let (ra, _) = prog.evaluate(rho + rate * dt, rate);
            let (rb, _) = prog.evaluate(rho - rate * dt, rate);
            // Through the quaternion: the matrix's own axis-angle (acos of the trace) keeps
            // only half the digits at this small angle.
            let fd = rodrigues_from_rotation(&(ra * rb.inverse())) / (2.0 * dt);
            assert_relative_eq!(omega, fd, epsilon = 1e-12, max_relative = 1e-8);
        }
        // No motion of the progress, no rotation.
        assert_eq!(prog.evaluate(3.3, 0.0).1, Vector3::zeros());
    }

    #[test]
    fn invalid_parameters_name_the_field() {
        let name = |p: OrientationParams, f: Rotation3<f64>| match OrientationProgram::new(&p, &f) {
            Err(VisionError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        };
        let with = |edit: fn(&mut OrientationParams)| {
            let mut p = OrientationParams::default();
            edit(&mut p);
            p
        };
        let id = Rotation3::identity();
        assert_eq!(
            name(with(|p| p.amplitude_deg[1] = 45.5), id),
            "orientation.amplitude_deg[1]"
        );
        assert_eq!(
            name(with(|p| p.amplitude_deg[0] = -1.0), id),
            "orientation.amplitude_deg[0]"
        );
        assert_eq!(
            name(with(|p| p.amplitude_deg[2] = f64::NAN), id),
            "orientation.amplitude_deg[2]"
        );
        assert_eq!(
            name(with(|p| p.cycles_per_trajectory[2] = 11.0), id),
            "orientation.cycles_per_trajectory[2]"
        );
        assert_eq!(
            name(with(|p| p.phase_deg[0] = f64::INFINITY), id),
            "orientation.phase_deg[0]"
        );
        let mirror =
            Rotation3::from_matrix_unchecked(Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)));
        assert_eq!(name(OrientationParams::default(), mirror), "facing");
        let skewed = Rotation3::from_matrix_unchecked(Matrix3::identity() * 1.01);
        assert_eq!(name(OrientationParams::default(), skewed), "facing");
        let nan = Rotation3::from_matrix_unchecked(Matrix3::from_element(f64::NAN));
        assert_eq!(name(OrientationParams::default(), nan), "facing");
        // The bounds themselves are allowed.
        let edge = with(|p| {
            p.amplitude_deg = [45.0, 0.0, 45.0];
            p.cycles_per_trajectory = [0.0, 10.0, 0.0];
        });
        assert!(OrientationProgram::new(&edge, &id).is_ok());
    }
}
