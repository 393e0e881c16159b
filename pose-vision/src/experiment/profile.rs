//! The motion profile along a segment: the minimum-jerk quintic, rest to rest.
//!
//! A segment of length `L` travelled in time `T` is at path length `s(t) = L·f(t/T)` with
//!
//! ```text
//! f(τ) = 10τ³ − 15τ⁴ + 6τ⁵,   f'(τ) = 30τ²(1 − τ)²,   f''(τ) = 60τ(1 − τ)(1 − 2τ)
//! ```
//!
//! It is the profile that minimises the integrated squared jerk between two rests (Flash &
//! Hogan 1985), the usual smooth point-to-point motion: velocity and acceleration are zero at
//! both ends, so a trajectory that stops between segments is C² in time. The speed peaks at
//! mid-segment at `15/8` of the segment's average `L/T`; the acceleration peaks at
//! `τ = 1/2 ∓ √3/6` at `10/√3 · L/T²`.

/// Peak of `f'`: the peak speed over a segment is this multiple of its average speed.
pub const PEAK_RATE: f64 = 1.875;

/// Peak of `|f''|`, `10/√3`: the peak acceleration is this multiple of `L/T²`.
pub const PEAK_ACCELERATION: f64 = 5.773_502_691_896_258;

/// The profile at one instant, normalised to a unit path travelled in unit time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    /// `f(τ)`: the fraction of the path covered, in [0, 1].
    pub fraction: f64,
    /// `f'(τ)`: multiply by `L/T` for the speed.
    pub rate: f64,
    /// `f''(τ)`: multiply by `L/T²` for the acceleration along the path.
    pub acceleration: f64,
}

/// The minimum-jerk profile at normalised time `tau`, clamped to [0, 1] (at rest outside).
///
/// ```
/// use pose_vision::experiment::profile::{minimum_jerk, PEAK_RATE};
///
/// let mid = minimum_jerk(0.5);
/// assert_eq!((mid.fraction, mid.rate, mid.acceleration), (0.5, PEAK_RATE, 0.0));
/// assert_eq!(minimum_jerk(1.0).fraction, 1.0);
/// ```
pub fn minimum_jerk(tau: f64) -> ProfilePoint {
    let t = tau.clamp(0.0, 1.0);
    let u = 1.0 - t;
    ProfilePoint {
        // Horner form of 10t³ − 15t⁴ + 6t⁵; exact 0 and 1 at the ends.
        fraction: t * t * t * (10.0 + t * (-15.0 + 6.0 * t)),
        rate: 30.0 * t * t * u * u,
        acceleration: 60.0 * t * u * (u - t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rest_at_both_ends_and_symmetric() {
        for end in [0.0, 1.0] {
            let p = minimum_jerk(end);
            assert_eq!(p.fraction, end);
            assert_eq!((p.rate, p.acceleration), (0.0, 0.0));
        }
        // Clamped outside [0, 1]: at rest.
        assert_eq!(minimum_jerk(-0.3), minimum_jerk(0.0));
        assert_eq!(minimum_jerk(1.7), minimum_jerk(1.0));
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            let (a, b) = (minimum_jerk(t), minimum_jerk(1.0 - t));
            assert_relative_eq!(a.fraction + b.fraction, 1.0, epsilon = 1e-14);
            assert_relative_eq!(a.rate, b.rate, epsilon = 1e-13);
            assert_relative_eq!(a.acceleration, -b.acceleration, epsilon = 1e-12);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-6;
        for i in 1..50 {
            let t = i as f64 / 50.0;
            let p = minimum_jerk(t);
            let d = (minimum_jerk(t + h).fraction - minimum_jerk(t - h).fraction) / (2.0 * h);
            let dd = (minimum_jerk(t + h).rate - minimum_jerk(t - h).rate) / (2.0 * h);
            assert_relative_eq!(p.rate, d, epsilon = 1e-8);
            assert_relative_eq!(p.acceleration, dd, epsilon = 1e-7);
        }
    }

    #[test]
    fn peaks_are_the_closed_forms() {
        assert_relative_eq!(PEAK_ACCELERATION, 10.0 / 3f64.sqrt(), epsilon = 1e-15);
        assert_eq!(minimum_jerk(0.5).rate, PEAK_RATE);
        let t_acc = 0.5 - 3f64.sqrt() / 6.0;
        assert_relative_eq!(
            minimum_jerk(t_acc).acceleration,
            PEAK_ACCELERATION,
            epsilon = 1e-13
        );
        // Dense scan: nothing exceeds the stated peaks.
        let (mut rate, mut acc) = (0.0f64, 0.0f64);
        for i in 0..=10_000 {
            let p = minimum_jerk(i as f64 / 10_000.0);
            rate = rate.max(p.rate);
            acc = acc.max(p.acceleration.abs());
        }
        assert!(rate <= PEAK_RATE && acc <= PEAK_ACCELERATION + 1e-12);
        // The mean of f' over [0, 1] is 1: the segment's average speed is L/T (Simpson's
        // error on a quartic is O(h⁴), 1e-12 here).
        let n = 1000;
        let simpson: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * minimum_jerk(i as f64 / n as f64).rate
            })
            .sum::<f64>()
            / (3.0 * n as f64);
        assert_relative_eq!(simpson, 1.0, epsilon = 1e-11);
    }
}
