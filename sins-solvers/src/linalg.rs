//! The least-squares kernel every solver shares: a (ridge-regularised) least-squares fit
//! restricted to a support, from the normal equations.
//!
//! STLSQ's refits, OLS, ridge and the LASSO's unbias refit all go through
//! [`least_squares_on_support`], so they agree to the last bit on the same support and share
//! one set of fallbacks.
//!
//! # Method
//! For one target with Gram matrix `G`, right-hand side `b = Ψᵀy`, support `S` and ridge
//! `α ≥ 0`, the kernel solves `(G[S,S] + α·I)·φ_S = b[S]` (`φ = 0` off the support):
//!
//! 1. **Jacobi equilibration**: `E = diag(G_jj + α)^(-1/2)` (1 for a zero diagonal), and the
//!    scaled system `A·z = c` with `A = E·(G_SS + αI)·E` (unit diagonal) and `c = E·b_S`;
//!    `φ_S = E·z`. This removes the column-scale part of the condition number — the paper's
//!    inputs are in mm (~10³) and their squares ~10⁶ — which Cholesky would otherwise pay for.
//! 2. **Cholesky** `A = L·Lᵀ` (in place for supports up to [`SMALL_SUPPORT`] terms, faer's
//!    blocked `cholesky_in_place` with `Par::Seq` above) and two triangular solves.
//! 3. The reciprocal condition number of `A` is estimated for free as
//!    `(min_i L_ii / max_i L_ii)²`. If Cholesky meets a non-positive pivot, or the estimate is
//!    below [`RCOND_TOLERANCE`], the Gram matrix cannot be trusted (its condition number is the
//!    square of Ψ's) and the kernel falls back:
//!    - to a **column-pivoted QR on the materialised columns Ψ[:, S]** (faer `col_piv_qr`), when
//!      the problem carries its data — accurate, because it never squares the condition
//!      number; ridge is included by stacking `√α·I` under Ψ_S;
//!    - otherwise to a **symmetric-eigen pseudo-inverse** of `A`, dropping eigenvalues below
//!      [`RCOND_TOLERANCE`] relative to the largest.
//!
//!    Both give a least-squares solution when `Ψ_S` is rank deficient (duplicate or all-zero
//!    columns, fewer rows than terms): QR the basic solution (components beyond the numerical
//!    rank are 0), eigen the minimum-norm one in the equilibrated space. The fallback is reported
//!    as [`Diagnostic::IllConditioned`].
//!
//! The kernel works in the space of a [`ScaledProblem`], so callers that normalise columns get
//! the same kernel on `D·G·D`; mapping back to the user's units is the caller's last step.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{self, LltRegularization};
use faer::linalg::householder;
use faer::{Conj, Mat, MatMut, Par, Side};
use sins_core::{CoreError, Diagnostic, Result};

use crate::normalize::ScaledProblem;

/// Below this estimated reciprocal condition number of the equilibrated Gram matrix on the
/// support, Cholesky's answer is not trusted and a fallback solves the problem.
///
/// At `rcond(A) = 10⁻¹²`, Ψ_S itself has a condition number of about 10⁶, and a solution from
/// the normal equations may have lost ~12 of its 16 digits; QR on Ψ_S loses only ~6.
pub(crate) const RCOND_TOLERANCE: f64 = 1e-12;

/// Supports up to this many terms use the in-place Cholesky written here, larger ones faer's
/// blocked factorisation. For a 28-term support the in-place version takes well under a
/// microsecond and allocates nothing beyond the system itself.
pub(crate) const SMALL_SUPPORT: usize = 64;

/// Name of the QR fallback in [`Diagnostic::IllConditioned`].
pub(crate) const QR_FALLBACK: &str = "column-pivoted QR on Ψ";

/// Name of the eigen fallback in [`Diagnostic::IllConditioned`].
pub(crate) const EIGEN_FALLBACK: &str = "eigen pseudo-inverse";

/// The kernel's answer for one target on one support.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SupportFit {
    /// `φ_S`, one coefficient per support entry, in the order of the support, in the working
    /// space of the [`ScaledProblem`] (map back with
    /// [`ScaledProblem::to_user_units`](crate::normalize::ScaledProblem::to_user_units)).
    pub(crate) coef: Vec<f64>,
    /// `Some(Diagnostic::IllConditioned { .. })` when a fallback replaced Cholesky.
    pub(crate) diagnostic: Option<Diagnostic>,
}

/// Checks a ridge parameter: α must be finite and ≥ 0. `name` is the option as the CLI spells
/// it, so the error tells the user what to change.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `name`.
pub(crate) fn check_ridge_alpha(name: &'static str, alpha: f64) -> Result<()> {
    if alpha.is_finite() && alpha >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::invalid(
            name,
            alpha,
            "the ridge parameter must be a finite number ≥ 0",
        ))
    }
}

/// Least squares for target `target` restricted to the terms `support` (indices into the
/// terms, in any order, without repeats): solves `(G[S,S] + α·I)·φ_S = b[S]` in the working
/// space of `system`, as described in the [module documentation](self).
///
/// An empty support gives an empty coefficient vector. Singular or degenerate systems (duplicate
/// or zero columns, fewer rows than terms) never panic: they take a fallback and are reported in
/// [`SupportFit::diagnostic`].
///
/// # Errors
/// [`CoreError::Numerical`] when the Gram matrix or right-hand side on the support is not finite
/// (e.g. overflow in Ψ), or the eigen fallback fails to converge.
///
/// # Panics
/// If `target` or a support index is out of range, or `alpha` is negative — programming errors
/// of the caller, never user data (parameters are checked by [`check_ridge_alpha`]).
pub(crate) fn least_squares_on_support(
    system: &ScaledProblem<'_, '_>,
    target: usize,
    support: &[usize],
    alpha: f64,
) -> Result<SupportFit> {
    debug_assert!(alpha >= 0.0, "alpha is checked by the caller");
    let k = support.len();
    if k == 0 {
        return Ok(SupportFit {
            coef: Vec::new(),
            diagnostic: None,
        });
    }
    let (g, b) = (system.gram(), system.xty());
    // Equilibration E and the scaled system A z = c.
    let e: Vec<f64> = support
        .iter()
        .map(|&j| {
            let d = g[(j, j)] + alpha;
            if d > 0.0 && d.is_finite() {
                1.0 / d.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let mut a = Mat::from_fn(k, k, |r, c| {
        let ridge = if r == c { alpha } else { 0.0 };
        e[r] * (g[(support[r], support[c])] + ridge) * e[c]
    });
    let rhs: Vec<f64> = support
        .iter()
        .zip(&e)
        .map(|(&j, &ej)| ej * b[(j, target)])
        .collect();
    if !rhs.iter().all(|v| v.is_finite())
        || !(0..k).all(|c| a.col_as_slice(c).iter().all(|v| v.is_finite()))
    {
        return Err(CoreError::Numerical(format!(
            "the normal equations of target {target} hold non-finite values (overflow in the \
             library columns?); scale the inputs or use a lower degree"
        )));
    }

    let rcond = match cholesky_in_place(a.as_mut()) {
        Some(rcond) if rcond >= RCOND_TOLERANCE => {
            let mut z = rhs.clone();
            solve_with_cholesky(a.as_ref(), &mut z);
            if z.iter().all(|v| v.is_finite()) {
                let coef = z.iter().zip(&e).map(|(zi, ei)| zi * ei).collect();
                return Ok(SupportFit {
                    coef,
                    diagnostic: None,
                });
            }
            rcond
        }
        Some(rcond) => rcond,
        None => 0.0,
    };

    // Fallback. `a` was overwritten by the failed factorisation: rebuild what each path needs.
    let (z, estimate, fallback) = match (system.design_columns(support), system.targets()) {
        (Some(mut psi), Some(y)) => {
            for (c, &ec) in e.iter().enumerate() {
                for v in psi.col_as_slice_mut(c) {
                    *v *= ec;
                }
            }
            let y: Vec<f64> = y.column(target).iter().copied().collect();
            let ridge: Vec<f64> = e.iter().map(|ei| alpha.sqrt() * ei).collect();
            let (z, qr_rcond) = qr_least_squares(psi, &y, (alpha > 0.0).then_some(&ridge[..]));
            (z, qr_rcond, QR_FALLBACK)
        }
        _ => {
            let a = Mat::from_fn(k, k, |r, c| {
                let ridge = if r == c { alpha } else { 0.0 };
                e[r] * (g[(support[r], support[c])] + ridge) * e[c]
            });
            let (z, eig_rcond) = eigen_pseudo_solve(a, &rhs)?;
            (z, eig_rcond, EIGEN_FALLBACK)
        }
    };
    let coef: Vec<f64> = z.iter().zip(&e).map(|(zi, ei)| zi * ei).collect();
    if !coef.iter().all(|v| v.is_finite()) {
        return Err(CoreError::Numerical(format!(
            "the least-squares fallback ({fallback}) of target {target} gave non-finite \
             coefficients"
        )));
    }
    Ok(SupportFit {
        coef,
        diagnostic: Some(Diagnostic::IllConditioned {
            target,
            // The Cholesky estimate when it got that far, else the fallback's own.
            reciprocal_condition: if rcond > 0.0 { rcond } else { estimate },
            fallback: fallback.to_owned(),
        }),
    })
}

/// Factors the symmetric matrix `a` (lower triangle read) as `L·Lᵀ` in place, `L` in the lower
/// triangle. Returns the estimated reciprocal condition number `(min L_ii / max L_ii)²`, or
/// `None` at a non-positive or non-finite pivot.
fn cholesky_in_place(mut a: MatMut<'_, f64>) -> Option<f64> {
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
        factor::cholesky_in_place(
            a.as_mut(),
            no_regularisation,
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .ok()?;
    } else {
        // Right-looking, column by column: column j is final once the updates of columns < j
        // have been applied to it.
        for j in 0..n {
            let pivot = a[(j, j)];
            if !(pivot > 0.0 && pivot.is_finite()) {
                return None;
            }
            let ljj = pivot.sqrt();
            a[(j, j)] = ljj;
            for i in (j + 1)..n {
                a[(i, j)] /= ljj;
            }
            for c in (j + 1)..n {
                let lcj = a[(c, j)];
                for i in c..n {
                    a[(i, c)] -= a[(i, j)] * lcj;
                }
            }
        }
    }
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for j in 0..n {
        let d = a[(j, j)];
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        lo = lo.min(d);
        hi = hi.max(d);
    }
    let ratio = lo / hi;
    Some(ratio * ratio)
}

/// Solves `L·Lᵀ·z = z` in place with the factor in the lower triangle of `l`.
fn solve_with_cholesky(l: faer::MatRef<'_, f64>, z: &mut [f64]) {
    let n = z.len();
    for i in 0..n {
        let mut s = z[i];
        for j in 0..i {
            s -= l[(i, j)] * z[j];
        }
        z[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = z[i];
        for j in (i + 1)..n {
            s -= l[(j, i)] * z[j];
        }
        z[i] = s / l[(i, i)];
    }
}

/// Least squares `min ‖A·z − y‖² (+ ‖diag(ridge)·z‖²)` by column-pivoted QR on `a` (m × k),
/// with `ridge` stacked under `a` as extra rows. Returns the basic solution — components beyond
/// the numerical rank (`|R_ii| ≤ max(rows, k)·ε·|R_00|`, LAPACK's and NumPy's default) set to 0
/// — and `(min |R_ii| / max |R_ii|)²`, the reciprocal condition estimate in Gram terms.
fn qr_least_squares(a: Mat<f64>, y: &[f64], ridge: Option<&[f64]>) -> (Vec<f64>, f64) {
    let (m, k) = a.shape();
    let a = match ridge {
        None => a,
        Some(r) => Mat::from_fn(m + k, k, |i, j| {
            if i < m {
                a[(i, j)]
            } else if i - m == j {
                r[j]
            } else {
                0.0
            }
        }),
    };
    let rows = a.nrows();
    let mut rhs = Mat::from_fn(rows, 1, |i, _| if i < m { y[i] } else { 0.0 });
    let qr = a.col_piv_qr();
    let q_basis = qr.Q_basis();
    let q_coeff = qr.Q_coeff();
    let mut mem =
        MemBuffer::new(
            householder::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<
                f64,
            >(rows, q_coeff.nrows(), 1),
        );
    householder::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
        q_basis,
        q_coeff,
        Conj::No,
        rhs.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
    );
    let r = qr.R();
    let size = rows.min(k);
    let r00 = if size > 0 { r[(0, 0)].abs() } else { 0.0 };
    let tol = rows.max(k) as f64 * f64::EPSILON * r00;
    let rank = (0..size).take_while(|&i| r[(i, i)].abs() > tol).count();
    // Back substitution on the leading rank × rank block of R.
    let mut z_piv = vec![0.0; k];
    for i in (0..rank).rev() {
        let mut s = rhs[(i, 0)];
        for j in (i + 1)..rank {
            s -= r[(i, j)] * z_piv[j];
        }
        z_piv[i] = s / r[(i, i)];
    }
    // faer's column-pivoted QR factors A·Pᵀ: pivoted column i is original column fwd[i].
    let (fwd, _) = qr.P().arrays();
    let mut z = vec![0.0; k];
    for (i, &orig) in fwd.iter().enumerate() {
        z[orig] = z_piv[i];
    }
    let rcond = if rank < k || r00 == 0.0 {
        0.0
    } else {
        let lo = (0..k)
            .map(|i| r[(i, i)].abs())
            .fold(f64::INFINITY, f64::min);
        (lo / r00).powi(2)
    };
    (z, rcond)
}

/// `z = A⁺·c` for the symmetric matrix `a` by its eigendecomposition, dropping eigenvalues
/// below [`RCOND_TOLERANCE`] times the largest. Returns `z` and `λ_min / λ_max` (clamped at 0).
fn eigen_pseudo_solve(a: Mat<f64>, c: &[f64]) -> Result<(Vec<f64>, f64)> {
    let k = c.len();
    let evd = a.self_adjoint_eigen(Side::Lower).map_err(|e| {
        CoreError::Numerical(format!("the symmetric eigen decomposition failed: {e:?}"))
    })?;
    let (u, s) = (evd.U(), evd.S().column_vector());
    let s_max = (0..k).map(|i| s[i].abs()).fold(0.0, f64::max);
    let mut z = vec![0.0; k];
    for i in 0..k {
        if s[i].is_nan() || s[i] <= RCOND_TOLERANCE * s_max {
            continue;
        }
        let proj: f64 = (0..k).map(|r| u[(r, i)] * c[r]).sum::<f64>() / s[i];
        for (r, zr) in z.iter_mut().enumerate() {
            *zr += proj * u[(r, i)];
        }
    }
    let s_min = (0..k).map(|i| s[i]).fold(f64::INFINITY, f64::min).max(0.0);
    let rcond = if s_max > 0.0 { s_min / s_max } else { 0.0 };
    Ok((z, rcond))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, array};
    use sins_core::{Features, LinearProblem, NormalEquations, Term};

    fn from_design(psi: &Array2<f64>, y: &Array2<f64>) -> LinearProblem<'static> {
        let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        LinearProblem::from_normal(ne, vec![false; psi.ncols()]).unwrap()
    }

    /// Coefficients of the scaled problem mapped back to the data's units.
    fn in_user_units(s: &ScaledProblem<'_, '_>, coef: &[f64]) -> Vec<f64> {
        coef.iter()
            .enumerate()
            .map(|(j, c)| c * s.scale(j))
            .collect()
    }

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
    }

    #[test]
    fn exact_solution_on_support() {
        // y = 2·c0 − 3·c2 exactly; c1 off the support.
        let psi = array![
            [1.0, 0.5, 0.0],
            [1.0, -1.0, 1.0],
            [1.0, 2.0, 2.0],
            [1.0, 0.0, 5.0]
        ];
        let y = psi.column(0).mapv(|v| 2.0 * v) - psi.column(2).mapv(|v| 3.0 * v);
        let y = y.insert_axis(ndarray::Axis(1)).to_owned();
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        let fit = least_squares_on_support(&s, 0, &[2, 0], 0.0).unwrap();
        assert!(close(&fit.coef, &[-3.0, 2.0], 1e-13), "{:?}", fit.coef);
        assert!(fit.diagnostic.is_none());
        assert!(
            least_squares_on_support(&s, 0, &[], 0.0)
                .unwrap()
                .coef
                .is_empty()
        );
    }

    #[test]
    fn ridge_solves_the_regularised_system() {
        let psi = array![[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]];
        let y = array![[1.0], [0.0], [2.0]];
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        let alpha = 0.7;
        let fit = least_squares_on_support(&s, 0, &[0, 1], alpha).unwrap();
        // (G + αI) φ = b by Cramer's rule.
        let g = psi.t().dot(&psi);
        let b = psi.t().dot(&y);
        let (a11, a12, a22) = (g[(0, 0)] + alpha, g[(0, 1)], g[(1, 1)] + alpha);
        let det = a11 * a22 - a12 * a12;
        let expect = [
            (a22 * b[(0, 0)] - a12 * b[(1, 0)]) / det,
            (a11 * b[(1, 0)] - a12 * b[(0, 0)]) / det,
        ];
        assert!(
            close(&fit.coef, &expect, 1e-13),
            "{:?} vs {expect:?}",
            fit.coef
        );
    }

    #[test]
    fn large_support_uses_blocked_cholesky() {
        // 80 terms > SMALL_SUPPORT: a well-conditioned random-ish design, exact data.
        let (m, n) = (200, 80);
        let psi = Array2::from_shape_fn((m, n), |(i, j)| {
            (((i * 31 + j * 17) % 97) as f64 / 48.0 - 1.0) + if i == j { 3.0 } else { 0.0 }
        });
        let phi = Array2::from_shape_fn((n, 1), |(j, _)| j as f64 / 10.0 - 4.0);
        let y = psi.dot(&phi);
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        let support: Vec<usize> = (0..n).collect();
        let fit = least_squares_on_support(&s, 0, &support, 0.0).unwrap();
        assert!(fit.diagnostic.is_none());
        assert!(close(&fit.coef, phi.column(0).as_slice().unwrap(), 1e-9));
    }

    fn duplicate_column_problem() -> (Features, Array2<f64>, Array2<f64>) {
        // Columns 1, x0, x0 (duplicate), x1; y = 1 + 2 x0 − x1.
        let f = Features::new(
            vec![
                Term::Constant,
                Term::linear(0),
                Term::linear(0),
                Term::linear(1),
            ],
            2,
        )
        .unwrap();
        let x = Array2::from_shape_fn((50, 2), |(i, j)| ((i * (3 + j * 4)) % 13) as f64 - 6.0);
        let y = Array2::from_shape_fn((50, 1), |(i, _)| 1.0 + 2.0 * x[(i, 0)] - x[(i, 1)]);
        (f, x, y)
    }

    #[test]
    fn duplicate_columns_fall_back_to_qr_with_the_data() {
        let (f, x, y) = duplicate_column_problem();
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        for normalize in [false, true] {
            let s = ScaledProblem::new(&p, normalize);
            let fit = least_squares_on_support(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
            let Some(Diagnostic::IllConditioned {
                fallback,
                reciprocal_condition,
                target: 0,
            }) = &fit.diagnostic
            else {
                panic!("expected a fallback, got {:?}", fit.diagnostic);
            };
            assert_eq!(fallback, QR_FALLBACK);
            assert!(*reciprocal_condition < RCOND_TOLERANCE);
            // Any least-squares solution: the duplicates share 2, the rest is exact.
            let c = in_user_units(&s, &fit.coef);
            assert!(
                (c[0] - 1.0).abs() < 1e-9
                    && (c[1] + c[2] - 2.0).abs() < 1e-9
                    && (c[3] + 1.0).abs() < 1e-9,
                "{c:?}"
            );
        }
    }

    #[test]
    fn duplicate_columns_fall_back_to_eigen_without_the_data() {
        let (f, x, y) = duplicate_column_problem();
        let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        let p = LinearProblem::from_normal(ne, vec![true, false, false, false]).unwrap();
        let s = ScaledProblem::new(&p, false);
        let fit = least_squares_on_support(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
        assert!(
            matches!(&fit.diagnostic, Some(Diagnostic::IllConditioned { fallback, .. }) if fallback == EIGEN_FALLBACK)
        );
        // The minimum-norm solution splits the duplicate's weight evenly.
        assert!(
            close(&fit.coef, &[1.0, 1.0, 1.0, -1.0], 1e-7),
            "{:?}",
            fit.coef
        );
    }

    #[test]
    fn zero_column_and_too_few_rows_do_not_panic() {
        // A zero column, and 2 rows for 3 terms.
        let psi = array![[1.0, 0.0, 2.0], [1.0, 0.0, -1.0]];
        let y = array![[3.0], [0.0]];
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, true);
        let fit = least_squares_on_support(&s, 0, &[0, 1, 2], 0.0).unwrap();
        assert!(fit.diagnostic.is_some());
        // The zero column gets 0, the rest fits exactly: 1 + 1·2 = 3, 1 − 1 = 0.
        let c = in_user_units(&s, &fit.coef);
        assert!(close(&c, &[1.0, 0.0, 1.0], 1e-9), "{c:?}");
    }

    #[test]
    fn ridge_fallback_stacks_the_penalty() {
        // Two copies of x0 and y = 3·x0: with so small an α the regularised system is
        // nonsingular but its estimate is below tolerance, and QR on [Ψ; √α·E] must give the
        // exact ridge answer, 3g/(2g + α) for both copies (g = ‖x0‖²). y lies in the span, so
        // QR's error is of order κ(Ψ)·ε, not κ².
        let f = Features::new(vec![Term::linear(0), Term::linear(0)], 1).unwrap();
        let x = Array2::from_shape_fn((40, 1), |(i, _)| (i % 7) as f64 - 2.5);
        let y = x.mapv(|v| 3.0 * v);
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        let s = ScaledProblem::new(&p, false);
        let alpha = 1e-11;
        let fit = least_squares_on_support(&s, 0, &[0, 1], alpha).unwrap();
        assert!(
            matches!(&fit.diagnostic, Some(Diagnostic::IllConditioned { fallback, .. }) if fallback == QR_FALLBACK)
        );
        let g = p.normal().gram()[(0, 0)];
        let each = 3.0 * g / (2.0 * g + alpha);
        assert!(
            close(&fit.coef, &[each, each], 1e-8),
            "{:?} vs {each}",
            fit.coef
        );
    }

    #[test]
    fn non_finite_gram_is_an_error() {
        let psi = array![[1e200, 1.0], [1e200, 2.0]];
        let y = array![[1.0], [2.0]];
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        assert!(matches!(
            least_squares_on_support(&s, 0, &[0, 1], 0.0),
            Err(CoreError::Numerical(_))
        ));
    }

    #[test]
    fn alpha_is_checked() {
        assert!(check_ridge_alpha("--alpha", 0.0).is_ok());
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let err = check_ridge_alpha("--alpha", bad).unwrap_err().to_string();
            assert!(err.contains("--alpha"), "{err}");
        }
    }
}
