//! OpenCV's `adaptiveThreshold(…, ADAPTIVE_THRESH_MEAN_C, THRESH_BINARY_INV, window, C)` into a
//! binary image, from one integral image shared by every window size.
//!
//! OpenCV's mean is `boxFilter` with `BORDER_REPLICATE`, rounded to `u8`; a pixel is
//! foreground (dark) when `src − mean ≤ −⌊C⌋`. The integral image is built once per frame over
//! the frame extended by replicated pixels, so every window is four look-ups per pixel and no
//! border case. Sums are taken modulo 2³² (wrapping): a window's sum is below 2³² even when the
//! whole frame's is not, so its wrapped differences are exact.

use crate::image::GrayImage;

/// The integral image of one frame and the buffers of its thresholded images.
#[derive(Debug, Default)]
pub(crate) struct Thresholder {
    /// `(W + 1) × (H + 1)` sums of the frame extended by `pad` pixels each side.
    integral: Vec<u32>,
    /// Row prefix sums, one extended row.
    row: Vec<u32>,
    /// Replicated pixels each side.
    pad: usize,
}

impl Thresholder {
    /// Builds the integral image of `image` for windows up to `2·pad + 1` pixels.
    pub(crate) fn prepare(&mut self, image: &GrayImage, pad: usize) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.prepare_avx2(image, pad) };
        }
        self.prepare_rows(image, pad);
    }

    /// [`prepare_rows`](Self::prepare_rows) compiled for AVX2 (the rows' vertical sums eight
    /// at a time; integer sums, so the same image).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn prepare_avx2(&mut self, image: &GrayImage, pad: usize) {
        self.prepare_rows(image, pad);
    }

    /// The body of [`prepare`](Self::prepare), inlined into each instruction set's copy.
    #[inline(always)]
    fn prepare_rows(&mut self, image: &GrayImage, pad: usize) {
        let (w, h) = (image.width(), image.height());
        let (ew, eh) = (w + 2 * pad, h + 2 * pad);
        let stride = ew + 1;
        self.pad = pad;
        // Every row but the first is rewritten whole (its column 0 from row 0's zero and the
        // prefix's leading 0), so only row 0 is cleared, not the whole buffer.
        self.integral.resize(stride * (eh + 1), 0);
        self.integral[..stride].fill(0);
        self.row.clear();
        self.row.resize(stride, 0);
        let px = image.pixels();
        for ey in 0..eh {
            let sy = ey.saturating_sub(pad).min(h - 1);
            let src = &px[sy * w..(sy + 1) * w];
            // Row prefix sums of the replicated left edge, the row, the replicated right edge.
            let mut acc = 0u32;
            let row = &mut self.row[1..];
            let (left, rest) = row.split_at_mut(pad);
            let (middle, right) = rest.split_at_mut(w);
            for slot in left {
                acc = acc.wrapping_add(u32::from(src[0]));
                *slot = acc;
            }
            for (slot, &v) in middle.iter_mut().zip(src) {
                acc = acc.wrapping_add(u32::from(v));
                *slot = acc;
            }
            for slot in right {
                acc = acc.wrapping_add(u32::from(src[w - 1]));
                *slot = acc;
            }
            let (above, below) = self.integral.split_at_mut((ey + 1) * stride);
            let above = &above[ey * stride..];
            for ((out, a), r) in below[..stride].iter_mut().zip(above).zip(&self.row) {
                *out = a.wrapping_add(*r);
            }
        }
    }

    /// Thresholds `image` (the one [`prepare`](Self::prepare)d) with an odd `window` ≤
    /// `2·pad + 1` and OpenCV's integer constant `idelta` into `out`, a `(w + 2) × (h + 2)`
    /// image with a zero frame: 1 where the pixel is dark for its neighbourhood, else 0.
    pub(crate) fn threshold(&self, image: &GrayImage, window: usize, idelta: i32, out: &mut [u8]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.threshold_avx2(image, window, idelta, out) };
        }
        self.threshold_rows(image, window, idelta, out);
    }

    /// [`threshold_rows`](Self::threshold_rows) compiled for AVX2: eight pixels per step
    /// instead of SSE2's four (same instructions' results, so the same image).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn threshold_avx2(&self, image: &GrayImage, window: usize, idelta: i32, out: &mut [u8]) {
        self.threshold_rows(image, window, idelta, out);
    }

    /// The body of [`threshold`](Self::threshold), inlined into each instruction set's copy.
    #[inline(always)]
    fn threshold_rows(&self, image: &GrayImage, window: usize, idelta: i32, out: &mut [u8]) {
        let (w, h) = (image.width(), image.height());
        let stride = w + 2 * self.pad + 1;
        let r = window / 2;
        let inv_area = 1.0 / (window * window) as f32;
        let bias = idelta as f32 - 0.5;
        let (left, right) = (self.pad - r, self.pad + r + 1);
        let ow = w + 2;
        for y in 0..h {
            let top = &self.integral[(y + self.pad - r) * stride..];
            let bottom = &self.integral[(y + self.pad + r + 1) * stride..];
            let (a, b) = (&top[left..left + w], &top[right..right + w]);
            let (c, d) = (&bottom[left..left + w], &bottom[right..right + w]);
            let src = &image.pixels()[y * w..(y + 1) * w];
            let dst = &mut out[(y + 1) * ow + 1..(y + 1) * ow + 1 + w];
            for x in 0..w {
                let sum = d[x]
                    .wrapping_sub(c[x])
                    .wrapping_sub(b[x])
                    .wrapping_add(a[x]);
                // round(sum / area) ≥ src + idelta ⇔ sum / area ≥ src + idelta − ½. The area
                // is odd, so sum / area is never a half-integer: it is at least 1 / (2·area)
                // ≥ 1 / 130 050 away from the boundary, far beyond f32's error (~2·10⁻⁵ at
                // 255), so single precision decides exactly — and vectorises without SSE4's
                // 32-bit multiply.
                let mean = (sum as i32) as f32 * inv_area;
                dst[x] = u8::from(mean >= f32::from(src[x]) + bias);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OpenCV's rule computed directly: replicated borders, rounded mean.
    fn naive(image: &GrayImage, window: usize, idelta: i32) -> Vec<u8> {
        let (w, h) = (image.width() as i64, image.height() as i64);
        let r = (window / 2) as i64;
        let mut out = vec![0u8; ((w + 2) * (h + 2)) as usize];
        for y in 0..h {
            for x in 0..w {
                let mut sum = 0i64;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let sx = (x + dx).clamp(0, w - 1) as usize;
                        let sy = (y + dy).clamp(0, h - 1) as usize;
                        sum += i64::from(image.get(sx, sy).unwrap());
                    }
                }
                let mean = (sum as f64 / (window * window) as f64).round() as i64;
                let src = i64::from(image.get(x as usize, y as usize).unwrap());
                out[((y + 1) * (w + 2) + x + 1) as usize] =
                    u8::from(src - mean <= -i64::from(idelta));
            }
        }
        out
    }

    #[test]
    fn matches_the_direct_rule_with_replicated_borders() {
        let mut state = 12345u32;
        let image = GrayImage::from_fn(17, 9, |_, _| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 24) as u8
        });
        let mut t = Thresholder::default();
        t.prepare(&image, 11);
        for window in [3, 13, 23] {
            for idelta in [7, 0, -3] {
                let mut out = vec![0u8; 19 * 11];
                t.threshold(&image, window, idelta, &mut out);
                assert_eq!(
                    out,
                    naive(&image, window, idelta),
                    "window {window}, C {idelta}"
                );
            }
        }
    }
}
