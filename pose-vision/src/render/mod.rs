//! A renderer of the camera target: the grayscale image a camera takes of it at a pose, by
//! ray casting each pixel's samples through the camera model (distortion included), with the
//! true image position of every visible marker corner.
//!
//! Each pixel is the mean of `supersampling²` rays through a regular grid of points in the
//! pixel (pixel-centre coordinates: pixel `(i, j)` covers `[i − ½, i + ½] × [j − ½, j + ½]`).
//! A ray starts at the camera centre through the *undistorted* normalised point of its sample,
//! so the image carries the lens distortion exactly as [`Camera::project`] does. Each ray
//! shows the nearest of: a marker's black border and cells and its white quiet zone (front
//! side only), the body box, or the background.
//!
//! Not done yet (issue 11, item 3): blur, noise, gain, lighting gradient, textured
//! backgrounds.

mod scene;

use nalgebra::{Vector2, Vector3};
use rayon::prelude::*;

use crate::aruco::Dictionary;
use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::image::GrayImage;
use crate::pose::Pose;
use crate::target::Target;
use scene::{Scene, Surface};

/// Gray levels and sampling of a rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Rays per pixel along each axis (1 to 16): `supersampling²` rays a pixel.
    pub supersampling: usize,
    /// Gray level where no ray meets the target.
    pub background: u8,
    /// Gray level of the body (our assumption: the paper does not give its colour).
    pub body: u8,
    /// Gray level of white cells and quiet zones.
    pub white: u8,
    /// Gray level of black cells and borders.
    pub black: u8,
    /// White margin around each marker's black square, in cells (a cell is a sixth of the
    /// square): how much paper shows around a printed marker (our assumption).
    pub quiet_zone_cells: f64,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            supersampling: 4,
            background: 60,
            body: 170,
            white: 255,
            black: 0,
            quiet_zone_cells: 1.0,
        }
    }
}

/// A marker whose four corners are all visible, with their true image positions.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedMarker {
    /// DICT_4X4_100 id.
    pub id: u32,
    /// TL, TR, BR, BL of the marker in pixel-centre coordinates ([`Camera::project`]).
    pub corners: [Vector2<f64>; 4],
}

/// A rendered image and what it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The image, the camera's width × height.
    pub image: GrayImage,
    /// The markers facing the camera with all four corners in the image and unoccluded, in
    /// id order.
    pub markers: Vec<RenderedMarker>,
}

/// Renders `target` (markers from `dictionary`) seen by `camera` at `pose`
/// (`p_cam = R·p_target + t`).
///
/// ```
/// use nalgebra::Vector3;
/// use pose_vision::{Camera, DICT_4X4_100, Pose, Target};
/// use pose_vision::render::{RenderParams, render};
/// let camera = Camera::new(400.0, 400.0, 31.5, 23.5, 64, 48, [0.0; 5]).unwrap();
/// // Looking down the target's axis from 1.5 m: the camera's z against the target's +z.
/// let pose = Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, 1500.0));
/// let params = RenderParams { supersampling: 2, ..RenderParams::default() };
/// let out = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params).unwrap();
/// assert_eq!((out.image.width(), out.image.height()), (64, 48));
/// ```
///
/// # Errors
/// [`VisionError::InvalidParameter`] for a supersampling outside 1–16 or a negative or
/// non-finite quiet zone; [`VisionError::InvalidInput`] for a marker id not in `dictionary`.
pub fn render(
    target: &Target,
    dictionary: &Dictionary,
    camera: &Camera,
    pose: &Pose,
    params: &RenderParams,
) -> Result<Rendered> {
    let n = params.supersampling;
    if !(1..=16).contains(&n) {
        return Err(VisionError::InvalidParameter {
            name: "supersampling".into(),
            value: n.to_string(),
            expected: "1 to 16 rays per pixel along each axis".into(),
        });
    }
    let q = params.quiet_zone_cells;
    if !(q.is_finite() && q >= 0.0) {
        return Err(VisionError::InvalidParameter {
            name: "quiet_zone_cells".into(),
            value: q.to_string(),
            expected: "a finite margin ≥ 0 cells".into(),
        });
    }
    // The camera centre and ray directions in the target frame.
    let rt = pose.rotation.inverse();
    let origin = -(rt * pose.translation);
    let mut scene = Scene::new(target, dictionary, q)?;
    scene.cull_for(&origin);
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let level = |s: Option<Surface>| match s {
        None => params.background,
        Some(Surface::Body) => params.body,
        Some(Surface::White) => params.white,
        Some(Surface::Black) => params.black,
    };
    let pixel = |i: usize, j: usize| {
        let mut sum = 0u32;
        for sj in 0..n {
            for si in 0..n {
                let offset = |k: usize| (k as f64 + 0.5) / n as f64 - 0.5;
                let uv = Vector2::new(i as f64 + offset(si), j as f64 + offset(sj));
                // A sample beyond the invertible region of the lens sees nothing.
                let hit = camera.undistort_pixel(&uv).ok().and_then(|xn| {
                    let dir = rt * Vector3::new(xn.x, xn.y, 1.0);
                    scene.trace(&origin, &dir, None).map(|(_, s)| s)
                });
                sum += u32::from(level(hit));
            }
        }
        let count = (n * n) as u32;
        ((sum + count / 2) / count) as u8
    };
    // Rows in parallel: each pixel depends on nothing but its rays.
    let mut pixels = vec![0u8; w * h];
    pixels
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(j, row)| {
            for (i, p) in row.iter_mut().enumerate() {
                *p = pixel(i, j);
            }
        });
    let image = GrayImage::from_pixels(w, h, pixels)?;
    let markers = target
        .markers()
        .iter()
        .filter_map(|m| {
            let visible = |c: &Vector3<f64>| {
                let dir = c - origin;
                let occluded = scene
                    .trace(&origin, &dir, Some(m.id))
                    .is_some_and(|(t, _)| t < 1.0 - 1e-9);
                dir.dot(&m.normal) < 0.0 && !occluded
            };
            if !m.corners.iter().all(visible) {
                return None;
            }
            let mut corners = [Vector2::zeros(); 4];
            for (out, c) in corners.iter_mut().zip(&m.corners) {
                let uv = camera.project(pose, c).ok()?;
                if !camera.is_inside_image(&uv) {
                    return None;
                }
                *out = uv;
            }
            Some(RenderedMarker { id: m.id, corners })
        })
        .collect();
    Ok(Rendered { image, markers })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::DICT_4X4_100;

    /// Looking down the target's axis from `distance` mm above the body centre.
    fn from_above(distance: f64) -> Pose {
        Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, distance))
    }

    #[test]
    fn corners_are_the_camera_projection_and_edges_sit_there() {
        let camera = Camera::new(800.0, 800.0, 319.5, 239.5, 640, 480, [0.0; 5]).unwrap();
        let target = Target::paper();
        let pose = from_above(725.0);
        let params = RenderParams {
            supersampling: 8,
            ..RenderParams::default()
        };
        let out = render(&target, &DICT_4X4_100, &camera, &pose, &params).unwrap();
        let ids: Vec<u32> = out.markers.iter().map(|m| m.id).collect();
        // The top face's 8. The side faces' +v facets face the camera too, but the top face's
        // edge hides their lower corners (15 mm below it) from 600 mm above.
        assert_eq!(ids, [0, 1, 2, 3, 4, 5, 6, 7]);
        for m in &out.markers {
            let marker = target.marker(m.id).unwrap();
            for (uv, c) in m.corners.iter().zip(&marker.corners) {
                assert_eq!(*uv, camera.project(&pose, c).unwrap());
            }
        }
        // The left edge of marker 0's black square, read from the image along the row through
        // its top border cell: x_edge = (last pixel + ½) − Σ darkness over a window.
        let tl = out.markers[0].corners[0];
        let cell = (out.markers[0].corners[1].x - tl.x) / 6.0;
        let row = (tl.y + cell / 2.0).round() as usize;
        let first = tl.x.floor() as usize - 3;
        let last = first + 6;
        let dark: f64 = (first..=last)
            .map(|x| f64::from(255 - out.image.get(x, row).unwrap()) / 255.0)
            .sum();
        let edge = last as f64 + 0.5 - dark;
        assert!((edge - tl.x).abs() < 0.07, "edge {edge} vs corner {}", tl.x);
    }

    #[test]
    fn cells_land_where_the_distorted_projection_puts_them() {
        let distortion = [-0.2, 0.05, 0.001, -0.0005, 0.0];
        let camera = Camera::new(500.0, 500.0, 319.5, 239.5, 640, 480, distortion).unwrap();
        let target = Target::paper();
        let pose = Pose::from_rpy_deg(160.0, 25.0, 15.0, &Vector3::new(40.0, -30.0, 650.0));
        let out = render(
            &target,
            &DICT_4X4_100,
            &camera,
            &pose,
            &RenderParams::default(),
        )
        .unwrap();
        assert!(out.markers.len() >= 6, "{} markers", out.markers.len());
        let mut checked = 0;
        for m in &out.markers {
            let marker = target.marker(m.id).unwrap();
            let [tl, tr, _, bl] = marker.corners;
            let bits = DICT_4X4_100.bits(m.id).unwrap();
            let side_px = (0..4)
                .map(|k| (m.corners[(k + 1) % 4] - m.corners[k]).norm())
                .fold(f64::INFINITY, f64::min);
            if side_px / 6.0 < 3.5 {
                continue; // cells too small for a pixel to lie wholly inside one
            }
            // Every cell centre of the 6 × 6 grid: border black, inner cells their bits.
            for row in 0..6 {
                for col in 0..6 {
                    let (a, b) = ((col as f64 + 0.5) / 6.0, (row as f64 + 0.5) / 6.0);
                    let p = tl + (tr - tl) * a + (bl - tl) * b;
                    let uv = camera.project(&pose, &p).unwrap();
                    let px = out
                        .image
                        .get(uv.x.round() as usize, uv.y.round() as usize)
                        .unwrap();
                    let inner = (1..5).contains(&row) && (1..5).contains(&col);
                    let white = inner && bits.get(row - 1, col - 1);
                    assert_eq!(
                        px,
                        if white { 255 } else { 0 },
                        "id {} cell {row},{col}",
                        m.id
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 6 * 36, "{checked} cells checked");
    }

    #[test]
    fn nothing_in_view_gives_the_background() {
        let camera = Camera::new(400.0, 400.0, 31.5, 23.5, 64, 48, [0.0; 5]).unwrap();
        // The target 1.5 m behind the camera.
        let pose = Pose::from_rpy_deg(0.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, -1500.0));
        let params = RenderParams {
            supersampling: 1,
            ..RenderParams::default()
        };
        let out = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params).unwrap();
        assert!(out.markers.is_empty());
        assert!(out.image.pixels().iter().all(|&p| p == params.background));
    }

    #[test]
    fn bad_parameters_are_named() {
        let camera = Camera::new(400.0, 400.0, 31.5, 23.5, 64, 48, [0.0; 5]).unwrap();
        let run = |params: RenderParams| {
            render(
                &Target::paper(),
                &DICT_4X4_100,
                &camera,
                &from_above(1500.0),
                &params,
            )
            .unwrap_err()
            .to_string()
        };
        let e = run(RenderParams {
            supersampling: 0,
            ..RenderParams::default()
        });
        assert!(e.contains("supersampling"), "{e}");
        let e = run(RenderParams {
            quiet_zone_cells: f64::NAN,
            ..RenderParams::default()
        });
        assert!(e.contains("quiet_zone_cells"), "{e}");
    }
}
