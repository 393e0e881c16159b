//! [`Region`]: a rectangle of an image's pixels — the zone a threshold and its borders are
//! computed in (the whole image, or the decimated mode's crop around a small candidate).

use nalgebra::Vector2;

/// A rectangle of pixels, `x0..x1` × `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Region {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Region {
    /// Every pixel of a `width × height` image.
    pub(crate) fn whole(width: usize, height: usize) -> Self {
        Self {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// The region's centre, pixel-centre coordinates.
    pub(crate) fn centre(&self) -> Vector2<f64> {
        Vector2::new(
            0.5 * (self.x0 + self.x1) as f64 - 0.5,
            0.5 * (self.y0 + self.y1) as f64 - 0.5,
        )
    }

    /// The region grown by `by` pixels each side, clipped to a `width × height` image.
    pub(crate) fn grown(&self, by: usize, width: usize, height: usize) -> Self {
        Self {
            x0: self.x0.saturating_sub(by),
            y0: self.y0.saturating_sub(by),
            x1: (self.x1 + by).min(width),
            y1: (self.y1 + by).min(height),
        }
    }

    /// Whether the two share a pixel.
    pub(crate) fn overlaps(&self, o: &Self) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The smallest region holding both.
    pub(crate) fn union(&self, o: &Self) -> Self {
        Self {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    pub(crate) fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub(crate) fn height(&self) -> usize {
        self.y1 - self.y0
    }
}
