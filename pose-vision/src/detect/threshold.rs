//! OpenCV's adaptive mean threshold (`ADAPTIVE_THRESH_MEAN_C`, `THRESH_BINARY_INV`,
//! replicated borders, the mean rounded) at up to [`MAX_WINDOWS`] window sizes in one pass
//! over the frame, each window's result one bit of the output image.
//!
//! A box sum is separable, and both halves are computed so that everything a row needs stays
//! in the first-level cache (an integral image of the frame does not: reading it was half the
//! threshold's time):
//! - horizontally, each source row (extended by replicated pixels) gets its sums of 1, 2, 4, …
//!   consecutive pixels by doubling, once for all windows; a window's horizontal sum is the few
//!   of those its width is made of in binary. They fit `u16` (255 pixels × 255 = 65 025), so
//!   the additions go sixteen lanes at a time (AVX2).
//! - vertically, each window keeps running sums of its rows' horizontal sums (`u16` up to
//!   [`NARROW_WINDOW`] pixels, `u32` above), adding the row entering the window and
//!   subtracting the one leaving it, which a ring of the window's last rows remembers.
//!
//! The threshold is computed in a [`Region`] of the image — the whole image, or a crop of the
//! decimated mode's second look — from the image's own rows and columns around it (replicated
//! only beyond the image's edges), so a region's bits are the whole image's there, bit for bit,
//! and a crop costs its own rows and the largest window's radius, not a copy and its padding.
//!
//! All sums are exact integers, so every instruction set gives the same image; the AVX-512 BW
//! or AVX2 copy is chosen at run time, the baseline one otherwise.

use std::ops::{Add, Sub};

use super::region::Region;
use crate::image::GrayImage;

/// Windows thresholded in one pass: their results are bits 0 to 3 of each output byte, and the
/// border follower keeps its marks in bits 4 to 7.
pub(crate) const MAX_WINDOWS: usize = 4;

/// A copy of [`Thresholder::threshold_rows`] compiled with one more instruction set enabled
/// (all sums are integers, so every copy gives the same image).
macro_rules! compiled_for {
    ($(#[$doc:meta])* $name:ident, $feature:literal) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        fn $name(
            &mut self,
            image: &GrayImage,
            zone: &Region,
            windows: &[usize],
            idelta: i32,
            out: &mut [u8],
        ) {
            self.threshold_rows(image, zone, windows, idelta, out);
        }
    };
}

/// The per-row buffers of the threshold, reused from one frame to the next.
#[derive(Debug, Default)]
pub(crate) struct Thresholder {
    /// Level `k`: sums of `2^k` consecutive pixels of the current source row's part under the
    /// zone, extended by the largest window's radius each side (the row's own pixels, replicated
    /// beyond the image's edges).
    levels: Vec<Vec<u16>>,
    /// One window's horizontal sums of the current source row.
    row_sums: Vec<u16>,
    /// Per window: its last `window` rows of horizontal sums, source row `i` at slot
    /// `i mod window` — the slot of the row leaving the window when row `i` enters it.
    rings: Vec<Vec<u16>>,
    /// Per window up to [`NARROW_WINDOW`] pixels: the sums of its ring's rows, one per column.
    narrow_columns: Vec<Vec<u16>>,
    /// Per wider window: the same in `u32`.
    wide_columns: Vec<Vec<u32>>,
}

/// The widest window whose vertical sums are kept in `u16`, twice the lanes of `u32`: its
/// whole sum (225 × 255 = 57 375) plus an entering row (15 × 255) stays below 2¹⁶.
const NARROW_WINDOW: usize = 15;

impl Thresholder {
    /// Thresholds the `zone` of `image` (inside it) with each odd `windows[k]` (at most
    /// [`MAX_WINDOWS`] of them, each ≤ 255) and OpenCV's integer constant `idelta` into bit `k`
    /// of `out`, a `(w + 2) × (h + 2)` image of the zone's `w × h` pixels whose zero frame is
    /// kept: bit `k` is 1 where the pixel is dark for window `k`'s neighbourhood in the whole
    /// image. Every other bit of `out` is cleared.
    pub(crate) fn threshold(
        &mut self,
        image: &GrayImage,
        zone: &Region,
        windows: &[usize],
        idelta: i32,
        out: &mut [u8],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the CPU has AVX-512 BW (checked just above).
            return unsafe { self.threshold_avx512(image, zone, windows, idelta, out) };
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.threshold_avx2(image, zone, windows, idelta, out) };
        }
        self.threshold_rows(image, zone, windows, idelta, out);
    }

    compiled_for!(
        /// [`threshold_rows`](Self::threshold_rows) compiled for AVX-512 BW: twice AVX2's
        /// lanes.
        threshold_avx512,
        "avx512bw"
    );

    compiled_for!(
        /// [`threshold_rows`](Self::threshold_rows) compiled for AVX2.
        threshold_avx2,
        "avx2"
    );

    /// The body of [`threshold`](Self::threshold), inlined into each instruction set's copy.
    #[inline(always)]
    fn threshold_rows(
        &mut self,
        image: &GrayImage,
        zone: &Region,
        windows: &[usize],
        idelta: i32,
        out: &mut [u8],
    ) {
        debug_assert!(windows.len() <= MAX_WINDOWS);
        debug_assert!(windows.iter().all(|&s| s % 2 == 1 && s <= 255));
        debug_assert!(zone.x0 <= zone.x1 && zone.x1 <= image.width());
        debug_assert!(zone.y0 <= zone.y1 && zone.y1 <= image.height());
        let (iw, ih) = (image.width(), image.height());
        let (w, h) = (zone.width(), zone.height());
        out.fill(0);
        let Some(&largest) = windows.iter().max() else {
            return;
        };
        if w == 0 || h == 0 {
            return;
        }
        let pad = largest / 2;
        let top = largest.ilog2() as usize;
        let ow = w + 2;
        self.levels.resize_with(top + 1, Vec::new);
        for (k, level) in self.levels.iter_mut().enumerate() {
            level.resize(w + 2 * pad + 1 - (1 << k), 0);
        }
        self.row_sums.resize(w, 0);
        self.rings.resize_with(windows.len(), Vec::new);
        self.narrow_columns.resize_with(windows.len(), Vec::new);
        self.wide_columns.resize_with(windows.len(), Vec::new);
        for (k, &window) in windows.iter().enumerate() {
            // Rows before the first count as zero, so the first `window` steps fill the ring.
            self.rings[k].clear();
            self.rings[k].resize(window * w, 0);
            let narrow = window <= NARROW_WINDOW;
            self.narrow_columns[k].clear();
            self.narrow_columns[k].resize(if narrow { w } else { 0 }, 0);
            self.wide_columns[k].clear();
            self.wide_columns[k].resize(if narrow { 0 } else { w }, 0);
        }
        let px = image.pixels();
        let clamp_row = |i: isize| (zone.y0 as isize + i).clamp(0, ih as isize - 1) as usize;
        // Source row `i` (of the zone) enters window k's sums for output row `i − r_k`; rows
        // beyond the image are its edge rows, replicated.
        for i in -(pad as isize)..(h + pad) as isize {
            let src = &px[clamp_row(i) * iw..][..iw];
            build_levels(&mut self.levels, src, zone.x0, pad);
            for (k, &window) in windows.iter().enumerate() {
                let r = window / 2;
                if i < -(r as isize) || i >= (h + r) as isize {
                    continue;
                }
                horizontal_sums(&self.levels, window, pad - r, &mut self.row_sums);
                let slot = i.rem_euclid(window as isize) as usize;
                let ring = &mut self.rings[k][slot * w..][..w];
                let narrow = window <= NARROW_WINDOW;
                if narrow {
                    enter_row(&mut self.narrow_columns[k], ring, &self.row_sums);
                } else {
                    enter_row(&mut self.wide_columns[k], ring, &self.row_sums);
                }
                let y = i - r as isize;
                if y >= 0 {
                    let y = y as usize;
                    let area = (window * window) as i32;
                    let dst = &mut out[(y + 1) * ow + 1..][..w];
                    let src = &px[(zone.y0 + y) * iw + zone.x0..][..w];
                    let bit = 1u8 << k;
                    if narrow {
                        let sums = &self.narrow_columns[k];
                        mark_dark_narrow(sums, src, area, idelta, bit, dst);
                    } else {
                        mark_dark(&self.wide_columns[k], src, area, idelta, bit, dst);
                    }
                }
            }
        }
    }
}

/// `levels[k][j]`: the sum of `2^k` consecutive pixels of the image row `src` from column
/// `x0 − pad + j`, each column beyond the row's ends its end pixel; level 0 is as long as the
/// zone's width and `2·pad`.
#[inline(always)]
fn build_levels(levels: &mut [Vec<u16>], src: &[u8], x0: usize, pad: usize) {
    let Some((first, higher)) = levels.split_first_mut() else {
        return;
    };
    // Columns `x0 − pad …` split into those left of the row, in it, and right of it.
    let start = x0.saturating_sub(pad);
    let end = (x0 + first.len() - pad).min(src.len());
    let (left, rest) = first.split_at_mut(pad - (x0 - start));
    let (middle, right) = rest.split_at_mut(end - start);
    left.fill(u16::from(src[0]));
    for (e, &p) in middle.iter_mut().zip(&src[start..end]) {
        *e = u16::from(p);
    }
    right.fill(u16::from(src[src.len() - 1]));
    let mut below: &[u16] = first;
    for (k, level) in higher.iter_mut().enumerate() {
        let half = 1 << k;
        for (j, e) in level.iter_mut().enumerate() {
            *e = below[j] + below[j + half];
        }
        below = level;
    }
}

/// The sums of `window` consecutive extended pixels from `start + x`, for each column `x` of
/// `out`: the levels of `window`'s binary digits, one after the other.
#[inline(always)]
fn horizontal_sums(levels: &[Vec<u16>], window: usize, start: usize, out: &mut [u16]) {
    let (mut offset, len) = (start, out.len());
    let mut parts = (0..levels.len())
        .rev()
        .filter(|&k| window & (1 << k) != 0)
        .map(|k| {
            let part = &levels[k][offset..][..len];
            offset += 1 << k;
            part
        });
    // The first two parts added straight into `out` (copying the first one over was a pass
    // of its own per window).
    match (parts.next(), parts.next()) {
        (Some(first), Some(second)) => {
            for ((o, &a), &b) in out.iter_mut().zip(first).zip(second) {
                *o = a + b;
            }
        }
        (Some(only), None) => out.copy_from_slice(only),
        _ => return,
    }
    for part in parts {
        for (o, &p) in out.iter_mut().zip(part) {
            *o += p;
        }
    }
}

/// Row `sums` enters the window's column sums in place of the ring slot's row, which leaves.
#[inline(always)]
fn enter_row<C>(columns: &mut [C], slot: &mut [u16], sums: &[u16])
where
    C: Copy + From<u16> + Add<Output = C> + Sub<Output = C>,
{
    for ((c, old), &new) in columns.iter_mut().zip(slot.iter_mut()).zip(sums) {
        *c = *c + C::from(new) - C::from(*old);
        *old = new;
    }
}

/// Sets `bit` of `dst[x]` where `src[x]` is dark for its window of sum `sums[x]` and `area`
/// pixels: OpenCV's `round(sum / area) ≥ src + idelta`. The area is odd, so the mean is never
/// a half-integer and the test is the exact integer `sum ≥ area·(src + idelta) − (area − 1)/2`.
#[inline(always)]
fn mark_dark(sums: &[u32], src: &[u8], area: i32, idelta: i32, bit: u8, dst: &mut [u8]) {
    let offset = area * idelta - (area - 1) / 2;
    for ((d, &s), &p) in dst.iter_mut().zip(sums).zip(src) {
        // Sums ≤ 255³ and thresholds within ±2·255³: both fit i32.
        let dark = s as i32 >= area * i32::from(p) + offset;
        *d |= if dark { bit } else { 0 };
    }
}

/// [`mark_dark`] for a window up to [`NARROW_WINDOW`] pixels, in `u16`: `area·src` fits, and
/// the threshold is clamped to `0..=65 535` — a sum is at most 57 375, so a threshold clamped
/// down from above still refuses every pixel and one clamped up from below still takes it.
#[inline(always)]
fn mark_dark_narrow(sums: &[u16], src: &[u8], area: i32, idelta: i32, bit: u8, dst: &mut [u8]) {
    let offset = area * idelta - (area - 1) / 2;
    let raise = offset.clamp(0, i32::from(u16::MAX)) as u16;
    let lower = (-offset).clamp(0, i32::from(u16::MAX)) as u16;
    let area = area as u16;
    for ((d, &s), &p) in dst.iter_mut().zip(sums).zip(src) {
        let threshold = (area * u16::from(p))
            .saturating_add(raise)
            .saturating_sub(lower);
        *d |= if s >= threshold { bit } else { 0 };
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

    /// Each window's bit of `out`, as a 0/1 image.
    fn layer(out: &[u8], k: usize) -> Vec<u8> {
        out.iter().map(|&b| (b >> k) & 1).collect()
    }

    /// Both copies of the threshold (the run-time choice and the baseline body) against
    /// [`naive`], on random images with windows wider and narrower than the image.
    #[test]
    fn matches_the_direct_rule_with_replicated_borders() {
        let mut state = 12345u32;
        for (w, h) in [(17, 9), (1, 5), (40, 3)] {
            let image = GrayImage::from_fn(w, h, |_, _| {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                (state >> 24) as u8
            });
            let mut t = Thresholder::default();
            let sets: [&[usize]; 3] = [&[3, 13, 23], &[5, 15, 17], &[255, 3, 31, 7]];
            for windows in sets {
                for idelta in [7, 0, -3, 255] {
                    let size = (w + 2) * (h + 2);
                    let (mut fast, mut baseline) = (vec![0xFF; size], vec![0xFF; size]);
                    let whole = Region::whole(w, h);
                    t.threshold(&image, &whole, windows, idelta, &mut fast);
                    t.threshold_rows(&image, &whole, windows, idelta, &mut baseline);
                    assert_eq!(fast, baseline, "{w} × {h}, windows {windows:?}");
                    for (k, &window) in windows.iter().enumerate() {
                        assert_eq!(
                            layer(&fast, k),
                            naive(&image, window, idelta),
                            "{w} × {h}, window {window}, C {idelta}"
                        );
                    }
                    assert!(fast.iter().all(|&b| b >> windows.len() == 0));
                }
            }
        }
    }

    /// A zone's threshold is the whole image's on the zone, bit for bit (both copies), on
    /// random images and zones: inside, along one or more of the image's edges, the whole
    /// image, one pixel, and narrower or shorter than the windows.
    #[test]
    fn a_zone_gives_the_whole_images_bits_there() {
        let mut state = 2024u32;
        let mut next = |m: usize| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 8) as usize % m
        };
        let mut t = Thresholder::default();
        let sets: [&[usize]; 3] = [&[3, 13, 23], &[5, 15, 17], &[255, 3, 31, 7]];
        for case in 0..300 {
            let (w, h) = (1 + next(60), 1 + next(50));
            let image = GrayImage::from_fn(w, h, |_, _| next(256) as u8);
            let windows = sets[case % 3];
            let idelta = [7, 0, -3][case % 3];
            let mut whole = vec![0u8; (w + 2) * (h + 2)];
            t.threshold(&image, &Region::whole(w, h), windows, idelta, &mut whole);
            // Every fourth zone starts at the image's top-left, every fifth ends at its
            // bottom-right; the others anywhere.
            let (x0, y0) = if case % 4 == 0 {
                (0, 0)
            } else {
                (next(w), next(h))
            };
            let (x1, y1) = if case % 5 == 0 {
                (w, h)
            } else {
                (x0 + 1 + next(w - x0), y0 + 1 + next(h - y0))
            };
            let zone = Region { x0, y0, x1, y1 };
            let (zw, zh) = (zone.width(), zone.height());
            let size = (zw + 2) * (zh + 2);
            let (mut fast, mut baseline) = (vec![0xFF; size], vec![0xFF; size]);
            t.threshold(&image, &zone, windows, idelta, &mut fast);
            t.threshold_rows(&image, &zone, windows, idelta, &mut baseline);
            assert_eq!(fast, baseline, "case {case}");
            for y in 0..zh + 2 {
                for x in 0..zw + 2 {
                    let inside = (1..=zw).contains(&x) && (1..=zh).contains(&y);
                    let expected = if inside {
                        whole[(y0 + y) * (w + 2) + x0 + x]
                    } else {
                        0
                    };
                    assert_eq!(
                        fast[y * (zw + 2) + x],
                        expected,
                        "case {case}: {w} × {h}, zone {zone:?}, ({x}, {y})"
                    );
                }
            }
        }
    }
}
