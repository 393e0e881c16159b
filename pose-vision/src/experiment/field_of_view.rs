//! The paper scenario's camera: its focal length derived from the constraint that placed the
//! camera.
//!
//! # Derivation
//! The paper reads a Basler acA2040-120um at 640 × 480 and names no lens. It says the camera
//! had to stand 1 m from the workspace's closest point "due to viewing angle restrictions": the
//! lens was as long as it could be while the target, anywhere on the trajectories, stayed in the
//! image. A longer lens would resolve the markers better, a shorter one would waste pixels, so
//! the focal length is the largest one that keeps every marker corner of the target, at every
//! synchronised sample of the run, inside the image with a margin.
//!
//! For an ideal pinhole with the principal point at the image centre `(c_x, c_y) = ((w − 1)/2,
//! (h − 1)/2)` (pixel-centre coordinates), a camera-frame point `(X, Y, Z)` lands at
//! `u = f·X/Z + c_x`, `v = f·Y/Z + c_y`, and stays at least `m` pixels inside the image when
//! `f·|X/Z| ≤ c_x − m` and `f·|Y/Z| ≤ c_y − m`. So
//!
//! ```text
//! f_max = min over samples and corners of  min((c_x − m)/|X/Z|, (c_y − m)/|Y/Z|)
//! ```
//!
//! [`widest_focal_length`] evaluates it. For the paper scenario (the rig of [`super::rig`], the
//! paper's target and run, m = 3 px, OpenCV's smallest distance of a corner to the border) it
//! gives **f_max = 410.2 px**, bound by the image's height at the test point P2 of trajectory 6
//! (t = 2446.6 s; near the box's bottom edge, 1.5 m from the camera, where the target sits
//! lowest in the image). The scenario's nominal camera takes **f = 400 px**, the round value
//! just below ([`PAPER_FOCAL_PX`]): a 77° × 62° field of view; on the 2048-px sensor read at
//! 640 px (11 µm effective pixels) a lens of about 4.4 mm. At that focal length a 30 mm marker
//! spans 12 px at 1 m and 5 px at 2.4 m — just above OpenCV's smallest perimeter (4.8 px a side
//! in a 640-px image), which is why the far end of the workspace is where markers are lost.

use nalgebra::Vector3;
use serde::Serialize;

use super::rig::Rig;
use super::trajectory::Run;
use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::target::Target;

/// The paper scenario's focal length (px): the round value just below the widest focal length
/// of the derivation in the [module docs](self).
pub const PAPER_FOCAL_PX: f64 = 400.0;

/// The paper's image size (px).
pub const PAPER_IMAGE: (u32, u32) = (640, 480);

/// The paper scenario's nominal camera: [`PAPER_FOCAL_PX`] on both axes, the principal point at
/// the centre of the 640 × 480 image, no distortion (a calibrated camera whose distortion is
/// removed by its calibration; what is left of it is an error source).
pub fn paper_camera() -> Camera {
    let (w, h) = PAPER_IMAGE;
    Camera::ideal(PAPER_FOCAL_PX, w, h).expect("the paper camera's constants are a valid camera")
}

/// The widest focal length and where it binds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FocalLimit {
    /// The largest focal length (px) that keeps every corner inside the image with the margin.
    pub focal_px: f64,
    /// The synchronised sample that binds it.
    pub sample: usize,
    /// Its time (s).
    pub time_s: f64,
    /// The id of the marker whose corner binds it.
    pub marker_id: u32,
    /// Whether the image's width (true) or height (false) binds it.
    pub width_binds: bool,
}

/// The largest focal length (fx = fy, principal point at the image centre, no distortion) for
/// which every marker corner of `target` on the `rig`'s flange, at every synchronised sample of
/// `run`, projects at least `margin_px` inside a `width × height` image (see the
/// [module docs](self)).
///
/// # Errors
/// [`VisionError::InvalidParameter`] for a margin that leaves no image (`margin_px` must be
/// finite, ≥ 0 and below half the shorter side); [`VisionError::BehindCamera`] when a corner is
/// at or behind the camera at some sample (no focal length can show it).
pub fn widest_focal_length(
    run: &Run,
    rig: &Rig,
    target: &Target,
    width: u32,
    height: u32,
    margin_px: f64,
) -> Result<FocalLimit> {
    let half = [width, height].map(|s| (f64::from(s) - 1.0) / 2.0 - margin_px);
    if !(margin_px >= 0.0 && half[0] > 0.0 && half[1] > 0.0) {
        return Err(VisionError::invalid(
            "margin_px",
            margin_px,
            format!("a margin ≥ 0 px below half the image's shorter side ({width} × {height})"),
        ));
    }
    let mut best = FocalLimit {
        focal_px: f64::INFINITY,
        sample: 0,
        time_s: 0.0,
        marker_id: 0,
        width_binds: true,
    };
    for (i, sample) in run.samples().enumerate() {
        let pose = rig.target_in_camera(&sample.pose());
        for marker in target.markers() {
            for corner in &marker.corners {
                let p: Vector3<f64> = pose.transform_point(corner);
                if !(p.z.is_finite() && p.z > 0.0) {
                    return Err(VisionError::BehindCamera { z: p.z });
                }
                for (axis, half) in half.iter().enumerate() {
                    let f = half / (p[axis] / p.z).abs();
                    if f < best.focal_px {
                        best = FocalLimit {
                            focal_px: f,
                            sample: i,
                            time_s: sample.time_s,
                            marker_id: marker.id,
                            width_binds: axis == 0,
                        };
                    }
                }
            }
        }
    }
    Ok(best)
}
