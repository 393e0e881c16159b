//! The real roots of a polynomial of low degree, as P3P's quartic needs them: every sign change
//! bracketed between the critical points (the derivative's roots, found the same way), then
//! Newton's method kept inside its bracket; a critical point where the polynomial nearly
//! touches zero counts as a root too.
//!
//! Why not Ferrari's formulas or a companion matrix: the closed forms lose the small roots to
//! cancellation and need thresholds on imaginary parts; bracketing never misses a simple root,
//! and reporting the near-touching critical points keeps the double roots that noise turns
//! into a pair of complex ones — for a start of the refinement a near-root is as good.

/// The most iterations one bracket gets; bisection alone halves it 200 times, far below the
/// resolution of `f64`, so the limit is never what stops a search.
const MAX_STEPS: usize = 200;

/// A leading coefficient this small against the largest drops the degree.
const NEGLIGIBLE_LEADING: f64 = 1e-14;

/// A critical point whose value is within this fraction of the sum of the terms' magnitudes
/// there counts as a (double) root.
const TOUCHING: f64 = 1e-9;

/// The real roots of `c[0] + c[1]·x + … + c[d]·x^d`, ascending, without repeats; empty for a
/// constant or a non-finite coefficient.
pub(super) fn real_roots(coefficients: &[f64]) -> Vec<f64> {
    if coefficients.is_empty() || !coefficients.iter().all(|c| c.is_finite()) {
        return Vec::new();
    }
    let largest = coefficients.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let degree = coefficients
        .iter()
        .rposition(|c| c.abs() > NEGLIGIBLE_LEADING * largest)
        .unwrap_or(0);
    let c = &coefficients[..=degree];
    match degree {
        0 => Vec::new(),
        1 => vec![-c[0] / c[1]],
        2 => quadratic_roots(c[2], c[1], c[0]),
        _ => bracketed_roots(c),
    }
}

/// The real roots of `a·x² + b·x + c` (`a ≠ 0`), ascending: the larger-magnitude root from the
/// formula without cancellation, the other from the product of the two.
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return Vec::new();
    }
    let q = -0.5 * (b + b.signum() * discriminant.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    let (x1, x2) = (q / a, c / q);
    if x1 == x2 {
        vec![x1]
    } else {
        vec![x1.min(x2), x1.max(x2)]
    }
}

/// Degree ≥ 3 with a non-negligible leading coefficient.
fn bracketed_roots(c: &[f64]) -> Vec<f64> {
    let n = c.len() - 1;
    let derivative: Vec<f64> = (1..=n).map(|i| i as f64 * c[i]).collect();
    let critical = real_roots(&derivative);
    // Cauchy's bound: every root lies within it.
    let bound = 1.0
        + c[..n]
            .iter()
            .fold(0.0_f64, |m, ci| m.max((ci / c[n]).abs()));
    let mut ends = Vec::with_capacity(critical.len() + 2);
    ends.push(-bound);
    ends.extend(critical.into_iter().filter(|x| x.abs() < bound));
    ends.push(bound);
    let mut roots = Vec::with_capacity(n);
    // Whether each interval between consecutive ends holds a root.
    let mut crossed = vec![false; ends.len() - 1];
    let last = ends.len() - 2;
    for (i, pair) in ends.windows(2).enumerate() {
        let (lo, hi) = (pair[0], pair[1]);
        let (f_lo, f_hi) = (evaluate(c, lo).0, evaluate(c, hi).0);
        if f_lo == 0.0 {
            roots.push(lo);
        } else if f_lo.signum() != f_hi.signum() && f_hi != 0.0 {
            // Started from the parabola through the nearer critical end (p' = 0 there, so
            // p(x) ≈ p(e) + p''(e)·(x − e)²/2): the outer brackets reach Cauchy's bound, far
            // from the root as a rule, and from there Newton crawls in and bisection takes
            // dozens of halvings.
            let start = parabola_start(c, lo, hi, f_lo, f_hi, i > 0, i < last);
            roots.push(root_in(c, lo, hi, f_lo, start));
        } else {
            continue;
        }
        crossed[i] = true;
    }
    if evaluate(c, bound).0 == 0.0 {
        roots.push(bound);
    }
    // A critical point that nearly touches zero without a crossing on either side: the pair of
    // roots noise has pushed off the real line, or has not yet.
    for i in 1..ends.len() - 1 {
        let x = ends[i];
        if !crossed[i - 1] && !crossed[i] && evaluate(c, x).0.abs() <= TOUCHING * magnitude(c, x) {
            roots.push(x);
        }
    }
    roots.sort_by(f64::total_cmp);
    roots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300));
    roots
}

/// Where the parabola through a critical end of `(lo, hi)` (`lo` if `lo_critical`, `hi` if
/// `hi_critical`; the one of smaller magnitude when both are) crosses zero, if it does so inside
/// the bracket; else the bracket's middle.
fn parabola_start(
    c: &[f64],
    lo: f64,
    hi: f64,
    f_lo: f64,
    f_hi: f64,
    lo_critical: bool,
    hi_critical: bool,
) -> f64 {
    let from_lo = lo_critical && (!hi_critical || f_lo.abs() <= f_hi.abs());
    let (end, value, direction) = match (from_lo, hi_critical) {
        (true, _) => (lo, f_lo, 1.0),
        (false, true) => (hi, f_hi, -1.0),
        (false, false) => return 0.5 * (lo + hi),
    };
    let curvature = second_derivative(c, end);
    let x = end + direction * (2.0 * value.abs() / curvature.abs()).sqrt();
    if x > lo && x < hi { x } else { 0.5 * (lo + hi) }
}

/// The root in `(lo, hi)`, where the polynomial changes sign (`f_lo` is its value at `lo`),
/// searched from `start`: Newton's step when it stays inside the bracket, else bisection.
fn root_in(c: &[f64], mut lo: f64, mut hi: f64, f_lo: f64, start: f64) -> f64 {
    let rising = f_lo < 0.0;
    let mut x = start;
    for _ in 0..MAX_STEPS {
        let (f, df) = evaluate(c, x);
        if f == 0.0 {
            return x;
        }
        if (f < 0.0) == rising {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - f / df;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        // Converged: the step, or the bracket, is down to the last bits of `x` (a Newton
        // step can hop between neighbouring values there without ever repeating one).
        let resolution = 4.0 * f64::EPSILON * x.abs().max(f64::MIN_POSITIVE);
        if (next - x).abs() <= resolution || hi - lo <= resolution {
            return next;
        }
        x = next;
    }
    x
}

/// The value and the derivative at `x` (Horner).
fn evaluate(c: &[f64], x: f64) -> (f64, f64) {
    c.iter()
        .rev()
        .fold((0.0, 0.0), |(f, df), &ci| (f * x + ci, df * x + f))
}

/// The second derivative at `x` (Horner on the value and both derivatives at once).
fn second_derivative(c: &[f64], x: f64) -> f64 {
    let (_, _, half) = c.iter().rev().fold((0.0, 0.0, 0.0), |(f, df, half), &ci| {
        (f * x + ci, df * x + f, half * x + df)
    });
    2.0 * half
}

/// `Σ |c[i]|·|x|^i`, the scale against which a value counts as zero.
fn magnitude(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |m, ci| m * x.abs() + ci.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coefficients, lowest first, of `lead · Π (x − rᵢ)`.
    fn from_roots(lead: f64, roots: &[f64]) -> Vec<f64> {
        roots.iter().fold(vec![lead], |c, &r| {
            let mut next = vec![0.0; c.len() + 1];
            for (i, ci) in c.iter().enumerate() {
                next[i + 1] += ci;
                next[i] -= r * ci;
            }
            next
        })
    }

    #[test]
    fn planted_roots_are_found_in_order() {
        let cases: [&[f64]; 6] = [
            &[-3.0, 0.5, 1.0, 2.0],
            &[0.001, 0.002, 7.0, 1e3],
            &[-1.0, 1.0],
            &[2.5],
            &[-4.0, -3.9, 0.0, 10.0],
            &[0.1, 0.2, 0.30000001, 0.4],
        ];
        for planted in cases {
            let found = real_roots(&from_roots(-2.5, planted));
            assert_eq!(found.len(), planted.len(), "{planted:?}: {found:?}");
            let mut sorted = planted.to_vec();
            sorted.sort_by(f64::total_cmp);
            for (f, p) in found.iter().zip(&sorted) {
                assert!((f - p).abs() <= 1e-6 * p.abs().max(1.0), "{found:?}");
            }
        }
    }

    #[test]
    fn complex_pairs_give_no_roots_and_a_double_root_one() {
        // (x² + 1)(x² + 4): no real root.
        assert!(real_roots(&[4.0, 0.0, 5.0, 0.0, 1.0]).is_empty());
        // (x − 2)²: 2 only, once.
        let found = real_roots(&from_roots(1.0, &[2.0, 2.0]));
        assert_eq!(found.len(), 1);
        assert!((found[0] - 2.0).abs() < 1e-6);
        let quartic = [4.0, -4.0, 5.0, -4.0, 1.0]; // (x − 2)²(x² + 1)
        let found = real_roots(&quartic);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!((found[0] - 2.0).abs() < 1e-6);
    }

    #[test]
    fn a_negligible_leading_term_lowers_the_degree_and_bad_input_gives_nothing() {
        let found = real_roots(&[-6.0, 1.0, 1.0, 1e-20]); // (x + 3)(x − 2)
        assert_eq!(found.len(), 2);
        assert!((found[0] + 3.0).abs() < 1e-9 && (found[1] - 2.0).abs() < 1e-9);
        assert!(real_roots(&[1.0, f64::NAN, 1.0]).is_empty());
        assert!(real_roots(&[0.0, 0.0]).is_empty());
        assert!(real_roots(&[]).is_empty());
    }
}
