//! The 1-norm condition estimate of Hager (1984) and Higham (1988), as LAPACK's `dlacn2`
//! computes it for `dpocon`/`dtrcon`.
//!
//! `‖B‖₁` of a matrix known only through products `B·x` and `Bᵀ·x` is estimated by a few steps
//! of a convex maximisation over the unit 1-norm ball: start at `x = e/n`, move to the vertex
//! `e_j` that the subgradient `Bᵀ·sign(B·x)` points to most, stop when the sign pattern repeats
//! or the estimate stops growing (at most [`MAX_STEPS`] steps), and finally compare with the
//! alternating vector `x_i = (−1)^i·(1 + i/(n−1))`, which catches matrices the first phase
//! misses. The result is a lower bound on `‖B‖₁`, in practice within a factor 3 of it and very
//! often exact; each step costs one product with `B` and one with `Bᵀ`.
//!
//! For `B = A⁻¹` the products are triangular solves with a factor of `A`, so the reciprocal
//! condition number `1/(‖A‖₁·‖A⁻¹‖₁)` costs O(k²) for a k × k system — a few times a
//! back substitution, far less than the O(k³) factorisation it checks.

/// At most this many vertex steps (LAPACK's `ITMAX`).
const MAX_STEPS: usize = 5;

/// A lower-bound estimate of `‖B‖₁` for the n × n operator `B`, given `apply(x)` that overwrites
/// `x` with `B·x` and `apply_transpose(x)` that overwrites it with `Bᵀ·x`.
///
/// Returns 0 for `n = 0`, and a non-finite value when a product does (a singular `B⁻¹`).
pub(crate) fn one_norm_estimate(
    n: usize,
    mut apply: impl FnMut(&mut [f64]),
    mut apply_transpose: impl FnMut(&mut [f64]),
) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let one_norm = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>();
    let sign = |v: f64| if v >= 0.0 { 1.0 } else { -1.0 };
    let mut x = vec![1.0 / n as f64; n];
    apply(&mut x);
    if n == 1 {
        return x[0].abs();
    }
    let mut estimate = one_norm(&x);
    if !estimate.is_finite() {
        return estimate;
    }
    let mut signs: Vec<f64> = x.iter().map(|&v| sign(v)).collect();
    x.copy_from_slice(&signs);
    apply_transpose(&mut x);
    let mut j = argmax_abs(&x);
    for step in 2..=MAX_STEPS {
        x.fill(0.0);
        x[j] = 1.0;
        apply(&mut x);
        let previous = estimate;
        estimate = one_norm(&x);
        let repeated = x.iter().zip(&signs).all(|(&v, &s)| sign(v) == s);
        if repeated || estimate <= previous || !estimate.is_finite() {
            // A repeated sign pattern means the next vertex would be the same: converged.
            estimate = estimate.max(previous);
            break;
        }
        for (s, &v) in signs.iter_mut().zip(&x) {
            *s = sign(v);
        }
        x.copy_from_slice(&signs);
        apply_transpose(&mut x);
        let last = j;
        j = argmax_abs(&x);
        // LAPACK's test: the vertex just used is again the best (same magnitude, positive).
        if x[last] == x[j].abs() || step == MAX_STEPS {
            break;
        }
    }
    // The alternating vector, whose image is large for matrices with cancelling columns.
    for (i, xi) in x.iter_mut().enumerate() {
        let magnitude = 1.0 + i as f64 / (n - 1) as f64;
        *xi = if i % 2 == 0 { magnitude } else { -magnitude };
    }
    apply(&mut x);
    let alternative = 2.0 * one_norm(&x) / (3.0 * n as f64);
    estimate.max(alternative)
}

/// Index of the first entry of largest magnitude.
fn argmax_abs(x: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in x.iter().enumerate() {
        if v.abs() > x[best].abs() {
            best = i;
        }
    }
    best
}

/// `‖A‖₁`, the largest column sum of magnitudes, of the k × k matrix `a`.
pub(crate) fn one_norm(a: faer::MatRef<'_, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// ‖B‖₁ exactly, by columns.
    fn exact(b: &Mat<f64>) -> f64 {
        one_norm(b.as_ref())
    }

    fn estimate(b: &Mat<f64>) -> f64 {
        let n = b.nrows();
        let mul = |m: &Mat<f64>, x: &mut [f64]| {
            let y: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| m[(i, j)] * x[j]).sum())
                .collect();
            x.copy_from_slice(&y);
        };
        let bt = b.transpose().to_owned();
        one_norm_estimate(n, |x| mul(b, x), |x| mul(&bt, x))
    }

    #[test]
    fn exact_on_matrices_it_is_known_to_solve() {
        // A diagonal matrix, a dense matrix with one dominant column, and a 1 × 1.
        let d = Mat::from_fn(5, 5, |i, j| {
            if i == j {
                [1.0, -7.0, 3.0, 2.0, 0.5][i]
            } else {
                0.0
            }
        });
        assert_eq!(estimate(&d), 7.0);
        let b = Mat::from_fn(4, 4, |i, j| {
            if j == 2 {
                10.0 - i as f64
            } else {
                0.1 * (i + j) as f64
            }
        });
        assert!((estimate(&b) - exact(&b)).abs() <= 1e-14 * exact(&b));
        let one = Mat::from_fn(1, 1, |_, _| -3.5);
        assert_eq!(estimate(&one), 3.5);
        assert_eq!(one_norm_estimate(0, |_| {}, |_| {}), 0.0);
    }

    #[test]
    fn a_lower_bound_within_a_small_factor() {
        // Hilbert matrices and perturbations of them of several sizes: the estimate never
        // exceeds ‖B‖₁ and is within a factor 3 of it.
        for n in [2usize, 3, 6, 10, 28] {
            for seed in 0..5u64 {
                let b = Mat::from_fn(n, n, |i, j| {
                    let h = 1.0 / (i + j + 1) as f64;
                    let noise = (((i * 31 + j * 17 + seed as usize * 7) % 13) as f64 - 6.0) / 60.0;
                    if seed == 0 {
                        h
                    } else {
                        h + noise * if i == j { 1.0 } else { 0.3 }
                    }
                });
                let est = estimate(&b);
                let truth = exact(&b);
                assert!(
                    est <= truth * (1.0 + 1e-12),
                    "n {n} seed {seed}: {est} > {truth}"
                );
                assert!(est >= truth / 3.0, "n {n} seed {seed}: {est} ≪ {truth}");
            }
        }
    }
}
