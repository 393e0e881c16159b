//! Reading a candidate's cells as OpenCV's `_extractCellPixelRatio` does: the quadrilateral
//! warped to a square of `6 · pixels_per_cell` pixels by nearest-neighbour sampling
//! (`warpPerspective` with `INTER_NEAREST`, black outside the image), refused when nearly
//! uniform, binarised by Otsu's threshold; each cell's fraction of white pixels inside the
//! margin then judged against `validBitIdThreshold` (see [`CellRead`]).
//!
//! The decimated mode's second reading, through refined corners, samples less
//! ([`Sampling::CellCentres`]): each cell's centre, 36 points instead of the whole square.

use nalgebra::Vector2;

use super::bilinear::bilinear;
use crate::aruco::{Bits4x4, CellRead};
use crate::image::GrayImage;

/// Cells along a side of a 4 × 4 marker with its one-cell black border.
pub(crate) const GRID: usize = 6;

/// How the cells are read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reading {
    /// Pixels per cell of the canonical image.
    pub pixels_per_cell: usize,
    /// Pixels ignored on each side of a cell.
    pub margin: usize,
    /// Smallest standard deviation of the canonical image's inner part for Otsu.
    pub min_std_dev: f64,
    /// Most white cells allowed in the black border.
    pub max_border_errors: usize,
    /// OpenCV's `validBitIdThreshold`: a cell whose white fraction is above it is not black,
    /// one whose black fraction is above it is not white.
    pub valid_bit_threshold: f32,
    /// Which points of the quadrilateral are read.
    pub sampling: Sampling,
}

/// Which points of a candidate's quadrilateral its cells are read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sampling {
    /// OpenCV's: the whole quadrilateral warped to a square of `6 · pixels_per_cell` pixels
    /// (the first and last rows and columns on its sides).
    Warp,
    /// Each cell's centre alone (the margin and `pixels_per_cell` are then unused): for
    /// corners known to a fraction of a pixel (refined), the point farthest from the cell's
    /// edges, where a blurred or slanted marker's levels mix, reads as well as the whole cell.
    CellCentres,
}

/// The map from the unit square to a quadrilateral (Heckbert's square-to-quad): corner 0 at
/// (0, 0), 1 at (1, 0), 2 at (1, 1), 3 at (0, 1). `None` for a degenerate quadrilateral.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SquareToQuad {
    m: [f64; 8],
}

impl SquareToQuad {
    pub(crate) fn new(q: &[Vector2<f64>; 4]) -> Option<Self> {
        let (d1, d2) = (q[1] - q[2], q[3] - q[2]);
        let d3 = q[0] - q[1] + q[2] - q[3];
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-12 {
            return None;
        }
        let g = (d3.x * d2.y - d2.x * d3.y) / det;
        let h = (d1.x * d3.y - d3.x * d1.y) / det;
        Some(Self {
            m: [
                q[1].x - q[0].x + g * q[1].x,
                q[3].x - q[0].x + h * q[3].x,
                q[0].x,
                q[1].y - q[0].y + g * q[1].y,
                q[3].y - q[0].y + h * q[3].y,
                q[0].y,
                g,
                h,
            ],
        })
    }

    /// The image point of square point (u, v).
    pub(crate) fn apply(&self, u: f64, v: f64) -> (f64, f64) {
        let m = &self.m;
        // One division: the reciprocal of the projective denominator.
        let r = 1.0 / (m[6] * u + m[7] * v + 1.0);
        (
            (m[0] * u + m[1] * v + m[2]) * r,
            (m[3] * u + m[4] * v + m[5]) * r,
        )
    }
}

/// The inner 4 × 4 cells of the candidate `corners` (clockwise), or `None` when the canonical
/// image is nearly uniform or the border has too many cells that are not black. `canonical` is
/// the caller's buffer.
pub(crate) fn read_bits(
    image: &GrayImage,
    corners: &[Vector2<f64>; 4],
    reading: &Reading,
    canonical: &mut Vec<u8>,
) -> Option<CellRead> {
    let map = SquareToQuad::new(corners)?;
    // The samples as a square image of `cell` pixels a cell, and the pixels of each cell's
    // sides left out of its count.
    let (cell, margin) = match reading.sampling {
        Sampling::Warp => {
            warp_nearest(image, &map, GRID * reading.pixels_per_cell, canonical);
            (reading.pixels_per_cell, reading.margin)
        }
        Sampling::CellCentres => {
            sample_cell_centres(image, &map, canonical);
            (1, 0)
        }
    };
    let side = GRID * cell;
    // OpenCV measures the spread without half a cell at each side, away from warping noise
    // (the cell centres are already away from it). The sums are integers, exact in any order.
    let trim = if reading.sampling == Sampling::Warp {
        cell / 2
    } else {
        0
    };
    let (lo, hi) = (trim, side - trim);
    let (mut sum, mut sum2) = (0u64, 0u64);
    for row in canonical.chunks_exact(side).take(hi).skip(lo) {
        for &p in &row[lo..hi] {
            let p = u64::from(p);
            (sum, sum2) = (sum + p, sum2 + p * p);
        }
    }
    let count = ((hi - lo) * (hi - lo)) as f64;
    let mean = sum as f64 / count;
    if (sum2 as f64 / count - mean * mean).max(0.0).sqrt() < reading.min_std_dev {
        return None;
    }
    let t = otsu(canonical);
    let inner = cell - 2 * margin;
    // In f32, as OpenCV's ratios and threshold, so that a cell on the threshold falls as
    // OpenCV's does.
    let area = (inner * inner) as f32;
    let white_fraction = |row: usize, col: usize| {
        let (y0, x0) = (row * cell + margin, col * cell + margin);
        let n: usize = (y0..y0 + inner)
            .map(|y| {
                canonical[y * side + x0..y * side + x0 + inner]
                    .iter()
                    .filter(|&&p| p > t)
                    .count()
            })
            .sum();
        n as f32 / area
    };
    let threshold = reading.valid_bit_threshold;
    // OpenCV's `_getBorderErrors`: cells of the frame that are not black.
    let mut errors = 0;
    for r in 0..GRID {
        for c in 0..GRID {
            let on_border = r == 0 || c == 0 || r == GRID - 1 || c == GRID - 1;
            if on_border && white_fraction(r, c) > threshold {
                errors += 1;
            }
        }
    }
    if errors > reading.max_border_errors {
        return None;
    }
    let mut fractions = [[0f32; 4]; 4];
    for (r, row) in fractions.iter_mut().enumerate() {
        for (c, f) in row.iter_mut().enumerate() {
            *f = white_fraction(r + 1, c + 1);
        }
    }
    Some(CellRead::new(
        Bits4x4::from_fn(|r, c| (fractions[r][c] - 1.0).abs() <= threshold),
        Bits4x4::from_fn(|r, c| fractions[r][c] <= threshold),
    ))
}

/// The widest canonical image: [`GRID`] cells of at most 64 pixels (the parameters' range).
const MAX_SIDE: usize = GRID * 64;

/// `warpPerspective` with `INTER_NEAREST` and a black constant border: the `side × side`
/// canonical image into `out`, its pixel (i, j) the image's pixel nearest to square point
/// `(i, j) / (side − 1)` through `map`. Points beyond column or row 2³¹ − 1 are outside.
fn warp_nearest(image: &GrayImage, map: &SquareToQuad, side: usize, out: &mut Vec<u8>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { warp_nearest_avx2(image, map, side, out) };
    }
    warp_rows(image, map, side, out);
}

/// [`warp_rows`] compiled for AVX2: four points' maps at a time (the same operations in the
/// same order, so the same pixels), a third of the decimated mode's reading.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn warp_nearest_avx2(image: &GrayImage, map: &SquareToQuad, side: usize, out: &mut Vec<u8>) {
    warp_rows(image, map, side, out);
}

/// The body of [`warp_nearest`], inlined into each instruction set's copy.
#[inline(always)]
fn warp_rows(image: &GrayImage, map: &SquareToQuad, side: usize, out: &mut Vec<u8>) {
    debug_assert!((2..=MAX_SIDE).contains(&side));
    let w = image.width();
    let (wf, hf) = (w as f64, image.height() as f64);
    let (wf, hf) = (wf.min(f64::from(i32::MAX)), hf.min(f64::from(i32::MAX)));
    let px = image.pixels();
    let scale = 1.0 / (side - 1) as f64;
    out.clear();
    out.resize(side * side, 0);
    // A row's nearest pixels first, without a branch, so that the maps vectorise; −1 marks a
    // point outside the image. Then the pixels themselves, one by one.
    let (mut columns, mut rows) = ([0i32; MAX_SIDE], [0i32; MAX_SIDE]);
    for (j, row) in out.chunks_exact_mut(side).enumerate() {
        let v = j as f64 * scale;
        for i in 0..side.min(MAX_SIDE) {
            // From `u32`, whose conversion vectorises (`usize`'s does not): the same value.
            let (x, y) = map.apply(f64::from(i as u32) * scale, v);
            // Nearest pixel: after `+ 0.5`, pixel k covers [k, k + 1), and truncation rounds
            // every inside value without the libm call `round` costs on baseline x86-64.
            let (x, y) = (x + 0.5, y + 0.5);
            let inside = (x >= 0.0) & (y >= 0.0) & (x < wf) & (y < hf);
            // Clamped to the image's last column and row (an inside point's truncation
            // unchanged, NaN to 0), so that the truncation needs no saturation, which does not
            // vectorise.
            let (x, y) = (x.max(0.0).min(wf - 1.0), y.max(0.0).min(hf - 1.0));
            // SAFETY: `x` and `y` are finite and within −1..=i32::MAX (clamped just above).
            let (x, y) = unsafe { (x.to_int_unchecked::<i32>(), y.to_int_unchecked::<i32>()) };
            columns[i] = if inside { x } else { -1 };
            rows[i] = y;
        }
        for ((o, &x), &y) in row.iter_mut().zip(&columns).zip(&rows) {
            if x >= 0 {
                *o = px[y as usize * w + x as usize];
            }
        }
    }
}

/// [`Sampling::CellCentres`]: the 6 × 6 image into `out` of each cell's centre through `map`,
/// interpolated bilinearly (a narrow cell of a slanted marker is then read at its centre, not
/// at the nearest pixel's, up to half a pixel off), black outside the image.
fn sample_cell_centres(image: &GrayImage, map: &SquareToQuad, out: &mut Vec<u8>) {
    out.clear();
    for j in 0..GRID {
        for i in 0..GRID {
            let at = |k: usize| (k as f64 + 0.5) / GRID as f64;
            let (x, y) = map.apply(at(i), at(j));
            let level = bilinear(image, Vector2::new(x, y)).unwrap_or(0.0);
            // Levels are within 0..=255, so the cast only rounds.
            out.push((level + 0.5) as u8);
        }
    }
}

/// Otsu's threshold of `pixels`: the level `t` maximising the between-class variance of
/// `≤ t` and `> t`, the first of equal ones.
///
/// Only the levels some pixel has are tried (the classes at the levels between two of them are
/// those of the lower one), and each by exact integers: with `n₁` pixels and sum `s₁` at or
/// below `t` out of `n` and `s`, the variance is `(n·s₁ − n₁·s)² / (n² · n₁ · (n − n₁))`, so two
/// levels compare by cross-multiplying in `u128`. OpenCV's floating-point loop over all 256
/// levels (a division chain) agrees except where rounding splits a near-tie.
pub(crate) fn otsu(pixels: &[u8]) -> u8 {
    let mut hist = [0u32; 256];
    for &p in pixels {
        hist[p as usize] += 1;
    }
    let n = pixels.len() as u128;
    let s: u128 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as u128 * u128::from(c))
        .sum();
    // The best level's numerator (n·s₁ − n₁·s)² and denominator n₁·(n − n₁); 0/1 refuses
    // nothing, as OpenCV starts from a variance of 0 and needs a larger one.
    let (mut best_num, mut best_den, mut best_t) = (0u128, 1u128, 0u8);
    let (mut n1, mut s1) = (0u128, 0u128);
    for (i, &c) in hist.iter().enumerate() {
        if c == 0 {
            continue;
        }
        n1 += u128::from(c);
        s1 += i as u128 * u128::from(c);
        if n1 == n {
            break;
        }
        let num = (n * s1).abs_diff(n1 * s).pow(2);
        let den = n1 * (n - n1);
        if num * best_den > best_num * den {
            (best_num, best_den, best_t) = (num, den, i as u8);
        }
    }
    best_t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both copies of the warp (the run-time choice and the baseline body) against each
    /// point's nearest pixel found directly (`floor`, the image's bounds), on random quads
    /// reaching out of the image, at several canonical sizes.
    #[test]
    fn the_warp_takes_each_points_nearest_pixel_black_outside() {
        let mut state = 4242u32;
        let mut next = |m: u32| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 8) % m
        };
        let (w, h) = (37, 29);
        let image = GrayImage::from_fn(w, h, |_, _| 1 + next(255) as u8);
        let (mut fast, mut baseline) = (Vec::new(), Vec::new());
        for case in 0..200 {
            let corner = |next: &mut dyn FnMut(u32) -> u32| {
                Vector2::new(
                    f64::from(next(5700)) / 100.0 - 10.0,
                    f64::from(next(4900)) / 100.0 - 10.0,
                )
            };
            let q = [0; 4].map(|_| corner(&mut next));
            let Some(map) = SquareToQuad::new(&q) else {
                continue;
            };
            let side = [2, 24, 25, MAX_SIDE][case % 4];
            warp_nearest(&image, &map, side, &mut fast);
            warp_rows(&image, &map, side, &mut baseline);
            assert_eq!(fast, baseline, "case {case}");
            let scale = 1.0 / (side - 1) as f64;
            for j in 0..side {
                for i in 0..side {
                    let (x, y) = map.apply(i as f64 * scale, j as f64 * scale);
                    let (x, y) = ((x + 0.5).floor(), (y + 0.5).floor());
                    let inside = x >= 0.0 && y >= 0.0 && x < w as f64 && y < h as f64;
                    let expected = if inside {
                        image.get(x as usize, y as usize).unwrap()
                    } else {
                        0
                    };
                    assert_eq!(fast[j * side + i], expected, "case {case}: ({i}, {j})");
                }
            }
        }
    }

    /// Marker `id` drawn 4 px a cell at (10, 10) with `half` grid cell (row, column) made half
    /// white (its left two pixel columns white, the rest black), and its cells read through
    /// the corners that map the 24 px canonical square onto it pixel for pixel.
    fn read_with_half_cell(id: u32, half: (usize, usize), threshold: f32) -> Option<CellRead> {
        let bits = crate::aruco::DICT_4X4_100.bits(id).unwrap();
        let image = GrayImage::from_fn(44, 44, |x, y| {
            let (Some(u), Some(v)) = (x.checked_sub(10), y.checked_sub(10)) else {
                return 255;
            };
            let (col, row) = (u / 4, v / 4);
            if col >= GRID || row >= GRID {
                255
            } else if (row, col) == half {
                if u % 4 < 2 { 255 } else { 0 }
            } else if (1..5).contains(&row) && (1..5).contains(&col) && bits.get(row - 1, col - 1) {
                255
            } else {
                0
            }
        });
        let corners = [(10.0, 10.0), (33.0, 10.0), (33.0, 33.0), (10.0, 33.0)]
            .map(|(x, y)| Vector2::new(x, y));
        let reading = Reading {
            pixels_per_cell: 4,
            margin: 0,
            min_std_dev: 5.0,
            max_border_errors: 0,
            valid_bit_threshold: threshold,
            sampling: Sampling::Warp,
        };
        read_bits(&image, &corners, &reading, &mut Vec::new())
    }

    /// OpenCV's rule (4.11 and later) with its default 0.49: a cell 8 of 16 pixels white is
    /// neither colour, so no marker matches it exactly, and a border cell so is an error;
    /// at 0.5 the same cell matches either colour and the border cell is not an error.
    #[test]
    fn a_cell_half_white_is_undecided_at_opencvs_threshold() {
        let dictionary = crate::aruco::DICT_4X4_100;
        let whole = read_with_half_cell(7, (9, 9), 0.49).unwrap();
        assert_eq!(whole, CellRead::certain(dictionary.bits(7).unwrap()));
        // Inner cell (1, 1) of the grid, data cell (0, 0).
        let undecided = read_with_half_cell(7, (1, 1), 0.49).unwrap();
        assert!(!undecided.white().get(0, 0));
        assert!(dictionary.identify_cells(undecided, 0.6).is_none());
        let either = read_with_half_cell(7, (1, 1), 0.5).unwrap();
        assert_eq!(dictionary.identify_cells(either, 0.6).unwrap().id, 7);
        // A border cell.
        assert!(read_with_half_cell(7, (0, 2), 0.49).is_none());
        assert!(read_with_half_cell(7, (0, 2), 0.5).is_some());
    }

    /// The between-class variance of splitting `pixels` at `t`, computed directly from the
    /// two classes' means.
    fn between_class_variance(pixels: &[u8], t: u8) -> f64 {
        let (low, high): (Vec<f64>, Vec<f64>) = (
            pixels
                .iter()
                .filter(|&&p| p <= t)
                .map(|&p| f64::from(p))
                .collect(),
            pixels
                .iter()
                .filter(|&&p| p > t)
                .map(|&p| f64::from(p))
                .collect(),
        );
        if low.is_empty() || high.is_empty() {
            return 0.0;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let n = pixels.len() as f64;
        let (q1, q2) = (low.len() as f64 / n, high.len() as f64 / n);
        q1 * q2 * (mean(&low) - mean(&high)).powi(2)
    }

    /// On random two-level-plus-noise images, Otsu's level has the largest between-class
    /// variance of all 256 (to rounding), and no level below it with a pixel has as large.
    #[test]
    fn otsu_maximises_the_between_class_variance() {
        let mut state = 99u32;
        let mut next = |m: u32| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 8) % m
        };
        for case in 0..300 {
            let n = [576, 144, 37, 1][case % 4];
            let (dark, bright, spread) = (next(120), 120 + next(136), 1 + next(60));
            let pixels: Vec<u8> = (0..n)
                .map(|_| {
                    let level = if next(3) == 0 { dark } else { bright };
                    (level + next(spread)).min(255) as u8
                })
                .collect();
            let t = otsu(&pixels);
            let best = (0..=255u8)
                .map(|l| between_class_variance(&pixels, l))
                .fold(0.0, f64::max);
            let ours = between_class_variance(&pixels, t);
            assert!(ours >= best * (1.0 - 1e-12), "case {case}: {ours} < {best}");
            assert!(
                (0..t)
                    .filter(|l| pixels.contains(l))
                    .all(
                        |l| between_class_variance(&pixels, l) < ours * (1.0 - 1e-12)
                            || between_class_variance(&pixels, l) == 0.0
                    ),
                "case {case}: an earlier level as good"
            );
        }
    }
}
