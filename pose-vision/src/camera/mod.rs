//! Pinhole camera with OpenCV's Brown–Conrady distortion, projection with analytic Jacobians.
//!
//! # Model (OpenCV's, so calibrations move between the two unchanged)
//! A camera-frame point `(X, Y, Z)`, `Z > 0`, has normalised coordinates `x = X/Z`, `y = Y/Z`,
//! `r² = x² + y²`, and is distorted to
//!
//! ```text
//! x_d = x·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²)
//! y_d = y·(1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2y²) + 2 p2 x y
//! u = fx·x_d + cx,   v = fy·y_d + cy
//! ```
//!
//! Pixel coordinates are **pixel-centre** coordinates, as OpenCV reports corners: the centre of
//! pixel (0, 0) is (0, 0), so the image covers `[−0.5, width − 0.5] × [−0.5, height − 0.5]`.
//!
//! # Pose parametrisation of the Jacobians
//! [`Camera::project_params`] and [`Camera::project_with_jacobian`] differentiate with respect to
//! `[rx, ry, rz, tx, ty, tz]`: the Rodrigues vector of `R` (radians) then `t`, with
//! `p_cam = R(r)·p_obj + t` (see [`crate::pose`]). The derivative of the Rodrigues map is exact.

use std::path::Path;

use nalgebra::{Matrix2, Matrix2x3, Matrix2x6, Matrix3, Vector2, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{Result, VisionError};
use crate::pose::{Pose, RodriguesCoeffs};

mod json;
use json::CameraJson;

/// Tolerance of [`Camera::undistort_normalized`] on ‖distort(x̂) − x_d‖ (normalised units, i.e.
/// about 1e-9 px at fx = 1500).
pub const UNDISTORT_TOL: f64 = 1e-12;

/// Newton iterations allowed before [`VisionError::UndistortNotConverged`]; convergence is
/// quadratic, so a handful suffice wherever the model is invertible.
const UNDISTORT_MAX_ITER: usize = 50;

/// Intrinsics and distortion of a camera. Constructed only through validation
/// ([`Camera::new`], JSON), so every `Camera` has finite values and positive focal lengths.
///
/// JSON shape: `{"fx", "fy", "cx", "cy", "width", "height", "distortion": [k1, k2, p1, p2, k3]}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CameraJson", into = "CameraJson")]
pub struct Camera {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
    distortion: [f64; 5],
}

/// A projected point with its Jacobians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Pixel coordinates (pixel-centre convention).
    pub uv: Vector2<f64>,
    /// `∂uv/∂[rx, ry, rz, tx, ty, tz]` (2×6).
    pub d_params: Matrix2x6<f64>,
    /// `∂uv/∂p_obj` (2×3).
    pub d_point: Matrix2x3<f64>,
}

/// A pose parameter vector prepared for projecting many points: the rotation and the Rodrigues
/// coefficients are computed once, not once per point (this is the inner loop of PnP).
#[derive(Debug, Clone, Copy)]
pub struct ParamProjector<'a> {
    camera: &'a Camera,
    r: Vector3<f64>,
    t: Vector3<f64>,
    coeffs: RodriguesCoeffs,
    rot: Matrix3<f64>,
}

impl ParamProjector<'_> {
    /// Projects `point` (object frame) with the Jacobians.
    ///
    /// # Errors
    /// [`VisionError::BehindCamera`] when the point's camera depth is not positive.
    pub fn project(&self, point: &Vector3<f64>) -> Result<Projection> {
        let rp = self.rot * point;
        let pc = rp + self.t;
        let (uv, d_pc) = self.camera.project_camera_point_with_jacobian(&pc)?;
        let d_r = d_pc * self.coeffs.d_rotated_d_r(&self.r, point);
        let mut d_params = Matrix2x6::zeros();
        d_params.fixed_columns_mut::<3>(0).copy_from(&d_r);
        d_params.fixed_columns_mut::<3>(3).copy_from(&d_pc);
        Ok(Projection {
            uv,
            d_params,
            d_point: d_pc * self.rot,
        })
    }
}

impl Camera {
    /// A validated camera.
    ///
    /// # Errors
    /// [`VisionError::InvalidCamera`] naming the offending value: fx, fy must be finite and > 0,
    /// cx, cy and the distortion finite, width and height > 0.
    pub fn new(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        width: u32,
        height: u32,
        distortion: [f64; 5],
    ) -> Result<Self> {
        let bad = |m: String| Err(VisionError::InvalidCamera(m));
        for (name, v) in [("fx", fx), ("fy", fy)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!(
                    "{name} = {v} is not a positive focal length in pixels"
                ));
            }
        }
        for (name, v) in [("cx", cx), ("cy", cy)] {
            if !v.is_finite() {
                return bad(format!("{name} = {v} is not finite"));
            }
        }
        if let Some(i) = distortion.iter().position(|d| !d.is_finite()) {
            let names = ["k1", "k2", "p1", "p2", "k3"];
            return bad(format!(
                "distortion {} = {} is not finite",
                names[i], distortion[i]
            ));
        }
        if width == 0 || height == 0 {
            return bad(format!("image size {width}×{height} has a zero side"));
        }
        Ok(Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
            distortion,
        })
    }

    /// The camera if it could be a calibrated one, for a camera a user gives (a file): the
    /// principal point inside the image, focal lengths from a twentieth of the image's longer
    /// side (a field of view near 170°) to a thousand times it (0.06°), pixels no more than 4
    /// times taller than wide or wide than tall, and distortion coefficients of magnitude up to
    /// 1000 (k1, k2, k3) and 1 (p1, p2) — real calibrations stay far inside all of them.
    /// [`Camera::new`] takes any finite values, for simulations and tests at the extremes;
    /// outside these bounds the pose a solver returns is numbers without meaning.
    ///
    /// ```
    /// use pose_vision::Camera;
    /// assert!(Camera::ideal(800.0, 640, 480).unwrap().plausible().is_ok());
    /// let off = Camera::new(800.0, 800.0, -1e6, 239.5, 640, 480, [0.0; 5]).unwrap();
    /// assert!(off.plausible().unwrap_err().to_string().contains("cx"));
    /// ```
    ///
    /// # Errors
    /// [`VisionError::InvalidCamera`] naming the value out of bounds and the bounds.
    pub fn plausible(self) -> Result<Self> {
        let bad = |m: String| Err(VisionError::InvalidCamera(m));
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        for (name, v, size) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            if !(-0.5..=size - 0.5).contains(&v) {
                return bad(format!(
                    "{name} = {} lies outside the image (-0.5 to {}): the principal point is \
                     where the optical axis meets the image, near its centre",
                    sins_core::numbers::brief(v),
                    size - 0.5
                ));
            }
        }
        let side = w.max(h);
        let (low, high) = (side / 20.0, side * 1000.0);
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(low..=high).contains(&v) {
                return bad(format!(
                    "{name} = {} px is not a focal length of a {}×{} camera ({low} to {high} \
                     px: fields of view from about 170° down to 0.06°)",
                    sins_core::numbers::brief(v),
                    self.width,
                    self.height
                ));
            }
        }
        let aspect = self.fy / self.fx;
        if !(0.25..=4.0).contains(&aspect) {
            return bad(format!(
                "fy / fx = {}: no camera's pixels are that many times as tall as wide \
                 (0.25 to 4)",
                sins_core::numbers::brief(aspect)
            ));
        }
        let names = ["k1", "k2", "p1", "p2", "k3"];
        let limits = [1000.0, 1000.0, 1.0, 1.0, 1000.0];
        for ((name, v), limit) in names.iter().zip(self.distortion).zip(limits) {
            if v.abs() > limit {
                return bad(format!(
                    "distortion {name} = {} is beyond ±{limit}: no lens distorts that much \
                     (check the coefficients' order: k1, k2, p1, p2, k3, as OpenCV's)",
                    sins_core::numbers::brief(v)
                ));
            }
        }
        Ok(self)
    }

    /// An undistorted camera with square pixels: focal length `focal_px` on both axes and the
    /// principal point at the image centre, `((width − 1)/2, (height − 1)/2)` in pixel-centre
    /// coordinates — the nominal camera of a simulation, or a calibration's starting point.
    ///
    /// ```
    /// use pose_vision::Camera;
    /// let camera = Camera::ideal(800.0, 640, 480).unwrap();
    /// assert_eq!((camera.cx(), camera.cy()), (319.5, 239.5));
    /// ```
    ///
    /// # Errors
    /// As [`Camera::new`]: a focal length that is not finite and positive, or a zero side.
    pub fn ideal(focal_px: f64, width: u32, height: u32) -> Result<Self> {
        let centre = |side: u32| (f64::from(side) - 1.0) / 2.0;
        Self::new(
            focal_px,
            focal_px,
            centre(width),
            centre(height),
            width,
            height,
            [0.0; 5],
        )
    }

    /// The 640×480 camera the detector's and the whole frame's benches, the detector's tests
    /// and `examples/pixels_to_pose.rs` render with: fx = fy = 800 px, principal point
    /// (322, 238), mild barrel distortion (k1 = −0.05, k2 = 0.02) — a fixture, not the paper's
    /// camera (the paper names no lens). At about a metre it shows 6–12 of the target's
    /// markers 10–60 px across, what a rig's camera watching the end effector sees.
    ///
    /// ```
    /// use pose_vision::Camera;
    /// let distortion = [-0.05, 0.02, 0.0, 0.0, 0.0];
    /// let checked = Camera::new(800.0, 800.0, 322.0, 238.0, 640, 480, distortion).unwrap();
    /// assert_eq!(Camera::bench_640x480(), checked);
    /// ```
    pub fn bench_640x480() -> Self {
        Self {
            fx: 800.0,
            fy: 800.0,
            cx: 322.0,
            cy: 238.0,
            width: 640,
            height: 480,
            distortion: [-0.05, 0.02, 0.0, 0.0, 0.0],
        }
    }

    /// A long-focus 640×480 camera: fx = fy = 1500 px, principal point at the image centre
    /// (319.5, 239.5 in pixel-centre coordinates), no distortion — a fixture for tests and
    /// benchmarks, not the paper's camera.
    ///
    /// 640×480 is the paper's image size; the paper names no lens or focal length, so 1500 px
    /// is our choice: it resolves a 30 mm 4×4 marker at 3 m (15 px, 2.5 px per cell head-on)
    /// but its 24° field of view cannot hold the paper's workspace in view from 1 m (that needs
    /// fx ≈ 440–600 px).
    pub fn telephoto_640x480() -> Self {
        Self {
            fx: 1500.0,
            fy: 1500.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
            distortion: [0.0; 5],
        }
    }

    /// Focal length along x, pixels.
    pub fn fx(&self) -> f64 {
        self.fx
    }
    /// Focal length along y, pixels.
    pub fn fy(&self) -> f64 {
        self.fy
    }
    /// Principal point x, pixel-centre coordinates.
    pub fn cx(&self) -> f64 {
        self.cx
    }
    /// Principal point y, pixel-centre coordinates.
    pub fn cy(&self) -> f64 {
        self.cy
    }
    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// `[k1, k2, p1, p2, k3]`.
    pub fn distortion(&self) -> [f64; 5] {
        self.distortion
    }
    /// The intrinsic matrix `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`.
    pub fn k_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Parses and validates camera JSON.
    ///
    /// # Errors
    /// [`VisionError::Json`] for a wrong shape, unknown or missing fields, or invalid values.
    pub fn from_json_str(s: &str) -> Result<Self> {
        serde_json::from_str(s).map_err(|source| VisionError::Json {
            context: "camera JSON".into(),
            source,
        })
    }

    /// Reads and validates a camera JSON file.
    ///
    /// # Errors
    /// [`VisionError::Io`] if the file cannot be read, [`VisionError::Json`] naming the path if
    /// its content is not a valid camera.
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        // A UTF-8 byte-order mark, as some Windows editors write, is not JSON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        serde_json::from_str(text).map_err(|source| VisionError::Json {
            context: format!("camera file {}", path.display()),
            source,
        })
    }

    /// Pretty JSON in the shape of [`Camera`]'s docs.
    ///
    /// # Errors
    /// [`VisionError::Json`] (not expected: every field is finite).
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|source| VisionError::Json {
            context: "camera".into(),
            source,
        })
    }

    /// Applies the distortion to normalised coordinates.
    pub fn distort_normalized(&self, xn: &Vector2<f64>) -> Vector2<f64> {
        self.distort_with_jacobian(xn).0
    }

    /// Distorted normalised point and `∂x_d/∂x` (2×2).
    #[inline]
    pub(crate) fn distort_with_jacobian(&self, xn: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // ∂radial/∂(r²)
        let dr = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let cross = 2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x,
            cross,
            cross,
            radial + 2.0 * y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Inverts the distortion by Newton's method with step halving, to
    /// ‖distort(x̂) − x_d‖ ≤ [`UNDISTORT_TOL`]·max(1, ‖x_d‖).
    ///
    /// # Errors
    /// [`VisionError::InvalidInput`] for non-finite input, [`VisionError::UndistortNotConverged`]
    /// where the model is not invertible (beyond the fold of a strong barrel distortion).
    pub fn undistort_normalized(&self, xd: &Vector2<f64>) -> Result<Vector2<f64>> {
        if !(xd.x.is_finite() && xd.y.is_finite()) {
            return Err(VisionError::InvalidInput(format!(
                "cannot undistort the non-finite point ({}, {})",
                xd.x, xd.y
            )));
        }
        let tol = UNDISTORT_TOL * xd.norm().max(1.0);
        // Start from one step of the fixed-point iteration x = x_d / radial(x_d) (OpenCV's),
        // which removes the leading radial term and saves about one Newton step; only where the
        // radial factor is moderate, so that the start stays on the near side of a fold.
        let [k1, k2, _, _, k3] = self.distortion;
        let r2 = xd.norm_squared();
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let mut x = if (0.5..=2.0).contains(&radial) {
            xd / radial
        } else {
            *xd
        };
        let (mut f, mut j) = self.distort_with_jacobian(&x);
        let mut res = (f - xd).norm();
        for _ in 0..UNDISTORT_MAX_ITER {
            if res <= tol {
                return Ok(x);
            }
            let Some(step) = j.try_inverse().map(|ji| ji * (f - xd)) else {
                break;
            };
            // Halve the Newton step until the residual drops: keeps it from jumping across the
            // fold of the radial polynomial.
            let mut alpha = 1.0;
            let mut improved = false;
            while alpha > 1e-6 {
                let cand = x - step * alpha;
                let (fc, jc) = self.distort_with_jacobian(&cand);
                let rc = (fc - xd).norm();
                if rc < res {
                    (x, f, j, res, improved) = (cand, fc, jc, rc, true);
                    break;
                }
                alpha *= 0.5;
            }
            if !improved {
                break;
            }
        }
        if res <= tol {
            return Ok(x);
        }
        Err(VisionError::UndistortNotConverged {
            x: xd.x,
            y: xd.y,
            residual: res,
            iterations: UNDISTORT_MAX_ITER,
        })
    }

    /// `((u − cx)/fx, (v − cy)/fy)`: pixel to *distorted* normalised coordinates.
    pub fn pixel_to_normalized(&self, uv: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy)
    }

    /// `(fx·x + cx, fy·y + cy)`: distorted normalised to pixel coordinates.
    pub fn normalized_to_pixel(&self, xd: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.fx * xd.x + self.cx, self.fy * xd.y + self.cy)
    }

    /// Undistorted normalised coordinates (the ray `(x, y, 1)`) of a pixel.
    ///
    /// # Errors
    /// As [`Camera::undistort_normalized`].
    pub fn undistort_pixel(&self, uv: &Vector2<f64>) -> Result<Vector2<f64>> {
        self.undistort_normalized(&self.pixel_to_normalized(uv))
    }

    /// Whether a camera-frame point can be projected (finite and depth `z > 0`).
    pub fn is_in_front(&self, point_cam: &Vector3<f64>) -> bool {
        point_cam.iter().all(|c| c.is_finite()) && point_cam.z > 0.0
    }

    /// Whether a pixel-centre coordinate lies on the sensor, `[−0.5, w − 0.5] × [−0.5, h − 0.5]`.
    pub fn is_inside_image(&self, uv: &Vector2<f64>) -> bool {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        (-0.5..=w - 0.5).contains(&uv.x) && (-0.5..=h - 0.5).contains(&uv.y)
    }

    /// Projects a point given in the camera frame.
    ///
    /// # Errors
    /// [`VisionError::BehindCamera`] unless [`Camera::is_in_front`];
    /// [`VisionError::InvalidInput`] when the pixel would not be finite.
    pub fn project_camera_point(&self, pc: &Vector3<f64>) -> Result<Vector2<f64>> {
        self.project_camera_point_with_jacobian(pc)
            .map(|(uv, _)| uv)
    }

    /// Pixel of a camera-frame point and `∂uv/∂p_cam` (2×3).
    fn project_camera_point_with_jacobian(
        &self,
        pc: &Vector3<f64>,
    ) -> Result<(Vector2<f64>, Matrix2x3<f64>)> {
        if !self.is_in_front(pc) {
            return Err(VisionError::BehindCamera { z: pc.z });
        }
        let iz = 1.0 / pc.z;
        let xn = Vector2::new(pc.x * iz, pc.y * iz);
        let (xd, jd) = self.distort_with_jacobian(&xn);
        let d_xn = Matrix2x3::new(iz, 0.0, -xn.x * iz, 0.0, iz, -xn.y * iz);
        let f = Matrix2::new(self.fx, 0.0, 0.0, self.fy);
        let uv = self.normalized_to_pixel(&xd);
        if !(uv.x.is_finite() && uv.y.is_finite()) {
            // Finite inputs can still overflow: a huge distortion coefficient, or a point at a
            // grazing angle (x/z ~ 1e100). A projection is a pixel or an error, never ±inf.
            return Err(VisionError::InvalidInput(format!(
                "the projection of the camera-frame point ({}, {}, {}) overflows (distortion \
                 {:?}); the point is far outside the field of view or the distortion \
                 coefficients are not a real lens's",
                pc.x, pc.y, pc.z, self.distortion
            )));
        }
        Ok((uv, f * jd * d_xn))
    }

    /// Projects an object-frame point seen from `pose` (`p_cam = R·p_obj + t`).
    ///
    /// # Errors
    /// [`VisionError::BehindCamera`] when the point is not in front of the camera.
    pub fn project(&self, pose: &Pose, point: &Vector3<f64>) -> Result<Vector2<f64>> {
        self.project_camera_point(&pose.transform_point(point))
    }

    /// Projection with the Jacobians with respect to `pose.params()` (Rodrigues vector of the
    /// pose's rotation with θ ≤ π, then translation) and to the object point.
    ///
    /// # Errors
    /// [`VisionError::BehindCamera`] when the point is not in front of the camera.
    pub fn project_with_jacobian(&self, pose: &Pose, point: &Vector3<f64>) -> Result<Projection> {
        self.project_params(&pose.params(), point)
    }

    /// Projection with Jacobians for the pose 6-vector `[rx, ry, rz, tx, ty, tz]` directly.
    ///
    /// # Errors
    /// [`VisionError::BehindCamera`] when the point is not in front of the camera.
    pub fn project_params(
        &self,
        params: &Vector6<f64>,
        point: &Vector3<f64>,
    ) -> Result<Projection> {
        self.projector(params).project(point)
    }

    /// Prepares `params` for projecting many points (see [`ParamProjector`]).
    pub fn projector(&self, params: &Vector6<f64>) -> ParamProjector<'_> {
        let r: Vector3<f64> = params.fixed_rows::<3>(0).into();
        let coeffs = RodriguesCoeffs::new(&r);
        ParamProjector {
            camera: self,
            r,
            t: params.fixed_rows::<3>(3).into(),
            coeffs,
            rot: coeffs.matrix(&r),
        }
    }
}

#[cfg(test)]
mod tests;
