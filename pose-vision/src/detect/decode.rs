//! Reading a candidate's cells as OpenCV's `_extractBits` does: the quadrilateral warped to a
//! square of `6 · pixels_per_cell` pixels by nearest-neighbour sampling (`warpPerspective`
//! with `INTER_NEAREST`, black outside the image), refused when nearly uniform, binarised by
//! Otsu's threshold, each cell white when more than half its pixels inside the margin are.

use nalgebra::Vector2;

use crate::aruco::Bits4x4;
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

/// The inner 4 × 4 bits of the candidate `corners` (clockwise), or `None` when the canonical
/// image is nearly uniform or the border has too many white cells. `canonical` is the caller's
/// buffer.
pub(crate) fn read_bits(
    image: &GrayImage,
    corners: &[Vector2<f64>; 4],
    reading: &Reading,
    canonical: &mut Vec<u8>,
) -> Option<Bits4x4> {
    let cell = reading.pixels_per_cell;
    let side = GRID * cell;
    let map = SquareToQuad::new(corners)?;
    let (w, h) = (image.width() as f64, image.height() as f64);
    // After `+ 0.5`, pixel k covers [k, k + 1).
    let scale = 1.0 / (side - 1) as f64;
    canonical.clear();
    for j in 0..side {
        for i in 0..side {
            let (x, y) = map.apply(i as f64 * scale, j as f64 * scale);
            // Nearest pixel, black outside the image, as warpPerspective's constant border.
            // `+ 0.5` then truncation rounds every value ≥ −0.5 (the inside ones) without
            // the libm call `round` costs on baseline x86-64.
            let (x, y) = (x + 0.5, y + 0.5);
            let inside = x >= 0.0 && y >= 0.0 && x < w && y < h;
            canonical.push(if inside {
                image.pixels()[y as usize * image.width() + x as usize]
            } else {
                0
            });
        }
    }
    // OpenCV measures the spread without half a cell at each side, away from warping noise.
    let (lo, hi) = (cell / 2, side - cell / 2);
    let (mut sum, mut sum2, mut count) = (0.0, 0.0, 0.0);
    for j in lo..hi {
        for &p in &canonical[j * side + lo..j * side + hi] {
            let p = f64::from(p);
            (sum, sum2, count) = (sum + p, sum2 + p * p, count + 1.0);
        }
    }
    let mean = sum / count;
    if (sum2 / count - mean * mean).max(0.0).sqrt() < reading.min_std_dev {
        return None;
    }
    let t = otsu(canonical);
    let inner = cell - 2 * reading.margin;
    let white = |row: usize, col: usize| {
        let (y0, x0) = (row * cell + reading.margin, col * cell + reading.margin);
        let n: usize = (y0..y0 + inner)
            .map(|y| {
                canonical[y * side + x0..y * side + x0 + inner]
                    .iter()
                    .filter(|&&p| p > t)
                    .count()
            })
            .sum();
        n > inner * inner / 2
    };
    // OpenCV's `_getBorderErrors`: white cells in the frame that should be black.
    let mut errors = 0;
    for r in 0..GRID {
        for c in 0..GRID {
            let on_border = r == 0 || c == 0 || r == GRID - 1 || c == GRID - 1;
            if on_border && white(r, c) {
                errors += 1;
            }
        }
    }
    if errors > reading.max_border_errors {
        return None;
    }
    Some(Bits4x4::from_fn(|r, c| white(r + 1, c + 1)))
}

/// Otsu's threshold of `pixels` as OpenCV computes it: the level `t` maximising the
/// between-class variance of `≤ t` and `> t`.
pub(crate) fn otsu(pixels: &[u8]) -> u8 {
    let mut hist = [0u32; 256];
    for &p in pixels {
        hist[p as usize] += 1;
    }
    let n = pixels.len() as f64;
    let mu: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * f64::from(c))
        .sum::<f64>()
        / n;
    let (mut q1, mut mu1, mut best, mut best_t) = (0.0, 0.0, 0.0, 0u8);
    for (i, &c) in hist.iter().enumerate() {
        let p = f64::from(c) / n;
        let q2 = 1.0 - (q1 + p);
        let next_mu1 = if q1 + p > 0.0 {
            (mu1 * q1 + i as f64 * p) / (q1 + p)
        } else {
            0.0
        };
        q1 += p;
        mu1 = next_mu1;
        if q1 < f64::EPSILON || q2 < f64::EPSILON {
            continue;
        }
        let mu2 = (mu - q1 * mu1) / q2;
        let between = q1 * q2 * (mu1 - mu2) * (mu1 - mu2);
        if between > best {
            (best, best_t) = (between, i as u8);
        }
    }
    best_t
}
