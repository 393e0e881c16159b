//! The accurate fallback: least squares on a support from the triangular factor R of `[Ψ | Y]`.
//!
//! With `[Ψ | Y] = Q·R` (computed once per problem by [`LinearProblem::r_factor`]), least squares
//! for target t on the columns S of the working-space design `Ψ·D` is
//!
//! ```text
//! min ‖Ψ[:, S]·D_S·φ − y_t‖ = min ‖R[:r, S]·D_S·φ − R[:r, n + t]‖ (+ a constant)
//! ```
//!
//! with r = max(S) + 1 (R[:, S] is zero below that row; the rest of the right-hand side is the
//! part of y_t orthogonal to every term and only adds to the residual). So the m-row problem
//! becomes an r-row one, solved by a column-pivoted QR of the small matrix — rank revealing, as
//! a pivoted QR of Ψ_S itself would be — with `√α·I` rows stacked under it for ridge. No Gram
//! matrix is formed, so its squared condition number never enters.
//!
//! The factorisation of one support serves every target (they share R, only the right-hand
//! side changes), which is what OLS and STLSQ's first, full-support solve of each target need.
//!
//! [`LinearProblem::r_factor`]: sins_core::LinearProblem::r_factor

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder;
use faer::linalg::qr::{col_pivoting, no_pivoting};
use faer::{Conj, Mat, MatRef, Par};

use super::cholesky;

/// A column-pivoted QR of the small system of one support, ready to solve any target.
#[derive(Debug)]
pub(super) struct FactoredSupport {
    support: Vec<usize>,
    alpha: f64,
    /// Householder vectors below the diagonal, R on and above it.
    qr: Mat<f64>,
    householder: Mat<f64>,
    /// Pivoted column i is support entry `perm[i]`.
    perm: Vec<usize>,
    /// Numerical rank: `|R_ii| > max(m, k)·ε·|R_00|` (LAPACK's and NumPy's default).
    rank: usize,
    /// Rows of R taken (r = max(S) + 1).
    rows: usize,
}

impl FactoredSupport {
    /// Factors `[R[:r, S]·diag(scale); diag(√α·scale)]` (the ridge rows only when α > 0), where
    /// `scale` holds one column scale per support entry; a solution `z` of
    /// [`FactoredSupport::solve`] is in those scaled coordinates. `m` is the number of data
    /// rows, for the rank tolerance.
    pub(super) fn new(
        r: MatRef<'_, f64>,
        support: &[usize],
        scale: &[f64],
        alpha: f64,
        m: usize,
    ) -> Self {
        let k = support.len();
        let rows = support.iter().max().map_or(0, |&j| j + 1);
        let ridge_rows = if alpha > 0.0 { k } else { 0 };
        let mut qr = Mat::from_fn(rows + ridge_rows, k, |i, c| {
            if i < rows {
                r[(i, support[c])] * scale[c]
            } else if i - rows == c {
                alpha.sqrt() * scale[c]
            } else {
                0.0
            }
        });
        let (total, size) = (qr.nrows(), qr.nrows().min(k));
        let block = no_pivoting::factor::recommended_block_size::<f64>(total, k);
        let mut householder = Mat::zeros(block, size);
        let (mut fwd, mut inv) = (vec![0usize; k], vec![0usize; k]);
        let par = Par::Seq;
        let mut mem = MemBuffer::new(col_pivoting::factor::qr_in_place_scratch::<usize, f64>(
            total,
            k,
            block,
            par,
            Default::default(),
        ));
        col_pivoting::factor::qr_in_place(
            qr.as_mut(),
            householder.as_mut(),
            &mut fwd,
            &mut inv,
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        let r00 = if size > 0 { qr[(0, 0)].abs() } else { 0.0 };
        let tol = m.max(k) as f64 * f64::EPSILON * r00;
        let rank = (0..size).take_while(|&i| qr[(i, i)].abs() > tol).count();
        Self {
            support: support.to_vec(),
            alpha,
            qr,
            householder,
            perm: fwd,
            rank,
            rows,
        }
    }

    /// Whether this factorisation is the one of `support` with ridge `alpha`.
    pub(super) fn matches(&self, support: &[usize], alpha: f64) -> bool {
        self.alpha == alpha && self.support == support
    }

    /// The basic least-squares solution for target `target` (its column `n + target` of R),
    /// in the scaled coordinates of the factored columns: components beyond the numerical rank
    /// are 0, as LAPACK's `dgelsy` with `rcond = max(m, k)·ε`.
    pub(super) fn solve(&self, r: MatRef<'_, f64>, n_terms: usize, target: usize) -> Vec<f64> {
        let k = self.support.len();
        let total = self.qr.nrows();
        let mut rhs = Mat::from_fn(total, 1, |i, _| {
            if i < self.rows {
                r[(i, n_terms + target)]
            } else {
                0.0
            }
        });
        let size = total.min(k);
        let q_basis = self.qr.as_ref().subcols(0, size);
        let mut mem = MemBuffer::new(
            householder::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<
                f64,
            >(total, self.householder.nrows(), 1),
        );
        householder::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
            q_basis,
            self.householder.as_ref(),
            Conj::No,
            rhs.as_mut(),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        // Back substitution on the leading rank × rank block of R.
        let mut z_piv = vec![0.0; k];
        for i in (0..self.rank).rev() {
            let mut s = rhs[(i, 0)];
            for (j, zj) in z_piv.iter().enumerate().take(self.rank).skip(i + 1) {
                s -= self.qr[(i, j)] * zj;
            }
            z_piv[i] = s / self.qr[(i, i)];
        }
        let mut z = vec![0.0; k];
        for (i, &orig) in self.perm.iter().enumerate() {
            z[orig] = z_piv[i];
        }
        z
    }

    /// The estimated reciprocal condition number (1-norm) of the scaled Gram matrix
    /// `A = (R_S·D_S)ᵀ(R_S·D_S)` (+ ridge) with `‖A‖₁ = a_norm`: `A = L·Lᵀ` with `L = Rᵀ` from
    /// the pivoted triangle (a permutation changes no 1-norm), so it is `dpocon`'s estimate as
    /// for a Cholesky factor; 0 when the support is rank deficient.
    pub(super) fn reciprocal_condition(&self, a_norm: f64) -> f64 {
        let k = self.support.len();
        if self.rank < k {
            return 0.0;
        }
        let l = Mat::from_fn(k, k, |i, j| if i >= j { self.qr[(j, i)] } else { 0.0 });
        cholesky::reciprocal_condition(&l, a_norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::SolveLstsq;
    use ndarray::Array2;
    use sins_core::{Features, LinearProblem, Term};

    /// Five terms of two inputs (1, x0, x1, x0², x0·x1) and two targets, 600 rows at an offset.
    fn problem_data() -> (Features, Array2<f64>, Array2<f64>) {
        let f = Features::new(
            vec![
                Term::Constant,
                Term::linear(0),
                Term::linear(1),
                Term::Monomial {
                    factors: vec![(0, 2)],
                },
                Term::Monomial {
                    factors: vec![(0, 1), (1, 1)],
                },
            ],
            2,
        )
        .unwrap();
        let x = Array2::from_shape_fn((600, 2), |(i, j)| {
            let t = i as f64;
            [100.0 + 20.0 * (t / 7.0).sin(), 3.0 * (t / 5.0).cos()][j]
        });
        let y = Array2::from_shape_fn((600, 2), |(i, t)| {
            let (a, b) = (x[(i, 0)], x[(i, 1)]);
            [2.0 + 0.5 * a - b + 1e-3 * a * a, -1.0 + 0.1 * a * b][t]
                + ((i * 37) % 11) as f64 * 0.01
        });
        (f, x, y)
    }

    /// Least squares on the materialised, scaled columns (and ridge rows) by faer's QR.
    fn reference(
        psi: &Array2<f64>,
        y: &Array2<f64>,
        t: usize,
        support: &[usize],
        scale: &[f64],
        alpha: f64,
    ) -> Vec<f64> {
        let (m, k) = (psi.nrows(), support.len());
        let extra = if alpha > 0.0 { k } else { 0 };
        let a = Mat::from_fn(m + extra, k, |i, c| {
            if i < m {
                psi[(i, support[c])] * scale[c]
            } else if i - m == c {
                alpha.sqrt() * scale[c]
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(m + extra, 1, |i, _| if i < m { y[(i, t)] } else { 0.0 });
        let z = a.qr().solve_lstsq(b);
        (0..k).map(|c| z[(c, 0)]).collect()
    }

    #[test]
    fn solves_any_support_and_target_as_qr_on_the_columns() {
        let (f, x, y) = problem_data();
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        let r = p.r_factor().unwrap();
        let psi = f.eval(x.view()).unwrap();
        // An unordered support that skips term 2, with arbitrary column scales, with and
        // without ridge; both targets from one factorisation.
        let support = [3, 0, 4, 1];
        let scale = [1e-4, 0.5, 2e-3, 0.01];
        for alpha in [0.0, 0.3] {
            let factored = FactoredSupport::new(r, &support, &scale, alpha, 600);
            assert!(factored.matches(&support, alpha) && !factored.matches(&[0, 3, 4, 1], alpha));
            assert_eq!(factored.rank, 4);
            for t in 0..2 {
                let z = factored.solve(r, 5, t);
                let expect = reference(&psi, &y, t, &support, &scale, alpha);
                for (a, b) in z.iter().zip(&expect) {
                    assert!(
                        (a - b).abs() <= 1e-9 * b.abs().max(1e-3),
                        "α {alpha} t {t}: {z:?} vs {expect:?}"
                    );
                }
            }
            assert!(factored.reciprocal_condition(1.0) > 0.0);
        }
    }

    #[test]
    fn rank_deficient_support_gives_the_basic_solution() {
        // Terms 1 and 1 again (x0 twice) and x1: rank 2 of 3; the fitted values still equal the
        // projection of y, one of the duplicates is exactly 0, and the condition estimate is 0.
        let f = Features::new(vec![Term::linear(0), Term::linear(0), Term::linear(1)], 2).unwrap();
        let x = Array2::from_shape_fn((40, 2), |(i, j)| ((i * (3 + 4 * j)) % 13) as f64 - 6.0);
        let y = Array2::from_shape_fn((40, 1), |(i, _)| {
            2.0 * x[(i, 0)] - x[(i, 1)] + (i % 3) as f64
        });
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        let r = p.r_factor().unwrap();
        let factored = FactoredSupport::new(r, &[0, 1, 2], &[1.0, 1.0, 1.0], 0.0, 40);
        assert_eq!(factored.rank, 2);
        assert_eq!(factored.reciprocal_condition(1.0), 0.0);
        let z = factored.solve(r, 3, 0);
        assert!(z[0] == 0.0 || z[1] == 0.0, "{z:?}");
        let psi = f.eval(x.view()).unwrap();
        let expect = reference(&psi, &y, 0, &[0, 2], &[1.0, 1.0], 0.0);
        assert!(
            (z[0] + z[1] - expect[0]).abs() < 1e-12 && (z[2] - expect[1]).abs() < 1e-12,
            "{z:?} vs {expect:?}"
        );
    }
}
