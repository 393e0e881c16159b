//! The flip ambiguity of a planar view: the second pose that shows a plane of points (almost)
//! as the true one does.
//!
//! Seen under orthographic projection along the line of sight `v` to a plane point `c`, a
//! plane of points with unit normal `n` cannot be told from its mirror image `c + M·(p − c)`,
//! `M = I − 2·v·vᵀ`: the same image, with the plane's normal at `n' = 2(n·v)·v − n` (the other
//! side of the line of sight, at the same angle to it). On the plane's points `M` acts as the
//! rotation `Q = M·(I − 2·n·nᵀ)` (two reflections: a rotation about `v × n` by twice the angle
//! between `n` and `v`, taking `n` to `n'`), so the mirrored pose is a proper pose, `R' = Q·R`,
//! `t' = Q·(t − c) + c`. Under perspective the two
//! images differ a little, and a reprojection error has two near-equal minima there: when all
//! the markers a camera sees lie on one plane, Levenberg–Marquardt started on the mirrored side
//! converges to the second minimum. That is how the simulator makes pose flips — a PnP
//! mechanism, not an error added to a pose.

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::pose::Pose;

/// The mirrored twin (see the [module docs](self)) of `pose` (object → camera) for the plane
/// through `plane_point` with unit normal `plane_normal`, both in the object frame. A plane
/// seen head-on (its normal along the line of sight) is its own twin.
pub fn mirrored_pose(pose: &Pose, plane_point: &Vector3<f64>, plane_normal: &Vector3<f64>) -> Pose {
    let c = pose.transform_point(plane_point);
    let v = c.normalize();
    let n = pose.rotation * plane_normal;
    let identity = Matrix3::identity();
    let q = (identity - v * v.transpose() * 2.0) * (identity - n * n.transpose() * 2.0);
    let q = Rotation3::from_matrix_unchecked(q);
    Pose::new(q * pose.rotation, q * (pose.translation - c) + c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::pose::rotation_from_rpy_deg;
    use approx::assert_relative_eq;

    /// A 120 mm square of points on the object's z = 0 plane.
    fn plane_points() -> Vec<Vector3<f64>> {
        let mut pts = Vec::new();
        for i in -2..=2 {
            for j in -2..=2 {
                pts.push(Vector3::new(30.0 * f64::from(i), 30.0 * f64::from(j), 0.0));
            }
        }
        pts
    }

    #[test]
    fn the_twin_tilts_the_other_way_and_keeps_the_orthographic_image() {
        // The plane tilted 25° about the camera's x axis, 2 m away on the optical axis.
        let pose = Pose::new(
            rotation_from_rpy_deg(180.0 + 25.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 2000.0),
        );
        let twin = mirrored_pose(&pose, &Vector3::zeros(), &Vector3::z());
        // Twice the tilt apart; the normal at the same angle to the line of sight, mirrored.
        assert_relative_eq!(pose.angular_distance_deg(&twin), 50.0, epsilon = 1e-9);
        let n = pose.rotation * Vector3::z();
        let n2 = twin.rotation * Vector3::z();
        assert_relative_eq!(n.z, n2.z, epsilon = 1e-12);
        assert_relative_eq!(n.y, -n2.y, epsilon = 1e-12);
        // Orthographically (along z) the same image: every plane point keeps its x and y.
        for p in plane_points() {
            let (a, b) = (pose.transform_point(&p), twin.transform_point(&p));
            assert_relative_eq!(a.x, b.x, epsilon = 1e-9);
            assert_relative_eq!(a.y, b.y, epsilon = 1e-9);
        }
        // In perspective the images differ by much less than a pixel per point at f = 440 px,
        // while a 50° rotation about the centre moves them by tens of pixels.
        let cam = Camera::ideal(440.0, 640, 480).unwrap();
        let worst = plane_points()
            .iter()
            .map(|p| (cam.project(&pose, p).unwrap() - cam.project(&twin, p).unwrap()).norm())
            .fold(0.0, f64::max);
        assert!(worst < 0.6, "{worst}");
    }

    #[test]
    fn a_head_on_plane_is_its_own_twin() {
        let head_on = Pose::new(
            rotation_from_rpy_deg(180.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 1500.0),
        );
        let twin = mirrored_pose(&head_on, &Vector3::zeros(), &Vector3::z());
        assert!(head_on.angular_distance_deg(&twin) < 1e-9);
        assert_relative_eq!(twin.translation, head_on.translation, epsilon = 1e-9);
    }
}
