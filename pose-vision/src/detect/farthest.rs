//! The border point farthest from a point or from a line: the scans that Douglas–Peucker
//! (module `quad`) repeats over every candidate border, four points at a time with AVX2.
//!
//! A border of `n` pixels is scanned about six times, and the gates of module `quad` took
//! ≈ 0.2 ms of the default detector's 1.0 ms on the bench frame, most of it in these scans.
//! A scalar scan's running maximum is a chain of dependent compares; the AVX2 copy keeps
//! eight running maxima (two registers of four lanes) and reduces them at the end, which pays
//! on the long borders (a 400-pixel square's gates 4.1 → 1.2 µs) but not on the few dozen
//! pixels of a marker's cells, which keep the scalar loop.
//!
//! Every measure is an exact integer in `f64` as in `i64`: a border's coordinates are below
//! 2²⁶ (an image holds at most [`MAX_PIXELS`](crate::image::MAX_PIXELS) = 2²⁶ pixels), so
//! squared distances and cross products stay below 2⁵³. The AVX2 copy therefore returns the
//! point the scalar one does, ties included — which point wins a tie decides the
//! approximation's vertices, and with them the candidates.

use std::ops::Range;

/// What a scan measures from each point `r`, relative to the scan's origin `p`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Measure {
    /// The squared distance to `p`: `rx² + ry²`.
    Distance,
    /// `|dx·ry − dy·rx|`: the distance to the line through `p` along `(dx, dy)`, times the
    /// direction's length.
    Line {
        /// The line's direction, x.
        dx: i32,
        /// The line's direction, y.
        dy: i32,
    },
}

/// The farthest point of `points[range]` from `origin` by `measure`, as its index in `points`
/// and its measure, the first of equally far points (a running maximum replaced only by a
/// larger value, as OpenCV's scans are); `None` for an empty range. Inlined, so that a short scan is the plain loop
/// its call site would have written.
#[inline(always)]
pub(super) fn farthest(
    points: &[[i32; 2]],
    range: Range<usize>,
    origin: [i32; 2],
    measure: Measure,
) -> Option<(usize, i64)> {
    #[cfg(target_arch = "x86_64")]
    if range.len() >= VECTOR_SCAN
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        let whole = range.start..range.start + range.len() / 8 * 8;
        // SAFETY: the CPU has AVX2 and FMA (checked just above), and `whole` is inside
        // `points` and a multiple of eight long.
        let vector = unsafe {
            match measure {
                Measure::Distance => farthest_avx2::<false>(points, whole.clone(), origin, 0, 0),
                Measure::Line { dx, dy } => {
                    farthest_avx2::<true>(points, whole.clone(), origin, dx, dy)
                }
            }
        };
        let tail = farthest_scalar(points, whole.end..range.end, origin, measure);
        return later(vector, tail);
    }
    farthest_scalar(points, range, origin, measure)
}

/// The shortest scan worth the AVX2 copy: below it, its set-up and final reduction of eight
/// slots cost more than the scalar loop it saves (most of a frame's borders are the few dozen
/// pixels of a marker's cells).
const VECTOR_SCAN: usize = 64;

/// The point of two scans' results, `earlier` from points before `after`'s, that one scan of
/// both would have returned.
#[inline(always)]
pub(super) fn later(
    earlier: Option<(usize, i64)>,
    after: Option<(usize, i64)>,
) -> Option<(usize, i64)> {
    match (earlier, after) {
        (Some(e), Some(a)) => Some(if a.1 > e.1 { a } else { e }),
        (e, a) => e.or(a),
    }
}

/// [`farthest`] one point at a time (the reference, the short scans and the AVX2 copy's
/// tails), one loop per measure.
#[inline(always)]
fn farthest_scalar(
    points: &[[i32; 2]],
    range: Range<usize>,
    origin: [i32; 2],
    measure: Measure,
) -> Option<(usize, i64)> {
    match measure {
        Measure::Distance => scan(points, range, origin, |rx, ry| rx * rx + ry * ry),
        Measure::Line { dx, dy } => {
            let (dx, dy) = (i64::from(dx), i64::from(dy));
            scan(points, range, origin, |rx, ry| (dx * ry - dy * rx).abs())
        }
    }
}

/// The first maximum of `measure(rx, ry)` over `points[range]`.
#[inline(always)]
fn scan(
    points: &[[i32; 2]],
    range: Range<usize>,
    origin: [i32; 2],
    measure: impl Fn(i64, i64) -> i64,
) -> Option<(usize, i64)> {
    let at = |i: usize| {
        let p = points[i];
        measure(i64::from(p[0] - origin[0]), i64::from(p[1] - origin[1]))
    };
    let mut range = range;
    let start = range.next()?;
    let mut best = (start, at(start));
    for i in range {
        let m = at(i);
        if m > best.1 {
            best = (i, m);
        }
    }
    Some(best)
}

/// [`farthest`] eight points a step, in two registers of four running maxima each; `range` is
/// inside `points`, a multiple of eight long and not empty.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn farthest_avx2<const LINE: bool>(
    points: &[[i32; 2]],
    range: Range<usize>,
    origin: [i32; 2],
    dx: i32,
    dy: i32,
) -> Option<(usize, i64)> {
    use std::arch::x86_64::*;
    debug_assert!(range.end <= points.len() && range.len().is_multiple_of(8) && !range.is_empty());
    let (ox, oy) = (
        _mm256_set1_pd(f64::from(origin[0])),
        _mm256_set1_pd(f64::from(origin[1])),
    );
    let (dx, dy) = (_mm256_set1_pd(f64::from(dx)), _mm256_set1_pd(f64::from(dy)));
    let sign = _mm256_set1_pd(-0.0);
    // A point's x and y from the four interleaved (x, y) pairs of a 256-bit load.
    let split = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let measures = |at: usize| {
        // SAFETY: `at + 4 ≤ range.end ≤ points.len()`, and four `[i32; 2]` are 32 bytes.
        let pairs = unsafe { _mm256_loadu_si256(points.as_ptr().add(at).cast()) };
        let xy = _mm256_permutevar8x32_epi32(pairs, split);
        let rx = _mm256_sub_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(xy)), ox);
        let ry = _mm256_sub_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(xy, 1)), oy);
        if LINE {
            // |dx·ry − dy·rx|, each product exact and the difference rounded once (exact).
            let cross = _mm256_fmsub_pd(dx, ry, _mm256_mul_pd(dy, rx));
            _mm256_andnot_pd(sign, cross)
        } else {
            _mm256_fmadd_pd(rx, rx, _mm256_mul_pd(ry, ry))
        }
    };
    let update = |best: &mut __m256d, index: &mut __m256d, m: __m256d, at: __m256d| {
        let wins = _mm256_cmp_pd::<_CMP_GT_OQ>(m, *best);
        *best = _mm256_blendv_pd(*best, m, wins);
        *index = _mm256_blendv_pd(*index, at, wins);
    };
    // Every measure is ≥ 0, so the first point of each lane replaces −1.
    let (mut best_a, mut best_b) = (_mm256_set1_pd(-1.0), _mm256_set1_pd(-1.0));
    let (mut index_a, mut index_b) = (_mm256_set1_pd(-1.0), _mm256_set1_pd(-1.0));
    let start = range.start as f64;
    let mut at_a = _mm256_setr_pd(start, start + 1.0, start + 2.0, start + 3.0);
    let mut at_b = _mm256_add_pd(at_a, _mm256_set1_pd(4.0));
    let eight = _mm256_set1_pd(8.0);
    for at in range.step_by(8) {
        update(&mut best_a, &mut index_a, measures(at), at_a);
        update(&mut best_b, &mut index_b, measures(at + 4), at_b);
        at_a = _mm256_add_pd(at_a, eight);
        at_b = _mm256_add_pd(at_b, eight);
    }
    let (mut values, mut indices) = ([0.0f64; 8], [0.0f64; 8]);
    // SAFETY: each store writes four f64 into an eight-long array at 0 or 4.
    unsafe {
        _mm256_storeu_pd(values.as_mut_ptr(), best_a);
        _mm256_storeu_pd(values.as_mut_ptr().add(4), best_b);
        _mm256_storeu_pd(indices.as_mut_ptr(), index_a);
        _mm256_storeu_pd(indices.as_mut_ptr().add(4), index_b);
    }
    // Each slot holds the first maximum of its own points; of the slots at the overall
    // maximum, the lowest index is the scan's.
    let top = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let at_top = indices
        .iter()
        .zip(&values)
        .filter(|&(_, &v)| v == top)
        .map(|(&i, _)| i as usize);
    let index = at_top.min()?;
    Some((index, top as i64))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 copy returns the scalar scan's point and measure, ties included, on random
    /// borders whose coordinates repeat a lot (small ranges) or not (large ones), over ranges
    /// of every length and offset.
    #[test]
    fn the_vector_scan_returns_the_scalar_scans_point() {
        let mut state = 99u64;
        let mut next = |m: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 33) % m) as i32
        };
        for case in 0..400 {
            let spread = [3, 9, 700, 1 << 25][case % 4];
            let n = 1 + next(300) as usize;
            let points: Vec<[i32; 2]> = (0..n)
                .map(|_| [next(spread as u64), next(spread as u64)])
                .collect();
            let origin = points[next(n as u64) as usize];
            let measure = if case % 3 == 0 {
                Measure::Distance
            } else {
                let q = points[next(n as u64) as usize];
                Measure::Line {
                    dx: q[0] - origin[0],
                    dy: q[1] - origin[1],
                }
            };
            let start = next(n as u64) as usize;
            let end = start + next((n - start) as u64 + 1) as usize;
            let expected = farthest_scalar(&points, start..end, origin, measure);
            let got = farthest(&points, start..end, origin, measure);
            assert_eq!(got, expected, "case {case}: {start}..{end} {measure:?}");
        }
    }

    #[test]
    fn ties_go_to_the_first_point() {
        // Eighty points at distance² 25 from the origin, one nearer: long enough for AVX2.
        let mut points = vec![[3, 4]; 80];
        points[5] = [1, 1];
        let first = |range| farthest(&points, range, [0, 0], Measure::Distance);
        assert_eq!(first(0..80), Some((0, 25)));
        assert_eq!(first(5..80), Some((6, 25)));
        // The line y = x through the origin: [3, 4] is |1·4 − 1·3| = 1 from it.
        let line = Measure::Line { dx: 1, dy: 1 };
        assert_eq!(farthest(&points, 2..16, [0, 0], line), Some((2, 1)));
        assert_eq!(farthest(&points, 3..3, [0, 0], line), None);
    }
}
