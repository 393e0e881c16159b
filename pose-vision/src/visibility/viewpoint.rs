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

/// The camera directions of the sweep, `(θ, φ)` in degrees: θ from 0 to 90 inclusive (the rim
/// is always there, whether or not `step_deg` divides 90), φ over [0, 360) — a single φ on the
/// axis, where every azimuth is the same view turned in the image. `step_deg` must be > 0.
pub fn sweep_directions(step_deg: f64) -> Vec<(f64, f64)> {
    let azimuths = grid(step_deg, 360.0, false);
    grid(step_deg, 90.0, true)
        .into_iter()
        .flat_map(|t| {
            let az = if t == 0.0 {
                vec![0.0]
            } else {
                azimuths.clone()
            };
            az.into_iter().map(move |p| (t, p))
        })
        .collect()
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

    #[test]
    fn sweep_includes_axis_and_rim() {
        let d = sweep_directions(5.0);
        assert_eq!(d.len(), 1 + 18 * 72);
        assert_eq!(d[0], (0.0, 0.0));
        assert!(d.contains(&(90.0, 355.0)));
        // A step that does not divide 90 still ends on the rim: 0, 7, …, 84, then 90.
        let d7 = sweep_directions(7.0);
        assert_eq!(d7.len(), 1 + 13 * 52);
        assert_eq!(d7.last(), Some(&(90.0, 357.0)));
    }
}
