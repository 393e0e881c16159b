//! [`GrayImage`]: an 8-bit grayscale image, row-major, the product's one image type.

use crate::error::{Result, VisionError};

/// The most pixels an image may have (2²⁶, e.g. 8192 × 8192): what the renderer draws and the
/// CLI reads, so that no size given in a file or on the command line can exhaust memory.
pub const MAX_PIXELS: usize = 1 << 26;

/// An 8-bit grayscale image, row-major (`pixels[y * width + x]`), 0 = black, 255 = white.
///
/// ```
/// use pose_vision::GrayImage;
/// let img = GrayImage::from_fn(3, 2, |x, y| (10 * x + y) as u8);
/// assert_eq!(img.get(2, 1), Some(21));
/// assert_eq!(img.get(3, 0), None);
/// let framed = img.with_margin(1, 255);
/// assert_eq!((framed.width(), framed.height()), (5, 4));
/// assert_eq!(framed.get(3, 2), Some(21));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GrayImage {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

impl GrayImage {
    /// An image of one value.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        Self {
            width,
            height,
            pixels: vec![value; width * height],
        }
    }

    /// An image whose pixel `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> u8) -> Self {
        let mut pixels = Vec::with_capacity(width * height);
        for y in 0..height {
            pixels.extend((0..width).map(|x| f(x, y)));
        }
        Self {
            width,
            height,
            pixels,
        }
    }

    /// An image from row-major pixels.
    ///
    /// # Errors
    /// [`VisionError::InvalidInput`] when `pixels` does not hold `width × height` values.
    pub fn from_pixels(width: usize, height: usize, pixels: Vec<u8>) -> Result<Self> {
        if width.checked_mul(height) != Some(pixels.len()) {
            return Err(VisionError::InvalidInput(format!(
                "{} pixels do not make a {width} × {height} image",
                pixels.len()
            )));
        }
        Ok(Self {
            width,
            height,
            pixels,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// Pixel `(x, y)`, `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<u8> {
        (x < self.width && y < self.height).then(|| self.pixels[y * self.width + x])
    }

    /// Makes this a `width × height` image whose pixels the caller overwrites, reusing its
    /// buffer (the detector's shrunk image, one per frame without an allocation).
    pub(crate) fn reshape(&mut self, width: usize, height: usize) -> &mut [u8] {
        (self.width, self.height) = (width, height);
        self.pixels.resize(width * height, 0);
        &mut self.pixels
    }

    /// The image inside a margin of `margin` pixels of `value` on every side.
    pub fn with_margin(&self, margin: usize, value: u8) -> Self {
        let (w, h) = (self.width + 2 * margin, self.height + 2 * margin);
        Self::from_fn(w, h, |x, y| {
            match (x.checked_sub(margin), y.checked_sub(margin)) {
                (Some(sx), Some(sy)) => self.get(sx, sy).unwrap_or(value),
                _ => value,
            }
        })
    }
}
