//! The rig: where the camera, the laser tracker, the camera target and the tracker's probe are,
//! as a chain of rigid frames — once as they really are and once as calibration believes.
//!
//! # Frames (every [`Pose`] named `a_in_b` maps `a` coordinates into `b`)
//! - **B**, the robot base: the trajectories' frame ([`super::trajectory`]).
//! - **F**, the flange, moving: `flange_in_base` is a trajectory sample's [`Sample::pose`].
//! - **T**, the camera target ([`crate::target`]), rigidly on the flange with its axis (`+z`)
//!   along the tool axis (the flange's `+z`): `target_in_flange` is a pure translation, by
//!   default `(0, 0, 125)` mm — the body's flange face (`z = −125` mm) sits on the flange.
//! - **P**, the tracker's T-MAC probe, rigidly on the target: `probe_in_target`, by default at
//!   `(−250, 0, −400)` mm — on a bracket beside the wrist, 275 mm behind the flange and 250 mm
//!   to the side, where the tracker standing beside the camera sees it past the target — with
//!   its x axis along the target's axis (rotation vector `(0, −90°, 0)`). The paper gives
//!   neither. The lever arm (472 mm) turns the camera's tilt errors into position errors, as a
//!   tool-mounted probe's does. With the probe's x axis along the line of sight, the data set's
//!   roll is the rotation about it, the angle PnP determines best: that is what the paper's roll
//!   errors look like, the smallest in spread and the most correctable of its three angles
//!   (Table 1: 0.93° ± 0.33°, 0.20° after SINS).
//! - **C**, the camera, fixed: `camera_in_base`, x right and y down in the image, z along the
//!   optical axis (OpenCV's camera frame).
//! - **U**, the tracker's user frame, in which it reports the probe: `tracker_in_base`.
//!
//! # Placement (our assumptions; the paper says only that the camera stood 1 m from the closest
//! point of the workspace and that the target ranged 1–3 m from it)
//! The camera stands on the extension of the test box's body diagonal through a corner (by
//! default the top corner C7, the maximum corner, the far top corner seen from the robot),
//! `camera_standoff_mm` = 1000 mm beyond it, looking at the box centre, not rolled (image x
//! horizontal, y down): an elevated camera on a stand looking down into the workspace. For the
//! paper's box that puts the camera at (2851.8, 685.9, 1835.1) mm, 1800.7 mm from the centre,
//! the test points at 1.16–2.44 m (P1 at 1.80 m) and the box corners at 1.0–2.6 m.
//!
//! The tracker's user frame is aligned with the camera's **nominal** frame (`tracker_in_base =
//! camera_in_base` in the nominal rig): a tracker user frame is set up by measuring reference
//! points, and aligning it with the camera makes the data set's `Z` the camera's depth axis,
//! where monocular PnP is weakest — the paper's `Z` errors are its largest.
//!
//! The **facing** orientation about which the trajectories turn the flange points the target's
//! axis from P1 at the camera, with the flange's x axis horizontal.
//!
//! # Nominal and true
//! [`Rig::nominal`] is what calibration believes. [`Rig::with_registration_errors`] makes the
//! true rig from it: the true camera frame differs from the nominal one (the camera↔tracker
//! registration error), and the true probe frame from its nominal place on the target (the
//! target↔probe registration error). The tracker's user frame is the reference of both: it is
//! what the tracker measures in.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::iso9283::{Corner, TestBox};
#[cfg(doc)]
use super::trajectory::Sample;
use crate::error::{Result, VisionError};
use crate::pose::Pose;

/// Largest offset of a rigid mounting in the rig (mm): 10 m, far beyond any end effector.
pub const MAX_MOUNT_OFFSET_MM: f64 = 1e4;

/// Largest camera stand-off (mm): 100 m.
pub const MAX_STANDOFF_MM: f64 = 1e5;

/// Where the rig's parts are; the defaults are the paper scenario's (see the
/// [module docs](self)). Plain data for a scenario file, every field optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigParams {
    /// The box corner whose body-diagonal extension carries the camera; default C7.
    pub camera_corner: Corner,
    /// Distance from that corner to the camera along the diagonal (mm, > 0); default 1000.
    pub camera_standoff_mm: f64,
    /// The target centre in the flange frame (mm); default `[0, 0, 125]`.
    pub target_in_flange_mm: [f64; 3],
    /// The probe origin in the target frame (mm); default `[−250, 0, −400]`.
    pub probe_in_target_mm: [f64; 3],
    /// The probe frame's orientation on the target, a rotation vector (axis × angle, degrees,
    /// angle ≤ 180°); default `[0, −90, 0]`: the probe's x axis along the target's axis (see
    /// the [module docs](self)).
    pub probe_in_target_rotation_deg: [f64; 3],
    /// The tracker's station in the base frame (mm), for its range-dependent noise; default
    /// `[2600, −1400, 1000]`, beside the camera stand.
    pub tracker_station_mm: [f64; 3],
}

impl Default for RigParams {
    fn default() -> Self {
        Self {
            camera_corner: Corner::C7,
            camera_standoff_mm: 1000.0,
            target_in_flange_mm: [0.0, 0.0, 125.0],
            probe_in_target_mm: [-250.0, 0.0, -400.0],
            probe_in_target_rotation_deg: [0.0, -90.0, 0.0],
            tracker_station_mm: [2600.0, -1400.0, 1000.0],
        }
    }
}

/// The rig's frames (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    /// Camera → base.
    pub camera_in_base: Pose,
    /// Tracker user frame → base.
    pub tracker_in_base: Pose,
    /// Target → flange.
    pub target_in_flange: Pose,
    /// Probe → target.
    pub probe_in_target: Pose,
    /// The tracker's station in the base frame (mm).
    pub tracker_station_mm: Vector3<f64>,
}

/// Checks that every entry of `values` is finite and within `±limit`.
fn check_coordinates(name: &str, values: &[f64; 3], limit: f64, what: &str) -> Result<()> {
    match values
        .iter()
        .position(|v| !(v.is_finite() && v.abs() <= limit))
    {
        Some(i) => Err(VisionError::invalid(
            format!("{name}[{i}]"),
            values[i],
            format!("{what} within ±{limit}"),
        )),
        None => Ok(()),
    }
}

/// The rotation whose columns are `x`, `z × x`, `z` for the unit vector `z`, with `x` the
/// horizontal unit vector along `z × ẑ_B`: a frame looking along `z`, its x axis horizontal and
/// its y axis pointing down (for a camera, image x right and y down, not rolled).
fn frame_along(z: &Vector3<f64>) -> Result<Rotation3<f64>> {
    let x = z.cross(&Vector3::z());
    let norm = x.norm();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(VisionError::Degenerate(format!(
            "the direction {z:?} is vertical, so no horizontal x axis is defined; move the \
             camera off the vertical through the box centre"
        )));
    }
    let x = x / norm;
    Ok(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x,
        z.cross(&x),
        *z,
    ])))
}

impl Rig {
    /// The rig as calibration believes it, placed about `test_box`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `camera_standoff_mm` (finite, in
    /// (0, [`MAX_STANDOFF_MM`]]), `target_in_flange_mm[i]`, `probe_in_target_mm[i]`,
    /// `tracker_station_mm[i]` (within ±[`MAX_MOUNT_OFFSET_MM`], the station within ±1e6 mm) or
    /// `probe_in_target_rotation_deg` (at most 180°); [`VisionError::Degenerate`] when the camera
    /// would look straight down or up.
    pub fn nominal(params: &RigParams, test_box: &TestBox) -> Result<Self> {
        let standoff = params.camera_standoff_mm;
        if !(standoff > 0.0 && standoff <= MAX_STANDOFF_MM) {
            return Err(VisionError::invalid(
                "camera_standoff_mm",
                standoff,
                format!("a distance in (0, {MAX_STANDOFF_MM}] mm"),
            ));
        }
        let mount = MAX_MOUNT_OFFSET_MM;
        check_coordinates(
            "target_in_flange_mm",
            &params.target_in_flange_mm,
            mount,
            "mm",
        )?;
        check_coordinates(
            "probe_in_target_mm",
            &params.probe_in_target_mm,
            mount,
            "mm",
        )?;
        let turn = Vector3::from(params.probe_in_target_rotation_deg);
        if !(turn.norm().is_finite() && turn.norm() <= 180.0) {
            return Err(VisionError::invalid(
                "probe_in_target_rotation_deg",
                format!("{:?}", params.probe_in_target_rotation_deg),
                "a rotation vector of at most 180° (finite entries)",
            ));
        }
        check_coordinates("tracker_station_mm", &params.tracker_station_mm, 1e6, "mm")?;
        let centre = (test_box.min_mm() + test_box.max_mm()) / 2.0;
        let corner = test_box.corner(params.camera_corner);
        let position = corner + (corner - centre).normalize() * standoff;
        let rotation = frame_along(&(centre - position).normalize())?;
        let camera_in_base = Pose::new(rotation, position);
        Ok(Self {
            camera_in_base,
            tracker_in_base: camera_in_base,
            target_in_flange: Pose::new(Rotation3::identity(), params.target_in_flange_mm.into()),
            probe_in_target: Pose::new(
                Rotation3::from_scaled_axis(turn.map(f64::to_radians)),
                params.probe_in_target_mm.into(),
            ),
            tracker_station_mm: params.tracker_station_mm.into(),
        })
    }

    /// The true rig, from this nominal one: `camera_error` maps the true camera frame into the
    /// nominal one (`camera_in_base_true = camera_in_base · camera_error`), `probe_error` the
    /// true probe frame into its nominal place (`probe_in_target_true = probe_in_target ·
    /// probe_error`). The tracker, the flange and the target mounting are unchanged.
    pub fn with_registration_errors(&self, camera_error: &Pose, probe_error: &Pose) -> Self {
        Self {
            camera_in_base: self.camera_in_base * *camera_error,
            probe_in_target: self.probe_in_target * *probe_error,
            ..*self
        }
    }

    /// The facing orientation (flange → base) at which the flange at `p1` (mm, base frame)
    /// points the target's axis at the camera, with the flange's x axis horizontal.
    ///
    /// # Errors
    /// [`VisionError::Degenerate`] when `p1` is straight below or above the camera, or at it.
    pub fn facing(&self, p1: &Vector3<f64>) -> Result<Rotation3<f64>> {
        let to_camera = self.camera_in_base.translation - p1;
        let distance = to_camera.norm();
        if !(distance.is_finite() && distance > 0.0) {
            return Err(VisionError::Degenerate(
                "the box centre P1 is at the camera; the target cannot face it".into(),
            ));
        }
        frame_along(&(to_camera / distance))
    }

    /// The target's pose in the camera frame (target → camera) for a flange pose.
    pub fn target_in_camera(&self, flange_in_base: &Pose) -> Pose {
        self.camera_in_base.inverse() * *flange_in_base * self.target_in_flange
    }

    /// The probe's pose in the tracker's user frame (probe → tracker) for a flange pose: what
    /// the tracker measures.
    pub fn probe_in_tracker(&self, flange_in_base: &Pose) -> Pose {
        self.tracker_in_base.inverse()
            * *flange_in_base
            * self.target_in_flange
            * self.probe_in_target
    }

    /// The probe's pose in the tracker's user frame given the target's pose in the camera frame:
    /// how a camera estimate becomes a row, through this rig's registration.
    pub fn probe_in_tracker_from_camera(&self, target_in_camera: &Pose) -> Pose {
        self.tracker_in_base.inverse()
            * self.camera_in_base
            * *target_in_camera
            * self.probe_in_target
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::iso9283::PAPER_BOX_SIZE_MM;
    use approx::assert_relative_eq;

    fn paper_box() -> TestBox {
        TestBox::new([1000.0, -305.0, 300.0], PAPER_BOX_SIZE_MM).unwrap()
    }

    fn nominal() -> Rig {
        Rig::nominal(&RigParams::default(), &paper_box()).unwrap()
    }

    #[test]
    fn camera_sits_on_the_diagonal_1_m_beyond_c7_looking_at_the_centre() {
        let b = paper_box();
        let rig = nominal();
        let cam = rig.camera_in_base;
        let c7 = b.corner(Corner::C7);
        let centre = (b.min_mm() + b.max_mm()) / 2.0;
        assert_relative_eq!((cam.translation - c7).norm(), 1000.0, epsilon = 1e-9);
        // On the line C1 → C7, beyond C7.
        let along = (cam.translation - b.min_mm()).normalize();
        assert_relative_eq!(along, (c7 - b.min_mm()).normalize(), epsilon = 1e-12);
        assert_relative_eq!(
            cam.translation,
            Vector3::new(2851.84, 685.90, 1835.08),
            epsilon = 0.01
        );
        // The optical axis (camera z) points at the centre, image x is horizontal, image y has
        // a downward component (an unrolled camera looking down).
        let [x, y, z] = [0, 1, 2].map(|i| cam.rotation.matrix().column(i).into_owned());
        assert_relative_eq!(z, (centre - cam.translation).normalize(), epsilon = 1e-12);
        assert_relative_eq!(x.z, 0.0, epsilon = 1e-15);
        assert!(y.z < 0.0 && z.z < 0.0);
        assert_relative_eq!(x.cross(&y), z, epsilon = 1e-12);
        // The test points' range: the box corners are 1.0–2.6 m away.
        let ranges: Vec<f64> = [Corner::C1, Corner::C7]
            .iter()
            .map(|c| (b.corner(*c) - cam.translation).norm())
            .collect();
        assert_relative_eq!(ranges[0], 2601.5, epsilon = 0.05);
        assert_relative_eq!(ranges[1], 1000.0, epsilon = 1e-9);
    }

    #[test]
    fn facing_points_the_target_axis_at_the_camera() {
        let b = paper_box();
        let rig = nominal();
        let p1 = (b.min_mm() + b.max_mm()) / 2.0;
        let facing = rig.facing(&p1).unwrap();
        let flange = Pose::new(facing, p1);
        let target = rig.target_in_camera(&flange);
        // The target's axis (+z) in the camera frame points back at the camera (−z_cam), and
        // its centre lies on the optical axis, 125 mm nearer than P1.
        assert_relative_eq!(
            target.rotation * Vector3::z(),
            -Vector3::z(),
            epsilon = 1e-12
        );
        assert_relative_eq!(target.translation.x, 0.0, epsilon = 1e-9);
        assert_relative_eq!(target.translation.y, 0.0, epsilon = 1e-9);
        assert_relative_eq!(
            target.translation.z,
            (rig.camera_in_base.translation - p1).norm() - 125.0,
            epsilon = 1e-9
        );
        assert_relative_eq!((facing * Vector3::x()).z, 0.0, epsilon = 1e-15);
    }

    #[test]
    fn nominal_chains_agree_and_registration_errors_move_the_estimate() {
        let b = paper_box();
        let rig = nominal();
        let p1 = (b.min_mm() + b.max_mm()) / 2.0;
        let flange = Pose::from_rpy_deg(3.0, -2.0, 10.0, &Vector3::zeros());
        let flange = Pose::new(rig.facing(&p1).unwrap() * flange.rotation, p1);
        let direct = rig.probe_in_tracker(&flange);
        let via_camera = rig.probe_in_tracker_from_camera(&rig.target_in_camera(&flange));
        assert_relative_eq!(direct.translation, via_camera.translation, epsilon = 1e-9);
        assert!(direct.angular_distance_rad(&via_camera) < 1e-12);
        // The tracker frame is the camera's: the probe's depth is its camera z.
        let probe_in_camera =
            rig.camera_in_base.inverse() * flange * rig.target_in_flange * rig.probe_in_target;
        assert_relative_eq!(
            direct.translation,
            probe_in_camera.translation,
            epsilon = 1e-9
        );
        // A true camera rotated by θ about its y axis: the camera sees the target where the
        // true camera is, the estimate puts it in the nominal frame — off by ≈ θ·range in x.
        let theta = 0.2f64.to_radians();
        let camera_error = Pose::new(
            Rotation3::from_axis_angle(&Vector3::y_axis(), theta),
            Vector3::zeros(),
        );
        let truth = rig.with_registration_errors(&camera_error, &Pose::identity());
        let seen = truth.target_in_camera(&flange);
        let estimate = rig.probe_in_tracker_from_camera(&seen);
        let actual = truth.probe_in_tracker(&flange);
        let range = actual.translation.norm();
        assert_relative_eq!(
            (estimate.translation - actual.translation).norm(),
            theta * range,
            max_relative = 1e-3
        );
    }

    #[test]
    fn invalid_rigs_name_the_field() {
        let name = |edit: fn(&mut RigParams)| {
            let mut p = RigParams::default();
            edit(&mut p);
            match Rig::nominal(&p, &paper_box()) {
                Err(VisionError::InvalidParameter { name, .. }) => name,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(name(|p| p.camera_standoff_mm = 0.0), "camera_standoff_mm");
        assert_eq!(
            name(|p| p.camera_standoff_mm = f64::NAN),
            "camera_standoff_mm"
        );
        assert_eq!(
            name(|p| p.target_in_flange_mm[2] = f64::INFINITY),
            "target_in_flange_mm[2]"
        );
        assert_eq!(
            name(|p| p.probe_in_target_mm[0] = 2e4),
            "probe_in_target_mm[0]"
        );
        assert_eq!(
            name(|p| p.probe_in_target_rotation_deg = [0.0, 181.0, 0.0]),
            "probe_in_target_rotation_deg"
        );
        assert_eq!(
            name(|p| p.probe_in_target_rotation_deg[0] = f64::NAN),
            "probe_in_target_rotation_deg"
        );
        assert_eq!(
            name(|p| p.tracker_station_mm[1] = f64::NAN),
            "tracker_station_mm[1]"
        );
    }
}
