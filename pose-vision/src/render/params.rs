//! [`RenderParams`]: what the renderer draws and which image effects it applies, each
//! checked against its range before any work.

use crate::error::{Result, VisionError};
use crate::image::GrayImage;

/// Gray levels, sampling and image effects of a rendering. [`RenderParams::default`] is the
/// clean image: no gain, gradient, blur or noise, a uniform backdrop.
///
/// ```
/// use pose_vision::render::{Backdrop, Gradient, RenderParams};
/// // A soft, noisy, unevenly lit frame over a cluttered backdrop.
/// let params = RenderParams {
///     blur_sigma_px: 0.8,
///     noise_sigma: 3.0,
///     seed: 42,
///     gradient: Gradient { strength: 0.3, angle_deg: 45.0 },
///     backdrop: Backdrop::Texture { scale_px: 40.0, contrast: 50.0 },
///     ..RenderParams::default()
/// };
/// assert!(params.check().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Rays per pixel along each axis (1 to 16): `supersampling²` rays a pixel.
    pub supersampling: usize,
    /// Gray level where no ray meets the target (the mean level of a textured backdrop).
    pub background: u8,
    /// Gray level of the body and the wedges (our assumption: the paper does not give its
    /// colour).
    pub body: u8,
    /// Gray level of white cells and quiet zones.
    pub white: u8,
    /// Gray level of black cells and borders.
    pub black: u8,
    /// White margin around each marker's black square, in cells (a cell is a sixth of the
    /// square), 0 to 4: how much paper shows around a printed marker (our assumption). A
    /// tilted marker's wedge carries its quiet zone, so the wedge grows with it.
    pub quiet_zone_cells: f64,
    /// What lies behind the target.
    pub backdrop: Backdrop,
    /// Multiplicative gain on every level (0 to 16; 1 = none): exposure.
    pub gain: f64,
    /// Gray levels added after the gain (−255 to 255): black level.
    pub offset: f64,
    /// A linear lighting gradient across the image.
    pub gradient: Gradient,
    /// Standard deviation of the Gaussian blur, px (0 to 20; 0 = none): defocus and the
    /// lens's point spread.
    pub blur_sigma_px: f64,
    /// Standard deviation of the additive Gaussian noise, gray levels (0 to 255; 0 = none).
    pub noise_sigma: f64,
    /// Seed of the noise and of a textured backdrop: one seed, one image, bit for bit.
    pub seed: u64,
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
            backdrop: Backdrop::Uniform,
            gain: 1.0,
            offset: 0.0,
            gradient: Gradient::default(),
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
            seed: 0,
        }
    }
}

/// What a ray that misses the target sees.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Backdrop {
    /// The `background` level everywhere.
    #[default]
    Uniform,
    /// Seeded fractal value noise (4 octaves) fixed in the image, `background ± contrast`:
    /// clutter for a detector to ignore.
    Texture {
        /// Size of the largest features, px (1 to 10 000).
        scale_px: f64,
        /// Largest departure from `background`, gray levels (0 to 255).
        contrast: f64,
    },
    /// An image of the camera's size behind the target (a photograph of a scene), each ray
    /// seeing the pixel its sample falls in.
    Image(GrayImage),
}

/// Lighting that changes linearly across the image: each level is multiplied by
/// `1 + strength · s`, where `s` runs from −1 to 1 across the image along the direction
/// `angle_deg` (from the image's +x towards its +y, i.e. clockwise on screen), 0 at the
/// image centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gradient {
    /// Half the relative change from the dark side to the bright side (0 to 1; 0 = none).
    pub strength: f64,
    /// Direction in which the light increases, degrees (−360 to 360).
    pub angle_deg: f64,
}

/// Largest quiet zone, in cells.
const MAX_QUIET_ZONE_CELLS: f64 = 4.0;

impl RenderParams {
    /// Checks every field against its range.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the first field out of range (a backdrop's
    /// as `backdrop.scale_px`, a gradient's as `gradient.strength`) and its valid range.
    pub fn check(&self) -> Result<()> {
        let n = self.supersampling;
        if !(1..=16).contains(&n) {
            return Err(VisionError::invalid(
                "supersampling",
                n,
                "1 to 16 rays per pixel along each axis",
            ));
        }
        in_range(
            "quiet_zone_cells",
            self.quiet_zone_cells,
            0.0,
            MAX_QUIET_ZONE_CELLS,
            "cells",
        )?;
        if let Backdrop::Texture { scale_px, contrast } = &self.backdrop {
            let (scale_px, contrast) = (*scale_px, *contrast);
            in_range("backdrop.scale_px", scale_px, 1.0, 1e4, "px")?;
            in_range("backdrop.contrast", contrast, 0.0, 255.0, "gray levels")?;
        }
        in_range("gain", self.gain, 0.0, 16.0, "(a factor)")?;
        in_range("offset", self.offset, -255.0, 255.0, "gray levels")?;
        in_range(
            "gradient.strength",
            self.gradient.strength,
            0.0,
            1.0,
            "(a fraction)",
        )?;
        in_range(
            "gradient.angle_deg",
            self.gradient.angle_deg,
            -360.0,
            360.0,
            "degrees",
        )?;
        in_range("blur_sigma_px", self.blur_sigma_px, 0.0, 20.0, "px")?;
        in_range("noise_sigma", self.noise_sigma, 0.0, 255.0, "gray levels")
    }
}

/// `value` must be finite and within `[lo, hi]`.
pub(crate) fn in_range(name: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(VisionError::invalid(
            name,
            value,
            format!("a finite value from {lo} to {hi} {unit}"),
        ))
    }
}
