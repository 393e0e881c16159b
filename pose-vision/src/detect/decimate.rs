//! The shrunk image of the decimated mode (OpenCV's "Aruco3" idea): the thresholds and
//! contours see an image `factor` times smaller on each side, each of its pixels the rounded
//! mean of a `factor × factor` block; bits and corners are then read at full resolution.
//!
//! A whole-number factor keeps the geometry exact: shrunk pixel `u` covers full pixels
//! `factor·u … factor·u + factor − 1`, so its centre is [`to_full`]`(u)` in the full image's
//! pixel-centre coordinates. The last `width mod factor` columns (and rows) are dropped; a
//! marker there is too close to the border to be kept anyway.

use crate::image::GrayImage;

/// Largest factor: sums of `8 × 8` pixels fit `u16`.
pub(crate) const MAX_FACTOR: usize = 8;

/// The shrunk image and its buffer of column sums, reused from one frame to the next.
#[derive(Debug, Default)]
pub(crate) struct Decimator {
    /// Per full-resolution column: the sum of the current block row's `factor` pixels.
    columns: Vec<u16>,
    /// The shrunk image.
    pub(crate) image: GrayImage,
}

impl Decimator {
    /// Shrinks `image` by `factor` (2 to [`MAX_FACTOR`]) into [`Decimator::image`].
    pub(crate) fn shrink(&mut self, image: &GrayImage, factor: usize) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.shrink_avx2(image, factor) };
        }
        self.shrink_any(image, factor);
    }

    /// [`shrink_any`](Self::shrink_any) compiled for AVX2: twice the baseline's lanes for the
    /// block sums, 4 % of the decimated detection (sums are integers: the same image).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn shrink_avx2(&mut self, image: &GrayImage, factor: usize) {
        self.shrink_any(image, factor);
    }

    /// The body of [`shrink`](Self::shrink), inlined into each instruction set's copy.
    #[inline(always)]
    fn shrink_any(&mut self, image: &GrayImage, factor: usize) {
        // One copy per factor: with the block size known, the block sums vectorise and the
        // division by the area is a multiplication (a run-time `div` per pixel was 40 % of
        // the call's own time).
        match factor {
            2 => self.halve(image),
            3 => self.shrink_by::<3>(image),
            4 => self.shrink_by::<4>(image),
            5 => self.shrink_by::<5>(image),
            6 => self.shrink_by::<6>(image),
            7 => self.shrink_by::<7>(image),
            _ => self.shrink_by::<8>(image),
        }
    }

    /// Factor 2, the common one, without the column sums: each shrunk pixel straight from its
    /// block's four pixels, whose pairs vectorise as interleaved loads, one pass a row where the
    /// column sums take three (a third of the decimation's time saved, 3–4 % of a frame).
    #[inline(always)]
    fn halve(&mut self, image: &GrayImage) {
        let w = image.width();
        let (sw, sh) = (w / 2, image.height() / 2);
        let out = self.image.reshape(sw, sh);
        let px = image.pixels();
        for (y, row) in out.chunks_exact_mut(sw.max(1)).take(sh).enumerate() {
            let top = &px[2 * y * w..][..2 * sw];
            let bottom = &px[(2 * y + 1) * w..][..2 * sw];
            for ((o, t), b) in row
                .iter_mut()
                .zip(top.chunks_exact(2))
                .zip(bottom.chunks_exact(2))
            {
                let sum = u16::from(t[0]) + u16::from(t[1]) + u16::from(b[0]) + u16::from(b[1]);
                // Rounded to nearest, as `shrink_by`'s.
                *o = ((sum + 2) / 4) as u8;
            }
        }
    }

    #[inline(always)]
    fn shrink_by<const F: usize>(&mut self, image: &GrayImage) {
        let (w, h) = (image.width(), image.height());
        let (sw, sh) = (w / F, h / F);
        let area = (F * F) as u16;
        let out = self.image.reshape(sw, sh);
        self.columns.resize(w, 0);
        let px = image.pixels();
        for (y, row) in out.chunks_exact_mut(sw.max(1)).take(sh).enumerate() {
            // Vertical sums first: contiguous rows, so the additions vectorise.
            self.columns.fill(0);
            for src in px[y * F * w..].chunks_exact(w).take(F) {
                for (c, &p) in self.columns.iter_mut().zip(src) {
                    *c += u16::from(p);
                }
            }
            for (o, block) in row.iter_mut().zip(self.columns.chunks_exact(F)) {
                let sum: u16 = block.iter().sum();
                // Rounded to nearest: the mean of a block is a gray level again.
                *o = ((sum + area / 2) / area) as u8;
            }
        }
    }
}

/// The full-resolution pixel-centre coordinate of shrunk pixel-centre coordinate `u`.
pub(crate) fn to_full(u: f64, factor: usize) -> f64 {
    factor as f64 * u + 0.5 * (factor as f64 - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_pixel_is_its_blocks_rounded_mean() {
        let image = GrayImage::from_fn(11, 7, |x, y| ((x * 37 + y * 91) % 256) as u8);
        let (mut d, mut baseline) = (Decimator::default(), Decimator::default());
        for factor in 2..=MAX_FACTOR {
            d.shrink(&image, factor);
            // The run-time choice of instruction set and the baseline copy agree.
            baseline.shrink_any(&image, factor);
            assert_eq!(d.image, baseline.image, "{factor}");
            let (sw, sh) = (11 / factor, 7 / factor);
            assert_eq!((d.image.width(), d.image.height()), (sw, sh));
            for v in 0..sh {
                for u in 0..sw {
                    let mut sum = 0.0;
                    for y in v * factor..(v + 1) * factor {
                        for x in u * factor..(u + 1) * factor {
                            sum += f64::from(image.get(x, y).unwrap());
                        }
                    }
                    let mean = (sum / (factor * factor) as f64 + 0.5).floor();
                    assert_eq!(f64::from(d.image.get(u, v).unwrap()), mean, "{factor}");
                }
            }
        }
    }

    #[test]
    fn a_shrunk_pixel_centre_is_its_blocks_centre() {
        // Block 3 of factor 2 is full pixels 6 and 7: centre 6.5.
        assert_eq!(to_full(3.0, 2), 6.5);
        assert_eq!(to_full(0.0, 4), 1.5);
        assert_eq!(to_full(5.0, 1), 5.0);
    }
}
