//! Cholesky factorisation of the equilibrated Gram matrix on a support, its solves, and its
//! reciprocal condition number (as LAPACK's `dpocon`).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{self, LltRegularization};
use faer::{Mat, Par};

use super::condition::one_norm_estimate;

/// Supports up to this many terms use the in-place Cholesky written here, larger ones faer's
/// blocked factorisation. For a 28-term support the in-place version takes well under a
/// microsecond and allocates nothing beyond the system itself.
pub(super) const SMALL_SUPPORT: usize = 64;

/// Factors the symmetric matrix `a` (lower triangle read) as `L·Lᵀ` in place, `L` in the lower
/// triangle. Returns `false` at a non-positive or non-finite pivot (the contents of `a` are then
/// unspecified).
pub(super) fn factor_in_place(a: &mut Mat<f64>) -> bool {
    let n = a.nrows();
    if n > SMALL_SUPPORT {
        let par = Par::Seq;
        let mut mem = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
            n,
            par,
            Default::default(),
        ));
        let no_regularisation = LltRegularization {
            dynamic_regularization_delta: 0.0,
            dynamic_regularization_epsilon: 0.0,
        };
        if factor::cholesky_in_place(
            a.as_mut(),
            no_regularisation,
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .is_err()
        {
            return false;
        }
    } else {
        // Right-looking, column by column: column j is final once the updates of columns < j
        // have been applied to it. Column j's tail is copied out so that the updates of the
        // later columns run on contiguous slices (they vectorise; each entry still takes its
        // updates in the same order, so the factor is the same to the bit).
        let mut lj = [0.0; SMALL_SUPPORT];
        for j in 0..n {
            let col = a.col_as_slice_mut(j);
            let pivot = col[j];
            if !(pivot > 0.0 && pivot.is_finite()) {
                return false;
            }
            let ljj = pivot.sqrt();
            col[j] = ljj;
            for v in &mut col[j + 1..] {
                *v /= ljj;
            }
            lj[j + 1..n].copy_from_slice(&col[j + 1..]);
            for c in (j + 1)..n {
                let lcj = lj[c];
                for (v, &lij) in a.col_as_slice_mut(c)[c..].iter_mut().zip(&lj[c..n]) {
                    *v -= lij * lcj;
                }
            }
        }
    }
    (0..n).all(|j| a[(j, j)] > 0.0 && a[(j, j)].is_finite())
}

/// Solves `L·Lᵀ·z = z` in place with the factor in the lower triangle of `l`, column by column
/// on contiguous slices (an axpy forward, a dot product backward), so both sweeps vectorise.
pub(super) fn solve_in_place(l: &Mat<f64>, z: &mut [f64]) {
    let n = z.len();
    for j in 0..n {
        let col = &l.col_as_slice(j)[j..n];
        z[j] /= col[0];
        let zj = z[j];
        for (zi, lij) in z[j + 1..].iter_mut().zip(&col[1..]) {
            *zi -= lij * zj;
        }
    }
    for i in (0..n).rev() {
        let col = &l.col_as_slice(i)[i..n];
        let dot: f64 = col[1..].iter().zip(&z[i + 1..]).map(|(a, b)| a * b).sum();
        z[i] = (z[i] - dot) / col[0];
    }
}

/// The estimated reciprocal condition number `1/(‖A‖₁·‖A⁻¹‖₁)` of `A = L·Lᵀ`, given `‖A‖₁`
/// (computed before `A` was overwritten by its factor): LAPACK's `dpocon`, with `‖A⁻¹‖₁`
/// estimated by Hager–Higham from solves with `L` (A⁻¹ is symmetric, so both products are the
/// same solve). 0 when the solves overflow.
pub(super) fn reciprocal_condition(l: &Mat<f64>, a_norm: f64) -> f64 {
    let solve = |x: &mut [f64]| solve_in_place(l, x);
    let inverse_norm = one_norm_estimate(l.nrows(), solve, solve);
    let rcond = 1.0 / (a_norm * inverse_norm);
    if rcond.is_finite() { rcond } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_solves_and_estimates_a_known_matrix() {
        // A = [[4, 2], [2, 3]]: L = [[2, 0], [1, √2]], A⁻¹ = [[3, −2], [−2, 4]]/8, so
        // ‖A‖₁ = 6, ‖A⁻¹‖₁ = 6/8 and rcond₁ = 1/4.5 exactly (the estimator is exact for n = 2).
        let mut a = Mat::from_fn(2, 2, |i, j| [[4.0, 2.0], [2.0, 3.0]][i][j]);
        assert!(factor_in_place(&mut a));
        assert!((a[(0, 0)] - 2.0).abs() < 1e-15 && (a[(1, 1)] - 2f64.sqrt()).abs() < 1e-15);
        let mut z = vec![8.0, 4.0];
        solve_in_place(&a, &mut z);
        // A·[2, 0] = [8, 4].
        assert!((z[0] - 2.0).abs() < 1e-15 && z[1].abs() < 1e-15, "{z:?}");
        assert!((reciprocal_condition(&a, 6.0) - 1.0 / 4.5).abs() < 1e-15);
    }

    #[test]
    fn rejects_indefinite_matrices_at_both_sizes() {
        for n in [3, SMALL_SUPPORT + 5] {
            // Ones everywhere: rank 1, the second pivot is 0.
            let mut a = Mat::from_fn(n, n, |_, _| 1.0);
            assert!(!factor_in_place(&mut a), "n = {n}");
        }
    }
}
