//! A renderer of the camera target: the grayscale image a camera takes of it at a pose, by
//! ray casting each pixel's samples through the camera model (distortion included), with the
//! true image position of every visible marker corner; and [`clutter`], images with no marker
//! in them for a detector's false-detection tests.
//!
//! # Geometry
//! Each pixel is the mean of `supersampling²` rays through a regular grid of points in the
//! pixel (pixel-centre coordinates: pixel `(i, j)` covers `[i − ½, i + ½] × [j − ½, j + ½]`).
//! A ray starts at the camera centre through the *undistorted* normalised point of its sample,
//! so the image carries the lens distortion exactly as [`Camera::project`] does. Each ray
//! shows the nearest of: a marker's black border and cells and its white quiet zone (front
//! side only), the body box, the walls of the wedges the tilted markers sit on (body surface),
//! or the backdrop — uniform, a seeded texture fixed in the image, or an image
//! ([`Backdrop`]).
//!
//! # Effects, in this order
//! 1. geometry: the mean level of each pixel's rays, as a real number;
//! 2. gain, offset and lighting gradient: `level · gain · (1 + strength · s) + offset`
//!    ([`Gradient`]);
//! 3. Gaussian blur of `blur_sigma_px` (separable, radius ⌈3σ⌉, border pixels repeated);
//! 4. additive Gaussian noise of `noise_sigma` gray levels, seeded by `seed`;
//! 5. quantisation: rounded to the nearest level, clamped to 0–255.
//!
//! Blur comes after the lighting because optics blur the light that reaches the sensor, and
//! noise after the blur because it arises in the sensor, pixel by pixel. With the defaults
//! steps 2–4 do nothing, and the image is the geometry's mean rounded.

pub mod clutter;
mod effects;
mod params;
mod scene;
mod score;
mod texture;

use nalgebra::{Vector2, Vector3};
use rayon::prelude::*;

use crate::aruco::Dictionary;
use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::image::{GrayImage, MAX_PIXELS};
use crate::pose::Pose;
use crate::target::Target;
pub use clutter::{Clutter, clutter_image, clutter_kinds};
pub use params::{Backdrop, Gradient, RenderParams};
use scene::{Scene, Surface};
pub use score::{Scored, Verdict, marker_size_px, score};
use texture::ValueNoise;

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
    /// The markers facing the camera with all four corners in the image and hidden by nothing
    /// (body, wedge walls, other markers), in id order.
    pub markers: Vec<RenderedMarker>,
}

/// Renders `target` (markers from `dictionary`) seen by `camera` at `pose`
/// (`p_cam = R·p_target + t`).
///
/// ```
/// use nalgebra::Vector3;
/// use pose_vision::{Camera, DICT_4X4_100, Pose, Target};
/// use pose_vision::render::{RenderParams, render};
/// let camera = Camera::ideal(400.0, 64, 48).unwrap();
/// // Looking down the target's axis from 1.5 m: the camera's z against the target's +z.
/// let pose = Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, 1500.0));
/// let params = RenderParams { supersampling: 2, blur_sigma_px: 0.7, ..RenderParams::default() };
/// let out = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params).unwrap();
/// assert_eq!((out.image.width(), out.image.height()), (64, 48));
/// ```
///
/// # Errors
/// [`VisionError::InvalidParameter`] for a parameter out of range ([`RenderParams::check`])
/// or a camera of more than [`MAX_PIXELS`] pixels (named `camera`), a backdrop image not of
/// the camera's size (named `backdrop`);
/// [`VisionError::InvalidInput`] for a marker id not in `dictionary`.
pub fn render(
    target: &Target,
    dictionary: &Dictionary,
    camera: &Camera,
    pose: &Pose,
    params: &RenderParams,
) -> Result<Rendered> {
    params.check()?;
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    if w.checked_mul(h).is_none_or(|n| n > MAX_PIXELS) {
        return Err(VisionError::invalid(
            "camera",
            format!("{w} × {h} px"),
            format!("at most {MAX_PIXELS} pixels (e.g. 8192 × 8192)"),
        ));
    }
    if let Backdrop::Image(image) = &params.backdrop
        && (image.width(), image.height()) != (w, h)
    {
        return Err(VisionError::invalid(
            "backdrop",
            format!("an image of {} × {} px", image.width(), image.height()),
            format!("an image of the camera's size, {w} × {h} px"),
        ));
    }
    // The camera centre and ray directions in the target frame.
    let rt = pose.rotation.inverse();
    let origin = -(rt * pose.translation);
    let mut scene = Scene::new(target, dictionary, params.quiet_zone_cells)?;
    scene.cull_for(&origin);
    let mut levels = geometry(&scene, camera, &origin, &rt, params, true);
    effects::light(&mut levels, w, params.gain, params.offset, &params.gradient);
    effects::blur(&mut levels, w, params.blur_sigma_px);
    effects::add_noise(&mut levels, params.noise_sigma, params.seed);
    let image = GrayImage::from_pixels(w, h, effects::quantise(&levels))?;
    let markers = target
        .markers()
        .iter()
        .filter_map(|m| {
            // A marker's own wedge cannot hide its corners from a point that sees its front
            // (the wedge is convex and the marker is one of its faces), so the trace skips it:
            // corners on the wedge's edges would otherwise meet its walls at rounding distance.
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

/// The cone of directions from the camera centre that can meet the target, tested once per
/// tile of pixels: a tile whose centre's ray lies well outside it needs no ray traced. It
/// spares most of a frame's pixels (the target fills a small part of the paper's images)
/// their lens inversion and scene tests.
struct TargetCone {
    /// Per tile, row-major, whether every ray of its pixels misses the target; empty when
    /// the camera is within the target's sphere (nothing is spared).
    missed: Vec<bool>,
    tiles_across: usize,
}

impl TargetCone {
    /// Side of a tile, px.
    const TILE: usize = 8;
    /// The margin around the cone, px at the smaller focal length: a tile's samples lie within
    /// 0.71 · TILE px of its centre, and 6 px more cover the lens's local stretch of that
    /// distance several times over.
    const MARGIN_PX: f64 = 0.71 * Self::TILE as f64 + 6.0;

    fn new(
        scene: &Scene,
        camera: &Camera,
        origin: &Vector3<f64>,
        rt: &nalgebra::Rotation3<f64>,
    ) -> Self {
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let tiles_across = w.div_ceil(Self::TILE);
        let none = Self {
            missed: Vec::new(),
            tiles_across,
        };
        let (radius, distance) = (scene.radius(), origin.norm());
        if distance <= radius * 1.001 {
            return none;
        }
        let half_angle =
            (radius / distance).asin() + Self::MARGIN_PX / camera.fx().min(camera.fy());
        if half_angle >= std::f64::consts::FRAC_PI_2 {
            return none;
        }
        // The direction to the target's origin in the camera frame (rt maps camera to target).
        let towards = rt.inverse() * (-origin / distance);
        let cos_limit = half_angle.cos();
        let centre = |t: usize, n: usize| {
            ((t * Self::TILE) as f64 + (Self::TILE as f64 - 1.0) / 2.0).min(n as f64)
        };
        let missed = (0..h.div_ceil(Self::TILE))
            .flat_map(|tj| (0..tiles_across).map(move |ti| (ti, tj)))
            .map(|(ti, tj)| {
                camera
                    .undistort_pixel(&Vector2::new(centre(ti, w), centre(tj, h)))
                    .is_ok_and(|xn| {
                        Vector3::new(xn.x, xn.y, 1.0).normalize().dot(&towards) < cos_limit
                    })
            })
            .collect();
        Self {
            missed,
            tiles_across,
        }
    }

    /// Whether no ray of pixel `(i, j)` can meet the target.
    fn misses(&self, i: usize, j: usize) -> bool {
        let tile = (j / Self::TILE) * self.tiles_across + i / Self::TILE;
        self.missed.get(tile).copied().unwrap_or(false)
    }
}

/// The mean level of each pixel's rays, row-major: step 1 of the module docs. With `cull`,
/// pixels outside the [`TargetCone`] take the backdrop without tracing (the same levels).
fn geometry(
    scene: &Scene,
    camera: &Camera,
    origin: &Vector3<f64>,
    rt: &nalgebra::Rotation3<f64>,
    params: &RenderParams,
    cull: bool,
) -> Vec<f64> {
    let n = params.supersampling;
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let base = f64::from(params.background);
    let texture = match &params.backdrop {
        Backdrop::Texture { scale_px, contrast } => {
            Some((ValueNoise::new(params.seed, *scale_px), *contrast))
        }
        _ => None,
    };
    let backdrop = |uv: &Vector2<f64>| match (&params.backdrop, texture) {
        (_, Some((noise, contrast))) => base + contrast * noise.signed(uv.x, uv.y),
        // The sample lies in the pixel nearest to it; samples stay inside the image.
        (Backdrop::Image(image), _) => f64::from(
            image
                .get(uv.x.round() as usize, uv.y.round() as usize)
                .unwrap_or(params.background),
        ),
        _ => base,
    };
    let level = |s: Surface| {
        f64::from(match s {
            Surface::Body => params.body,
            Surface::White => params.white,
            Surface::Black => params.black,
        })
    };
    let offset = |k: usize| (k as f64 + 0.5) / n as f64 - 0.5;
    let cone = TargetCone::new(scene, camera, origin, rt);
    let cone = cull.then_some(cone);
    let pixel = |i: usize, j: usize| {
        if cone.as_ref().is_some_and(|c| c.misses(i, j)) {
            // Every ray of the pixel misses the target: the backdrop alone, sample by sample
            // as below, so the image is the same as without the test.
            let mut sum = 0.0;
            for sj in 0..n {
                for si in 0..n {
                    sum += backdrop(&Vector2::new(i as f64 + offset(si), j as f64 + offset(sj)));
                }
            }
            return sum / (n * n) as f64;
        }
        let mut sum = 0.0;
        for sj in 0..n {
            for si in 0..n {
                let uv = Vector2::new(i as f64 + offset(si), j as f64 + offset(sj));
                // A sample beyond the invertible region of the lens sees the backdrop.
                let hit = camera.undistort_pixel(&uv).ok().and_then(|xn| {
                    let dir = rt * Vector3::new(xn.x, xn.y, 1.0);
                    scene.trace(origin, &dir, None).map(|(_, s)| s)
                });
                sum += hit.map_or_else(|| backdrop(&uv), level);
            }
        }
        sum / (n * n) as f64
    };
    // Rows in parallel: each pixel depends on nothing but its rays.
    let mut levels = vec![0.0; w * h];
    levels
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(j, row)| {
            for (i, p) in row.iter_mut().enumerate() {
                *p = pixel(i, j);
            }
        });
    levels
}

#[cfg(test)]
mod tests;
