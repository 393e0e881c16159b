//! Bilinear interpolation of an image: at one point, and along a profile of evenly spaced
//! points (the refinement's intensity profiles across a marker's sides, about a fifth of the
//! decimated detection), four points at a time with AVX2 where the CPU has it.
//!
//! The AVX2 copy computes each point and its value by the same operations in the same order
//! as [`bilinear`], lane by lane (no fused multiply-add), so it gives the same values, bit for
//! bit. It is taken only for a profile whose two ends are inside the image, which puts every
//! point between them inside: each coordinate `base + n·(k·step)` is a monotone function of `k`
//! (rounding is monotone), so it stays between its values at the ends, and the pixel centres
//! with a right and a lower neighbour are a box.

use nalgebra::Vector2;

use crate::image::GrayImage;

/// Bilinear interpolation at `p` (pixel-centre coordinates), `None` outside the pixel centres
/// (and from column or row 2³¹ on).
pub(crate) fn bilinear(image: &GrayImage, p: Vector2<f64>) -> Option<f64> {
    // Below 0 (or NaN) is outside. Inside, truncation is the floor, without the libm call
    // `floor` costs on baseline x86-64, and below 2³¹ it fits `u32`, whose conversions to and
    // from `f64` are single instructions (`usize`'s take about a dozen each way).
    const LIMIT: f64 = 2_147_483_648.0;
    if !(p.x >= 0.0 && p.y >= 0.0 && p.x < LIMIT && p.y < LIMIT) {
        return None;
    }
    let (x, y) = (p.x as u32, p.y as u32);
    let (fx, fy) = (p.x - f64::from(x), p.y - f64::from(y));
    let (x, y, w) = (x as usize, y as usize, image.width());
    if x + 1 >= w || y + 1 >= image.height() {
        return None;
    }
    // The two rows' pixels from (x, y), one slice so that one bounds check covers the four.
    let i = y * w + x;
    let px = image.pixels().get(i..i + w + 2)?;
    let at = |k: usize| f64::from(px[k]);
    let top = at(0) + fx * (at(1) - at(0));
    let bottom = at(w) + fx * (at(w + 1) - at(w));
    Some(top + fy * (bottom - top))
}

/// `out[k]`: [`bilinear`] at `base + n·(k·step)`, for each `k`; `None` when a point is outside
/// the pixel centres (the values before it are then left in `out`).
pub(crate) fn profile(
    image: &GrayImage,
    base: Vector2<f64>,
    n: Vector2<f64>,
    step: f64,
    out: &mut [f64],
) -> Option<()> {
    let at = |k: usize| base + n * (k as f64 * step);
    #[cfg(target_arch = "x86_64")]
    if let Some(last) = out.len().checked_sub(1)
        && gathers_inside(image, at(0))
        && gathers_inside(image, at(last))
        && std::arch::is_x86_feature_detected!("avx2")
    {
        // SAFETY: the CPU has AVX2, and every point's four-byte reads are inside the image
        // (both ends are, checked just above, and the points between them are: module doc).
        unsafe { profile_avx2(image, base, n, step, out) };
        return Some(());
    }
    for (k, v) in out.iter_mut().enumerate() {
        *v = bilinear(image, at(k))?;
    }
    Some(())
}

/// Whether [`bilinear`] reads `p` and the AVX2 copy may read four bytes from each of its two
/// pixels' rows there: `p` inside the pixel centres with a right and lower neighbour, not on
/// the last two rows (so that the three bytes read past each pixel stay in the image), in an
/// image whose pixel indices fit `i32`.
#[cfg(target_arch = "x86_64")]
fn gathers_inside(image: &GrayImage, p: Vector2<f64>) -> bool {
    let (w, h) = (image.width() as f64, image.height() as f64);
    image.pixels().len() <= i32::MAX as usize
        && p.x >= 0.0
        && p.y >= 0.0
        && p.x < w - 1.0
        && p.y < h - 2.0
}

/// [`profile`] four points at a time; every point's pixels must be inside the image with three
/// bytes after each of its two rows' pixels (see [`gathers_inside`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn profile_avx2(
    image: &GrayImage,
    base: Vector2<f64>,
    n: Vector2<f64>,
    step: f64,
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    let w = image.width();
    let px = image.pixels().as_ptr();
    let last = out.len() - 1;
    let (bx, by) = (_mm256_set1_pd(base.x), _mm256_set1_pd(base.y));
    let (nx, ny) = (_mm256_set1_pd(n.x), _mm256_set1_pd(n.y));
    let step = _mm256_set1_pd(step);
    let (width, byte) = (_mm_set1_epi32(w as i32), _mm_set1_epi32(0xFF));
    let mut values = [0.0f64; 4];
    for (chunk, o) in out.chunks_mut(4).enumerate() {
        // Lanes past the end repeat the last point, which is inside.
        let k = |lane: usize| (4 * chunk + lane).min(last) as f64;
        let t = _mm256_mul_pd(_mm256_setr_pd(k(0), k(1), k(2), k(3)), step);
        let x = _mm256_add_pd(bx, _mm256_mul_pd(nx, t));
        let y = _mm256_add_pd(by, _mm256_mul_pd(ny, t));
        // Truncation is the floor (the points are not negative), as `bilinear`'s.
        let (xi, yi) = (_mm256_cvttpd_epi32(x), _mm256_cvttpd_epi32(y));
        let fx = _mm256_sub_pd(x, _mm256_cvtepi32_pd(xi));
        let fy = _mm256_sub_pd(y, _mm256_cvtepi32_pd(yi));
        let i = _mm_add_epi32(_mm_mullo_epi32(yi, width), xi);
        // Four bytes from each pixel and from the one below it: the pixel and its right
        // neighbour are the two low bytes.
        // SAFETY: the caller's bounds (see `gathers_inside`).
        let (top, bottom) = unsafe {
            (
                _mm_i32gather_epi32::<1>(px.cast(), i),
                _mm_i32gather_epi32::<1>(px.add(w).cast(), i),
            )
        };
        let low_byte = |v: __m128i| _mm256_cvtepi32_pd(_mm_and_si128(v, byte));
        let (a, b) = (low_byte(top), low_byte(_mm_srli_epi32::<8>(top)));
        let (c, d) = (low_byte(bottom), low_byte(_mm_srli_epi32::<8>(bottom)));
        let top = _mm256_add_pd(a, _mm256_mul_pd(fx, _mm256_sub_pd(b, a)));
        let bottom = _mm256_add_pd(c, _mm256_mul_pd(fx, _mm256_sub_pd(d, c)));
        let v = _mm256_add_pd(top, _mm256_mul_pd(fy, _mm256_sub_pd(bottom, top)));
        // SAFETY: `values` holds four f64.
        unsafe { _mm256_storeu_pd(values.as_mut_ptr(), v) };
        o.copy_from_slice(&values[..o.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded linear congruential generator: `next(m)` is in `0..m`.
    fn random(seed: u32) -> impl FnMut(u32) -> u32 {
        let mut state = seed;
        move |m| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 8) % m
        }
    }

    /// Against the four weights written out, on random points inside, on and beyond the box of
    /// pixel centres with a right and a lower neighbour: the same value (to rounding), `None`
    /// exactly outside it, and each pixel's own level at its centre.
    #[test]
    fn bilinear_weights_the_four_neighbours_inside_the_pixel_centres() {
        let mut next = random(77);
        let (w, h) = (13, 9);
        let image = GrayImage::from_fn(w, h, |_, _| next(256) as u8);
        let level = |x: usize, y: usize| f64::from(image.get(x, y).unwrap());
        for _ in 0..5000 {
            let p = Vector2::new(
                f64::from(next(1700)) / 100.0 - 2.0,
                f64::from(next(1300)) / 100.0 - 2.0,
            );
            let inside = p.x >= 0.0 && p.y >= 0.0 && p.x < (w - 1) as f64 && p.y < (h - 1) as f64;
            let got = bilinear(&image, p);
            assert_eq!(got.is_some(), inside, "{p:?}");
            if let Some(v) = got {
                let (x, y) = (p.x.floor() as usize, p.y.floor() as usize);
                let (fx, fy) = (p.x - x as f64, p.y - y as f64);
                let expected = (1.0 - fx) * (1.0 - fy) * level(x, y)
                    + fx * (1.0 - fy) * level(x + 1, y)
                    + (1.0 - fx) * fy * level(x, y + 1)
                    + fx * fy * level(x + 1, y + 1);
                assert!((v - expected).abs() < 1e-9, "{p:?}: {v} vs {expected}");
            }
        }
        for (x, y) in [(0, 0), (11, 7), (5, 3)] {
            let centre = Vector2::new(x as f64, y as f64);
            assert_eq!(bilinear(&image, centre), Some(level(x, y)));
        }
        assert_eq!(bilinear(&image, Vector2::new(f64::NAN, 1.0)), None);
        assert_eq!(bilinear(&image, Vector2::new(1e300, 1.0)), None);
    }

    /// The profile (the run-time choice of instruction set) against [`bilinear`] point by
    /// point, bit for bit, on random profiles: inside, reaching out of the image on any side or
    /// onto its last two rows (where the AVX2 copy is not taken), of 1 to 20 points.
    #[test]
    fn a_profile_is_bilinear_at_each_point_bit_for_bit() {
        let mut next = random(31);
        let (w, h) = (23, 17);
        let image = GrayImage::from_fn(w, h, |_, _| next(256) as u8);
        let mut out = [0.0f64; 20];
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..5000 {
            let base = Vector2::new(
                f64::from(next(2700)) / 100.0 - 2.0,
                f64::from(next(2100)) / 100.0 - 2.0,
            );
            let angle = f64::from(next(6284)) / 1000.0;
            let n = Vector2::new(angle.cos(), angle.sin());
            let len = 1 + next(20) as usize;
            let got = profile(&image, base, n, 0.5, &mut out[..len]);
            let expected: Option<Vec<f64>> = (0..len)
                .map(|k| bilinear(&image, base + n * (k as f64 * 0.5)))
                .collect();
            match expected {
                Some(values) => {
                    inside += 1;
                    assert!(got.is_some(), "{base:?} {n:?} {len}");
                    for (k, (a, b)) in out[..len].iter().zip(&values).enumerate() {
                        assert_eq!(a.to_bits(), b.to_bits(), "{base:?} {n:?} point {k}");
                    }
                }
                None => {
                    outside += 1;
                    assert!(got.is_none(), "{base:?} {n:?} {len}");
                }
            }
        }
        assert!(
            inside > 1000 && outside > 1000,
            "{inside} inside, {outside} outside"
        );
    }
}
