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

/// The file shape; converting it into a [`Camera`] validates it. It is read field by field
/// ([`CameraVisitor`]) so that every message names the field at fault and what it takes.
#[derive(Serialize)]
struct CameraJson {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
    distortion: [f64; 5],
}

/// The camera JSON's fields, in file order.
const FIELDS: [&str; 7] = ["fx", "fy", "cx", "cy", "width", "height", "distortion"];

impl<'de> Deserialize<'de> for CameraJson {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(CameraVisitor)
    }
}

/// Reads the camera object's fields in any order, refusing unknown and repeated ones.
///
/// serde's derived reader reports the distortion array's 6th value as "trailing characters" and
/// a number out of `f64`'s range without its field; this one says which field is wrong and what
/// it takes.
struct CameraVisitor;

impl<'de> serde::de::Visitor<'de> for CameraVisitor {
    type Value = CameraJson;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(
            "a camera object {\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\", \
             \"distortion\": [k1, k2, p1, p2, k3]}",
        )
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<CameraJson, A::Error> {
        use serde::de::Error;
        let mut pixels: [Option<f64>; 4] = [None; 4];
        let mut size: [Option<u32>; 2] = [None; 2];
        let mut distortion: Option<[f64; 5]> = None;
        while let Some(key) = map.next_key::<String>()? {
            let field = FIELDS.iter().position(|f| *f == key).ok_or_else(|| {
                A::Error::custom(format!(
                    "unknown camera field `{key}`; a camera has the fields {}",
                    FIELDS.join(", ")
                ))
            })?;
            let bad = |what: &str, e: A::Error| {
                A::Error::custom(format!(
                    "camera field `{key}` takes {what}: {}",
                    without_position(&e.to_string())
                ))
            };
            let repeated = match field {
                0..=3 => pixels[field]
                    .replace(
                        map.next_value()
                            .map_err(|e| bad("a finite number of pixels", e))?,
                    )
                    .is_some(),
                4 | 5 => size[field - 4]
                    .replace(
                        map.next_value()
                            .map_err(|e| bad("a whole number of pixels, at least 1", e))?,
                    )
                    .is_some(),
                _ => {
                    let values: Vec<f64> = map.next_value().map_err(|e| {
                        bad(
                            "a list of 5 numbers [k1, k2, p1, p2, k3] (OpenCV's order)",
                            e,
                        )
                    })?;
                    let values: [f64; 5] = values.try_into().map_err(|v: Vec<f64>| {
                        A::Error::custom(format!(
                            "camera field `distortion` takes 5 values [k1, k2, p1, p2, k3] \
                             (OpenCV's order), got {}{}",
                            v.len(),
                            if v.len() > 5 {
                                "; this camera model has no higher terms (OpenCV's rational \
                                 k4–k6, thin-prism s1–s4 or tilt τx, τy): recalibrate with the \
                                 5-coefficient model"
                            } else {
                                ""
                            }
                        ))
                    })?;
                    distortion.replace(values).is_some()
                }
            };
            if repeated {
                return Err(A::Error::custom(format!(
                    "camera field `{key}` is given twice"
                )));
            }
        }
        let missing = |name: &str| {
            A::Error::custom(format!(
                "missing field `{name}`: a camera needs {}",
                FIELDS.join(", ")
            ))
        };
        let [fx, fy, cx, cy] = [0, 1, 2, 3].map(|i| pixels[i].ok_or_else(|| missing(FIELDS[i])));
        let [width, height] = [0, 1].map(|i| size[i].ok_or_else(|| missing(FIELDS[4 + i])));
        Ok(CameraJson {
            fx: fx?,
            fy: fy?,
            cx: cx?,
            cy: cy?,
            width: width?,
            height: height?,
            distortion: distortion.ok_or_else(|| missing("distortion"))?,
        })
    }
}

/// A parser message without its trailing " at line L column C": the message it goes into gets
/// the position of its own.
fn without_position(message: &str) -> &str {
    match message.rfind(" at line ") {
        Some(at)
            if message[at + 9..]
                .split(" column ")
                .all(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())) =>
        {
            &message[..at]
        }
        _ => message,
    }
}

impl TryFrom<CameraJson> for Camera {
    type Error = VisionError;
    fn try_from(j: CameraJson) -> Result<Self> {
        Camera::new(j.fx, j.fy, j.cx, j.cy, j.width, j.height, j.distortion)
    }
}

impl From<Camera> for CameraJson {
    fn from(c: Camera) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
            distortion: c.distortion,
        }
    }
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
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn distorted() -> Camera {
        Camera::new(
            1480.0,
            1510.0,
            322.0,
            236.5,
            640,
            480,
            [-0.21, 0.15, 1.2e-3, -8e-4, -0.05],
        )
        .unwrap()
    }

    /// Central finite differences of the projection with respect to params and point.
    fn check_jacobians(cam: &Camera, params: &Vector6<f64>, p: &Vector3<f64>) {
        let pr = cam.project_params(params, p).unwrap();
        let uv = |q: &Vector6<f64>, x: &Vector3<f64>| cam.project_params(q, x).unwrap().uv;
        for k in 0..6 {
            let h = if k < 3 { 1e-6 } else { 1e-4 };
            let mut e = Vector6::zeros();
            e[k] = h;
            let fd = (uv(&(params + e), p) - uv(&(params - e), p)) / (2.0 * h);
            let an = pr.d_params.column(k).into_owned();
            assert!(
                (an - fd).norm() <= 1e-6 * an.norm().max(1.0),
                "param {k}: {an} vs {fd}"
            );
        }
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = 1e-4;
            let fd = (uv(params, &(p + e)) - uv(params, &(p - e))) / 2e-4;
            let an = pr.d_point.column(k).into_owned();
            assert!(
                (an - fd).norm() <= 1e-6 * an.norm().max(1.0),
                "point {k}: {an} vs {fd}"
            );
        }
    }

    #[test]
    fn jacobians_match_finite_differences_with_distortion() {
        let cam = distorted();
        let cases = [
            (
                Vector6::new(0.2, -0.3, 0.1, 30.0, -20.0, 1500.0),
                Vector3::new(80.0, -60.0, 40.0),
            ),
            (
                Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1000.0),
                Vector3::new(100.0, 90.0, -20.0),
            ),
            (
                Vector6::new(1e-4, 2e-4, -3e-4, -50.0, 40.0, 2500.0),
                Vector3::new(-120.0, 5.0, 0.0),
            ),
            (
                Vector6::new(2.8, 0.5, -0.4, 10.0, 10.0, 3000.0),
                Vector3::new(125.0, -117.0, 125.0),
            ),
        ];
        for (params, p) in cases {
            check_jacobians(&cam, &params, &p);
        }
    }

    #[test]
    fn pose_jacobian_uses_pose_params() {
        let cam = distorted();
        let pose = Pose::from_rpy_deg(10.0, -5.0, 30.0, &Vector3::new(5.0, -3.0, 1200.0));
        let p = Vector3::new(10.0, 20.0, 30.0);
        let a = cam.project_with_jacobian(&pose, &p).unwrap();
        let b = cam.project_params(&pose.params(), &p).unwrap();
        assert_eq!(a, b);
        assert_relative_eq!(a.uv, cam.project(&pose, &p).unwrap(), epsilon = 1e-9);
    }

    #[test]
    fn centre_projects_to_principal_point_and_behind_is_an_error() {
        let cam = Camera::telephoto_640x480();
        let id = Pose::identity();
        let uv = cam.project(&id, &Vector3::new(0.0, 0.0, 1000.0)).unwrap();
        assert_eq!(uv, Vector2::new(319.5, 239.5));
        let uv = cam.project(&id, &Vector3::new(100.0, 0.0, 1000.0)).unwrap();
        assert_relative_eq!(uv.x, 469.5, epsilon = 1e-12);
        assert!(matches!(
            cam.project(&id, &Vector3::new(0.0, 0.0, -1.0)),
            Err(VisionError::BehindCamera { .. })
        ));
        assert!(cam.project(&id, &Vector3::new(0.0, 0.0, 0.0)).is_err());
        assert!(cam.is_inside_image(&Vector2::new(-0.5, 479.5)));
        assert!(!cam.is_inside_image(&Vector2::new(639.6, 0.0)));
        assert!(!cam.is_inside_image(&Vector2::new(f64::NAN, 0.0)));
    }

    proptest! {
        #[test]
        fn undistort_inverts_distort(x in -0.4..0.4f64, y in -0.3..0.3f64) {
            let cam = distorted();
            let xn = Vector2::new(x, y);
            let back = cam.undistort_normalized(&cam.distort_normalized(&xn)).unwrap();
            prop_assert!((back - xn).norm() < 1e-11);
            let uv = cam.normalized_to_pixel(&cam.distort_normalized(&xn));
            prop_assert!((cam.undistort_pixel(&uv).unwrap() - xn).norm() < 1e-11);
        }
    }

    #[test]
    fn undistort_reports_non_invertible_points() {
        // Strong barrel distortion folds over at r ≈ 0.82; beyond the fold no preimage exists.
        let cam = Camera::new(
            1000.0,
            1000.0,
            0.0,
            0.0,
            100,
            100,
            [-0.5, 0.0, 0.0, 0.0, 0.0],
        )
        .unwrap();
        let err = cam
            .undistort_normalized(&Vector2::new(2.0, 0.0))
            .unwrap_err();
        assert!(
            matches!(err, VisionError::UndistortNotConverged { .. }),
            "{err}"
        );
        assert!(
            cam.undistort_normalized(&Vector2::new(f64::NAN, 0.0))
                .is_err()
        );
    }

    #[test]
    fn json_round_trip_and_shape() {
        let cam = distorted();
        let s = cam.to_json_string().unwrap();
        assert_eq!(Camera::from_json_str(&s).unwrap(), cam);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
        assert_eq!(keys.len(), 7);
        assert_eq!(v["distortion"].as_array().unwrap().len(), 5);
        let telephoto = r#"{"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640,
            "height": 480, "distortion": [0, 0, 0, 0, 0]}"#;
        assert_eq!(
            Camera::from_json_str(telephoto).unwrap(),
            Camera::telephoto_640x480()
        );
    }

    #[test]
    fn bad_json_and_values_are_rejected_with_reasons() {
        let base = r#"{"fx": FX, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": W,
            "height": 480, "distortion": D}"#;
        let make =
            |fx: &str, w: &str, d: &str| base.replace("FX", fx).replace("W", w).replace("D", d);
        for (json, needle) in [
            (make("-1", "640", "[0,0,0,0,0]"), "fx"),
            (make("0", "640", "[0,0,0,0,0]"), "fx"),
            (make("1500", "0", "[0,0,0,0,0]"), "zero side"),
            (make("1500", "-640", "[0,0,0,0,0]"), "expected u32"),
            (make("1500", "640", "[0,0,0,0]"), "5"),
            (make("1500", "640", "[0,0,0,0,0,0]"), "got 6"),
            (r#"{"fx": 1}"#.to_string(), "missing field"),
            (
                make("1500", "640", "[0,0,0,0,0]").replace("\"cx\"", "\"c_x\""),
                "c_x",
            ),
            ("not json".to_string(), "line 1"),
        ] {
            let err = Camera::from_json_str(&json).unwrap_err().to_string();
            assert!(err.contains(needle), "{json}: {err}");
            assert!(err.starts_with("camera JSON is not valid"), "{err}");
        }
        assert!(Camera::new(f64::NAN, 1.0, 0.0, 0.0, 1, 1, [0.0; 5]).is_err());
        assert!(Camera::new(1.0, 1.0, f64::INFINITY, 0.0, 1, 1, [0.0; 5]).is_err());
        let e = Camera::new(1.0, 1.0, 0.0, 0.0, 1, 1, [0.0, f64::NAN, 0.0, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("k2"), "{e}");
    }

    #[test]
    fn malformed_camera_files_get_messages_naming_the_field() {
        let good = r#"{"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640,
            "height": 480, "distortion": [0, 0, 0, 0, 0]}"#;
        let cases = [
            // OpenCV's 8-coefficient rational model.
            (
                good.replace(
                    "[0, 0, 0, 0, 0]",
                    "[0.1, -0.2, 0, 0, 0.01, 0.3, -0.1, 0.02]",
                ),
                &[
                    "camera field `distortion` takes 5 values [k1, k2, p1, p2, k3] (OpenCV's order), got 8",
                    "k4–k6",
                ][..],
            ),
            (
                good.replace(r#""fy": 1500, "#, ""),
                &["missing field `fy`"][..],
            ),
            (
                good.replace(r#""fx": 1500"#, r#""fx": 1e400"#),
                &[
                    "camera field `fx` takes a finite number of pixels",
                    "out of range",
                ][..],
            ),
            (
                good.replace(r#""cy": 239.5"#, r#""cy": "centre""#),
                &[
                    "camera field `cy` takes a finite number of pixels",
                    "string",
                ][..],
            ),
            (
                good.replace(r#""fx": 1500"#, r#""fx": -1500"#),
                &["fx = -1500 is not a positive focal length"][..],
            ),
            (
                good.replace(r#""height": 480"#, r#""height": 480.5"#),
                &["camera field `height` takes a whole number of pixels"][..],
            ),
            (
                good.replace(r#""fy": 1500"#, r#""fy": 1500, "fx": 1400"#),
                &["camera field `fx` is given twice"][..],
            ),
            (
                good.replace(r#""fx": 1500"#, r#""f": 1500"#),
                &[
                    "unknown camera field `f`",
                    "fx, fy, cx, cy, width, height, distortion",
                ][..],
            ),
            ("[1500, 1500]".to_owned(), &["a camera object"][..]),
        ];
        for (json, needles) in cases {
            let err = Camera::from_json_str(&json).unwrap_err().to_string();
            for needle in needles {
                assert!(err.contains(needle), "{json}: {err} lacks {needle}");
            }
            // At most one position, at the end, from the parser (value checks after parsing
            // have none; their field names them).
            assert!(err.matches(" at line ").count() <= 1, "{err}");
            assert!(!err.contains("trailing characters"), "{err}");
        }
    }

    #[test]
    fn camera_files_may_start_with_a_byte_order_mark() {
        let dir = std::env::temp_dir().join(format!("sins-camera-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("camera.json");
        let text = format!(
            "\u{feff}{}",
            Camera::telephoto_640x480().to_json_string().unwrap()
        );
        std::fs::write(&path, text).unwrap();
        let read = Camera::from_path(&path);
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(read.unwrap(), Camera::telephoto_640x480());
    }

    #[test]
    fn from_path_names_the_file() {
        let err = Camera::from_path(Path::new("/nonexistent/cam.json")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/cam.json"));
    }
}
