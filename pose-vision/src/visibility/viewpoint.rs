//! Where the sweep puts the camera: a direction within 90° of the target's axis and a distance,
//! the camera looking at the target's centre with the axis up in the image.

use std::fmt;

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Serialize;

use crate::pose::Pose;

/// Where a camera is: angle from the target's axis, azimuth, distance from the target centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewPoint {
    /// θ, degrees from the axis (0–90).
    pub angle_from_axis_deg: f64,
    /// φ, degrees from `+x` towards `+y`.
    pub azimuth_deg: f64,
    /// Distance of the camera centre from the target centre, mm.
    pub distance_mm: f64,
}

impl ViewPoint {
    /// The pose (target → camera) of a camera here looking at the target centre
    /// ([`camera_looking_at_centre`]).
    pub fn pose(&self) -> Pose {
        camera_looking_at_centre(
            self.angle_from_axis_deg.to_radians(),
            self.azimuth_deg.to_radians(),
            self.distance_mm,
        )
    }
}

impl fmt::Display for ViewPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "θ {}° φ {}° at {} mm",
            self.angle_from_axis_deg, self.azimuth_deg, self.distance_mm
        )
    }
}

/// Unit direction at angle `theta` from `+z` and azimuth `phi` (radians).
pub fn view_direction(theta: f64, phi: f64) -> Vector3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Vector3::new(st * cp, st * sp, ct)
}

/// Pose (target → camera) of a camera at `distance` in direction `(theta, phi)` (radians)
/// looking at the target origin, image x along `φ̂`, image y (down) along `θ̂`, so the axis
/// points up in the image.
pub fn camera_looking_at_centre(theta: f64, phi: f64, distance: f64) -> Pose {
    let r_hat = view_direction(theta, phi);
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    let phi_hat = Vector3::new(-sp, cp, 0.0);
    let theta_hat = Vector3::new(ct * cp, ct * sp, -st);
    // Rows are the camera axes in target coordinates; φ̂ × θ̂ = −r̂, so the frame is right-handed.
    let r = Matrix3::from_rows(&[
        phi_hat.transpose(),
        theta_hat.transpose(),
        (-r_hat).transpose(),
    ]);
    let rotation = Rotation3::from_matrix_unchecked(r);
    let centre = r_hat * distance;
    Pose::new(rotation, -(rotation * centre))
}

/// `0, step, 2·step, … < end`, then `end` itself if `include_end`.
fn grid(step: f64, end: f64, include_end: bool) -> Vec<f64> {
    let mut v: Vec<f64> = (0..)
        .map(|i| f64::from(i) * step)
        .take_while(|x| *x < end - 1e-9)
        .collect();
    if include_end {
        v.push(end);
    }
    v
}

/// A direction of the sweep and the share of the hemisphere it stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// θ, degrees from the axis.
    pub angle_from_axis_deg: f64,
    /// φ, degrees from `+x` towards `+y`.
    pub azimuth_deg: f64,
    /// Solid angle of the grid cell around it, steradians: the ring between the midpoints to
    /// the neighbouring θ, split between the azimuths by their midpoints. The weights of a sweep
    /// add up to the hemisphere's 2π, so failing directions can be told as a share of it — the
    /// grid itself is denser near the axis.
    pub solid_angle_sr: f64,
}

impl Direction {
    /// The camera position in this direction at `distance_mm` from the target centre.
    pub fn at(&self, distance_mm: f64) -> ViewPoint {
        ViewPoint {
            angle_from_axis_deg: self.angle_from_axis_deg,
            azimuth_deg: self.azimuth_deg,
            distance_mm,
        }
    }
}

/// The camera directions of the sweep, θ ascending then φ: θ from 0 to 90 inclusive (the rim
/// is always there, whether or not `step_deg` divides 90), φ over [0, 360) — a single φ on the
/// axis, where every azimuth is the same view turned in the image. `step_deg` must be > 0.
pub fn sweep_directions(step_deg: f64) -> Vec<Direction> {
    let thetas = grid(step_deg, 90.0, true);
    let azimuths = grid(step_deg, 360.0, false);
    // Each azimuth's share of a ring: half the gaps to its neighbours, around the circle.
    let n = azimuths.len();
    let shares: Vec<f64> = (0..n)
        .map(|j| {
            let next = azimuths[(j + 1) % n] + if j + 1 == n { 360.0 } else { 0.0 };
            let prev = if j == 0 {
                azimuths[n - 1] - 360.0
            } else {
                azimuths[j - 1]
            };
            (next - prev) / 2.0 / 360.0
        })
        .collect();
    let mut out = Vec::with_capacity(1 + (thetas.len() - 1) * n);
    for (i, &t) in thetas.iter().enumerate() {
        let lo = if i == 0 {
            0.0
        } else {
            (thetas[i - 1] + t) / 2.0
        };
        let hi = thetas.get(i + 1).map_or(90.0, |next| (t + next) / 2.0);
        let ring = std::f64::consts::TAU * (lo.to_radians().cos() - hi.to_radians().cos());
        if t == 0.0 {
            out.push(Direction {
                angle_from_axis_deg: t,
                azimuth_deg: 0.0,
                solid_angle_sr: ring,
            });
            continue;
        }
        out.extend(azimuths.iter().zip(&shares).map(|(&p, share)| Direction {
            angle_from_axis_deg: t,
            azimuth_deg: p,
            solid_angle_sr: ring * share,
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use approx::assert_relative_eq;
    use nalgebra::Vector2;

    #[test]
    fn camera_looks_at_the_centre_with_the_axis_up() {
        let cam = Camera::telephoto_640x480();
        for (t, p) in [(0.0, 0.0), (0.7, 2.0), (std::f64::consts::FRAC_PI_2, 4.0)] {
            let pose = camera_looking_at_centre(t, p, 2000.0);
            let uv = cam.project(&pose, &Vector3::zeros()).unwrap();
            assert_relative_eq!(uv, Vector2::new(319.5, 239.5), epsilon = 1e-9);
            assert_relative_eq!(pose.rotation.matrix().determinant(), 1.0, epsilon = 1e-12);
            assert_relative_eq!(
                pose.inverse().translation,
                view_direction(t, p) * 2000.0,
                epsilon = 1e-9
            );
        }
        // On the rim the axis points up (smaller v) in the image.
        let pose = camera_looking_at_centre(std::f64::consts::FRAC_PI_2, 0.0, 1000.0);
        let up = cam.project(&pose, &Vector3::new(0.0, 0.0, 100.0)).unwrap();
        assert!(up.y < 239.5);
        let at = ViewPoint {
            angle_from_axis_deg: 90.0,
            azimuth_deg: 0.0,
            distance_mm: 1000.0,
        };
        assert_eq!(at.pose(), pose);
    }

    fn angles(d: &[Direction]) -> Vec<(f64, f64)> {
        d.iter()
            .map(|d| (d.angle_from_axis_deg, d.azimuth_deg))
            .collect()
    }

    #[test]
    fn sweep_includes_axis_and_rim() {
        let d = angles(&sweep_directions(5.0));
        assert_eq!(d.len(), 1 + 18 * 72);
        assert_eq!(d[0], (0.0, 0.0));
        assert!(d.contains(&(90.0, 355.0)));
        // A step that does not divide 90 still ends on the rim: 0, 7, …, 84, then 90.
        let d7 = angles(&sweep_directions(7.0));
        assert_eq!(d7.len(), 1 + 13 * 52);
        assert_eq!(d7.last(), Some(&(90.0, 357.0)));
    }

    #[test]
    fn solid_angles_tile_the_hemisphere() {
        for step in [5.0, 7.0, 13.0, 90.0] {
            let d = sweep_directions(step);
            let total: f64 = d.iter().map(|d| d.solid_angle_sr).sum();
            assert_relative_eq!(total, std::f64::consts::TAU, epsilon = 1e-12);
        }
        // The axis stands for the cap within 2.5° of it: 2π(1 − cos 2.5°).
        let d = sweep_directions(5.0);
        let cap = std::f64::consts::TAU * (1.0 - 2.5f64.to_radians().cos());
        assert_relative_eq!(d[0].solid_angle_sr, cap, epsilon = 1e-15);
        // A rim direction: the band 87.5°–90° over 5° of azimuth, 2π·cos 87.5°/72.
        let rim = std::f64::consts::TAU * 87.5f64.to_radians().cos() / 72.0;
        assert_relative_eq!(d[d.len() - 1].solid_angle_sr, rim, epsilon = 1e-15);
    }
}
