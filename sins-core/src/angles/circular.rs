//! Angles as numbers on the circle: wrapping to (−180°, 180°], unwrapping about a centre,
//! sines and cosines of degrees, and circular means.

/// The whole turns n with `d − 360·n` in (−180, 180].
fn turns(d: f64) -> f64 {
    ((d - 180.0) / 360.0).ceil()
}

/// `degrees` wrapped to (−180, 180]: the value congruent to it modulo 360. Values already in
/// that interval are returned unchanged; NaN and infinities give NaN.
pub fn wrap(degrees: f64) -> f64 {
    if degrees > -180.0 && degrees <= 180.0 {
        return degrees;
    }
    let w = degrees - 360.0 * turns(degrees);
    // One rounding can land a hair outside (or, for huge values, anywhere): fall back on the
    // remainder, which is always within [0, 360].
    let w = if w > -180.0 && w <= 180.0 {
        w
    } else {
        (degrees + 180.0).rem_euclid(360.0) - 180.0
    };
    if w <= -180.0 { w + 360.0 } else { w }
}

/// The wrapped difference `a − b` in (−180, 180]: `angle_difference(179.0, -179.0)` is −2.
pub fn angle_difference(a: f64, b: f64) -> f64 {
    wrap(a - b)
}

/// `x` unwrapped about `centre`: the value congruent to `x` modulo 360 in
/// (centre − 180, centre + 180]. `x` itself when it is already there.
pub fn unwrap_about(x: f64, centre: f64) -> f64 {
    let d = x - centre;
    if d > -180.0 && d <= 180.0 {
        x
    } else {
        x - 360.0 * turns(d)
    }
}

/// The circular mean of angles in degrees, in (−180, 180]: the direction of the sum of their
/// unit vectors. `None` when there are no values or the vectors cancel (the mean resultant
/// length is below 1e-12, e.g. 0° and 180°), so that no direction is the mean.
///
/// ```
/// let m = sins_core::angles::circular_mean([179.0, -179.0]).unwrap();
/// assert!(sins_core::angles::angle_difference(m, 180.0).abs() < 1e-12);
/// ```
pub fn circular_mean(degrees: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut sum = CircularSum::default();
    for d in degrees {
        sum.add(d);
    }
    sum.mean()
}

/// The running sums of [`circular_mean`]: angles added one at a time, in order, give the mean
/// `circular_mean` gives of them all, bit for bit (a streamed fit adds its chunks' rows).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CircularSum {
    sin: f64,
    cos: f64,
    n: usize,
}

impl CircularSum {
    /// Adds one angle, degrees.
    pub fn add(&mut self, degrees: f64) {
        let (sin, cos) = sin_cos_degrees(degrees);
        self.sin += sin;
        self.cos += cos;
        self.n += 1;
    }

    /// Adds `degrees` in order: the same sums as adding them one at a time, bit for bit, with
    /// the sines and cosines taken four at a time in one AVX2 vector where the CPU has it.
    pub fn add_all(&mut self, degrees: &[f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            unsafe { self.add_all_avx2(degrees) };
            return;
        }
        degrees.iter().for_each(|&d| self.add(d));
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn add_all_avx2(&mut self, degrees: &[f64]) {
        let mut chunks = degrees.chunks_exact(4);
        for chunk in &mut chunks {
            if chunk.iter().all(|d| d.abs() < DIRECT_REDUCTION_LIMIT) {
                let (sin, cos) = avx2::sin_cos_degrees_4(chunk);
                for (s, c) in sin.into_iter().zip(cos) {
                    self.sin += s;
                    self.cos += c;
                }
                self.n += 4;
            } else {
                chunk.iter().for_each(|&d| self.add(d));
            }
        }
        chunks.remainder().iter().for_each(|&d| self.add(d));
    }

    /// The circular mean of the angles added, as [`circular_mean`].
    pub fn mean(&self) -> Option<f64> {
        let (s, c, n) = (self.sin, self.cos, self.n);
        (n > 0 && s.hypot(c) >= 1e-12 * n as f64).then(|| wrap(s.atan2(c).to_degrees()))
    }
}

/// `|wrap(a − b)|` when `angle`, else `|a − b|`: the absolute error of one value.
pub fn abs_error(a: f64, b: f64, angle: bool) -> f64 {
    if angle {
        angle_difference(a, b).abs()
    } else {
        (a - b).abs()
    }
}

/// Angles up to this size (degrees) are reduced to a quadrant by `ROUNDING_SHIFT`; larger ones
/// are first reduced modulo 360, which is exact but slower.
const DIRECT_REDUCTION_LIMIT: f64 = 17_592_186_044_416.0; // 2⁴⁴

/// 1.5·2⁵²: adding it rounds a double of magnitude below 2⁵¹ to an integer (ties to even) and
/// leaves that integer's low bits in the sum's mantissa — a rounding that compiles to plain
/// adds on baseline x86-64, where `f64::round` is a call.
const ROUNDING_SHIFT: f64 = 6_755_399_441_055_744.0;

// fdlibm's minimax polynomials for sin and cos on [−π/4, π/4] (`__kernel_sin`, `__kernel_cos`),
// error below 1 ulp there.
#[allow(
    clippy::excessive_precision,
    reason = "fdlibm's published digits, kept as published so they can be checked against it"
)]
mod fdlibm {
    pub const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    pub const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    pub const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    pub const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    pub const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    pub const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    pub const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    pub const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    pub const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    pub const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    pub const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    pub const C6: f64 = -1.135_964_755_778_819_482_65e-11;
}
use fdlibm::{C1, C2, C3, C4, C5, C6, S1, S2, S3, S4, S5, S6};

/// The sine and cosine of an angle in degrees, within about 1.5 ulp of the exact values (a
/// hair better than `d.to_radians().sin_cos()`, whose conversion rounds before the reduction),
/// and exact at multiples of 90°: `sin_cos_degrees(180.0)` is `(0.0, −1.0)` up to the sign of 0.
/// NaN and infinities give NaN.
///
/// Several times faster than the standard library's `sin_cos`: the reduction to a quadrant is
/// done in degrees, where it is exact (90·q is exact, and `d − 90·q` is by Sterbenz's lemma),
/// so no Payne–Hanek or Cody–Waite reduction is needed, and the rest is two short polynomials.
/// Circular means and the trigonometric library take one per value.
///
/// ```
/// use sins_core::angles::sin_cos_degrees;
/// assert_eq!(sin_cos_degrees(90.0).0, 1.0);
/// let (s, c) = sin_cos_degrees(30.0);
/// assert!((s - 0.5).abs() < 1e-16 && (c - 0.75f64.sqrt()).abs() < 2e-16);
/// ```
pub fn sin_cos_degrees(degrees: f64) -> (f64, f64) {
    let d = if degrees.abs() < DIRECT_REDUCTION_LIMIT {
        degrees
    } else {
        // Exact (fmod); NaN and infinities stay NaN.
        degrees % 360.0
    };
    let shifted = d * (1.0 / 90.0) + ROUNDING_SHIFT;
    let quadrant = shifted - ROUNDING_SHIFT;
    let t = (d - 90.0 * quadrant) * (std::f64::consts::PI / 180.0);
    let z = t * t;
    let sin = t + z * t * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let half = 0.5 * z;
    let w = 1.0 - half;
    let cos = w + (((1.0 - w) - half) + z * r);
    // The quadrant's two low bits, from the mantissa of the shifted sum.
    match shifted.to_bits() & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

/// [`sin_cos_degrees`] four lanes at a time: the same operations in the same order, each lane
/// rounded as the scalar code rounds it (no fused multiply–adds), so the same bits.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{C1, C2, C3, C4, C5, C6, ROUNDING_SHIFT, S1, S2, S3, S4, S5, S6};
    use std::arch::x86_64::*;

    /// The sines and cosines of the four angles of `degrees`, each below
    /// `DIRECT_REDUCTION_LIMIT` in magnitude.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) fn sin_cos_degrees_4(degrees: &[f64]) -> ([f64; 4], [f64; 4]) {
        assert_eq!(degrees.len(), 4);
        let k = _mm256_set1_pd;
        let (add, sub, mul) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);
        // SAFETY: four doubles, checked above (an unaligned load).
        let d = unsafe { _mm256_loadu_pd(degrees.as_ptr()) };
        let shifted = add(mul(d, k(1.0 / 90.0)), k(ROUNDING_SHIFT));
        let quadrant = sub(shifted, k(ROUNDING_SHIFT));
        let t = mul(
            sub(d, mul(k(90.0), quadrant)),
            k(std::f64::consts::PI / 180.0),
        );
        let z = mul(t, t);
        let horner = |coefficients: [f64; 6]| {
            coefficients[..5]
                .iter()
                .rev()
                .fold(k(coefficients[5]), |p, &c| add(k(c), mul(z, p)))
        };
        let sin = add(t, mul(mul(z, t), horner([S1, S2, S3, S4, S5, S6])));
        let r = mul(z, horner([C1, C2, C3, C4, C5, C6]));
        let half = mul(k(0.5), z);
        let w = sub(k(1.0), half);
        let cos = add(w, add(sub(sub(k(1.0), w), half), mul(z, r)));
        // The quadrant's two low bits: an odd one swaps sine and cosine, the sine is negated
        // in quadrants 2 and 3, the cosine in 1 and 2 (sign flips, exact).
        let bits = _mm256_castpd_si256(shifted);
        let low = _mm256_and_si256(bits, _mm256_set1_epi64x(1));
        let high = _mm256_srli_epi64::<1>(_mm256_and_si256(bits, _mm256_set1_epi64x(2)));
        let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(low));
        let sin_sign = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(high));
        let cos_sign = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(_mm256_xor_si256(low, high)));
        let out_sin = _mm256_xor_pd(_mm256_blendv_pd(sin, cos, odd), sin_sign);
        let out_cos = _mm256_xor_pd(_mm256_blendv_pd(cos, sin, odd), cos_sign);
        let (mut s, mut c) = ([0.0; 4], [0.0; 4]);
        // SAFETY: four doubles each (unaligned stores).
        unsafe {
            _mm256_storeu_pd(s.as_mut_ptr(), out_sin);
            _mm256_storeu_pd(c.as_mut_ptr(), out_cos);
        }
        (s, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Whether two angles are the same modulo 360° to `tol`.
    fn same_angle(a: f64, b: f64, tol: f64) -> bool {
        angle_difference(a, b).abs() <= tol
    }

    #[test]
    fn sin_cos_degrees_closed_forms() {
        for (k, (s, c)) in [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)]
            .into_iter()
            .enumerate()
        {
            for turns in [-3.0, 0.0, 1.0, 1e6] {
                let (gs, gc) = sin_cos_degrees(90.0 * k as f64 + 360.0 * turns);
                assert_eq!((gs, gc), (s, c), "{k}·90° + {turns} turns");
            }
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos_degrees(x);
            assert!(s.is_nan() && c.is_nan());
        }
        // Past the direct reduction: 2⁶⁰ = 360·q + 136 exactly… modulo 360.
        let big = 2f64.powi(60);
        let (s, c) = sin_cos_degrees(big);
        let (s0, c0) = sin_cos_degrees(big % 360.0);
        assert_eq!((s, c), (s0, c0));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]
        #[test]
        fn sin_cos_degrees_matches_the_standard_library(d in -1e6..1e6f64) {
            // The reference: the exact reduction to (−180°, 180°] first, then std in radians,
            // whose conversion of up to π rounds by up to 3.5e-16 — the tolerance's bulk.
            let (s, c) = wrap(d % 360.0).to_radians().sin_cos();
            let (gs, gc) = sin_cos_degrees(d);
            prop_assert!((gs - s).abs() <= 6e-16 && (gc - c).abs() <= 6e-16,
                "{}: ({}, {}) against ({}, {})", d, gs, gc, s, c);
        }

        #[test]
        fn sin_cos_degrees_is_accurate_for_small_angles(d in -45.0..45.0f64) {
            // Here std's conversion is as exact as ours: within 2 ulp relative.
            let (s, c) = d.to_radians().sin_cos();
            let (gs, gc) = sin_cos_degrees(d);
            prop_assert!((gs - s).abs() <= 2.0 * f64::EPSILON * s.abs(), "{}: {} vs {}", d, gs, s);
            prop_assert!((gc - c).abs() <= 2.0 * f64::EPSILON * c.abs(), "{}: {} vs {}", d, gc, c);
        }

        #[test]
        fn sin_cos_degrees_on_the_unit_circle(d in -720.0..720.0f64) {
            let (s, c) = sin_cos_degrees(d);
            prop_assert!((s.hypot(c) - 1.0).abs() <= 4.5e-16);
        }
    }

    #[test]
    fn wrap_closed_forms() {
        for (x, w) in [
            (180.0, 180.0),
            (-180.0, 180.0),
            (190.0, -170.0),
            (-190.0, 170.0),
            (359.0, -1.0),
            (540.0, 180.0),
            (-540.0, 180.0),
            (720.0, 0.0),
            (-1e3, 80.0),
        ] {
            assert_eq!(wrap(x), w, "wrap({x})");
        }
        // In range: unchanged, bit for bit.
        for x in [0.1, -179.999_999, 180.0, -0.0, 1e-300] {
            assert_eq!(wrap(x).to_bits(), x.to_bits());
        }
        assert!(wrap(f64::NAN).is_nan() && wrap(f64::INFINITY).is_nan());
        assert_eq!(angle_difference(179.0, -179.0), -2.0);
        assert_eq!(angle_difference(-179.0, 179.0), 2.0);
        assert_eq!(abs_error(179.0, -179.0, true), 2.0);
        assert_eq!(abs_error(179.0, -179.0, false), 358.0);
    }

    #[test]
    fn circular_mean_closed_forms() {
        let mean = |v: &[f64]| circular_mean(v.iter().copied());
        assert!(same_angle(mean(&[179.0, -179.0]).unwrap(), 180.0, 1e-12));
        assert!(same_angle(mean(&[350.0, 10.0]).unwrap(), 0.0, 1e-12));
        assert!(same_angle(mean(&[10.0, 20.0]).unwrap(), 15.0, 1e-12));
        assert!(same_angle(
            mean(&[-100.0, -80.0, -90.0]).unwrap(),
            -90.0,
            1e-12
        ));
        // atan2(1 + 1 + 0, 0 + 0 + 1): the mean of 90°, 90° and 0°.
        let want = 2.0f64.atan2(1.0).to_degrees();
        assert!((mean(&[90.0, 90.0, 0.0]).unwrap() - want).abs() < 1e-12);
        // No direction: nothing, or opposite vectors.
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[0.0, 180.0]), None);
        assert_eq!(mean(&[0.0, 120.0, 240.0]), None);
        let m = mean(&[179.0, -179.0]).unwrap();
        assert!(m > -180.0 && m <= 180.0);
    }

    #[test]
    fn unwrap_closed_forms() {
        assert_eq!(unwrap_about(-179.0, 179.0), 181.0);
        assert_eq!(unwrap_about(179.0, 179.0), 179.0);
        assert_eq!(unwrap_about(0.0, 179.0), 0.0);
        assert_eq!(unwrap_about(-1.0, 179.0), 359.0);
        assert_eq!(unwrap_about(179.0, -179.0), -181.0);
        assert_eq!(unwrap_about(350.0, 0.0), -10.0);
        assert_eq!(unwrap_about(-0.5, 0.0).to_bits(), (-0.5f64).to_bits());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn wrap_is_in_range_and_congruent(x in -1e6..1e6f64) {
            let w = wrap(x);
            prop_assert!(w > -180.0 && w <= 180.0, "wrap({}) = {}", x, w);
            let turns = (x - w) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-9, "{} vs {}", x, w);
        }

        #[test]
        fn transform_round_trips(centre in -180.0..180.0f64, x in -720.0..720.0f64) {
            let u = unwrap_about(x, centre);
            prop_assert!(u - centre > -180.0 && u - centre <= 180.0 + 1e-12);
            // Unwrap then wrap back is the identity modulo 360°.
            prop_assert!(same_angle(wrap(u), x, 1e-12), "{} -> {}", x, u);
            // And the unwrapped value is a whole number of turns from x.
            let turns = (x - u) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-12);
        }
    }

    /// Angles of every kind: near multiples of 45° (where quadrants change and the reduction
    /// rounds), small, large, past the direct reduction's limit, and signed zeros.
    fn any_angle() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1e6..1e6f64,
            (-40i32..40, -1e-9..1e-9f64).prop_map(|(k, e)| 45.0 * f64::from(k) + e),
            -1e-300..1e-300f64,
            prop_oneof![Just(0.0), Just(-0.0), Just(1e15), Just(-3e20), Just(2e44)],
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn add_all_gives_the_sums_of_one_at_a_time_bit_for_bit(
            values in proptest::collection::vec(any_angle(), 0..40)
        ) {
            let mut one_by_one = CircularSum::default();
            values.iter().for_each(|&d| one_by_one.add(d));
            let mut all = CircularSum::default();
            all.add_all(&values);
            prop_assert_eq!(all.n, one_by_one.n);
            prop_assert_eq!(all.sin.to_bits(), one_by_one.sin.to_bits());
            prop_assert_eq!(all.cos.to_bits(), one_by_one.cos.to_bits());
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_four_lane_sine_and_cosine_are_the_scalar_ones_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // Every quadrant, both signs and the quadrant edges, lane by lane.
        let mut values: Vec<f64> = (-2000..2000).map(|i| f64::from(i) * 0.7331).collect();
        values.extend((-16..16).flat_map(|k| {
            let edge = 45.0 * f64::from(k);
            [edge, edge.next_up(), edge.next_down(), -0.0, 0.0]
        }));
        values.truncate(values.len() / 4 * 4);
        for chunk in values.chunks_exact(4) {
            // SAFETY: the CPU has AVX2, checked above.
            let (sin, cos) = unsafe { avx2::sin_cos_degrees_4(chunk) };
            for (l, &d) in chunk.iter().enumerate() {
                let (s, c) = sin_cos_degrees(d);
                assert_eq!(
                    (sin[l].to_bits(), cos[l].to_bits()),
                    (s.to_bits(), c.to_bits()),
                    "{d}"
                );
            }
        }
    }
}
