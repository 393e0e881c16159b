//! The least-squares kernel every solver shares: a (ridge-regularised) least-squares fit
//! restricted to a support, from the normal equations.
//!
//! STLSQ's refits, OLS, ridge and the LASSO's unbias refit all go through
//! [`LeastSquares::solve`], so they agree to the last bit on the same support and share one set
//! of fallbacks.
//!
//! # Method
//! For one target with Gram matrix `G`, right-hand side `b = Ψᵀy`, support `S` and ridge
//! `α ≥ 0`, the kernel solves `(G[S,S] + α·I)·φ_S = b[S]` (`φ = 0` off the support):
//!
//! 1. **Jacobi equilibration**: `E = diag(G_jj + α)^(-1/2)` (1 for a zero diagonal), and the
//!    scaled system `A·z = c` with `A = E·(G_SS + αI)·E` (unit diagonal) and `c = E·b_S`;
//!    `φ_S = E·z`. This removes the column-scale part of the condition number — the paper's
//!    inputs are in mm (~10³) and their squares ~10⁶ — which Cholesky would otherwise pay for.
//! 2. **Cholesky** `A = L·Lᵀ` (in place for supports up to 64 terms, faer's blocked
//!    factorisation with `Par::Seq` above) and two triangular solves.
//! 3. **A condition estimate**, as LAPACK's `dpocon`: `rcond = 1/(‖A‖₁·‖A⁻¹‖₁)` with `‖A⁻¹‖₁`
//!    estimated by Hager–Higham from a few solves with `L` (O(k²): four or five times the two
//!    solves of step 2, about as much as the factorisation of a 28-term support).
//!    The cheaper `(min L_ii / max L_ii)²` is no estimate: each `L_ii²` is a Schur-complement
//!    pivot, which lies between A's extreme eigenvalues, so the ratio is only an upper bound
//!    on rcond, and on pose data it overstates it 50–500-fold.
//!    A support inside one that already passed (same α) is not estimated again: its `A` is a
//!    principal submatrix of that one's, whose eigenvalues interlace (Cauchy), so its rcond₂
//!    is at least as large. STLSQ's supports only shrink and every target shares the Gram
//!    matrix, so a fit whose full support passes estimates once.
//! 4. If Cholesky meets a non-positive pivot, or `rcond <` [`RCOND_TOLERANCE`], the Gram matrix
//!    cannot be trusted and the kernel falls back:
//!    - when the problem carries its data, to **QR**: least squares on the triangular factor R
//!      of `[Ψ | Y]` (one TSQR pass per problem, shared by every target, support and solver
//!      on it; see `qr.rs`), by a column-pivoted QR of the small system `R[:, S]·D_S` — as
//!      accurate as a pivoted QR of Ψ_S, because it never squares the condition number; ridge
//!      is included by stacking `√α·E` under it;
//!    - otherwise to a **symmetric-eigen pseudo-inverse** of `A`.
//!
//!    A problem marked [`LinearProblem::stable`](sins_core::LinearProblem::stable) that has an R
//!    skips steps 2 and 3 and solves every support by that QR path; it reports
//!    [`Diagnostic::IllConditioned`] only when the QR's condition estimate is below the tolerance
//!    (where the default would have fallen back too).
//!
//!    Both give a least-squares solution when `Ψ_S` is rank deficient (duplicate or all-zero
//!    columns, fewer rows than terms): QR the basic solution (components beyond the numerical
//!    rank are 0), eigen the minimum-norm one in the equilibrated space. The fallback is reported
//!    as [`Diagnostic::IllConditioned`] with the fallback's own condition estimate.
//!
//! # The switch
//! Cholesky on the normal equations has a normwise relative error of about `ε/rcond` (measured
//! on pose data: 0.02–0.15·ε/rcond₂, with the 1-norm estimate 0.45–0.57 × the true 2-norm
//! rcond₂, as theory allows: rcond₂/k ≤ rcond₁ ≤ rcond₂). STLSQ needs enough of those digits to
//! decide `|φ_j| < λ` as exact arithmetic would, for every coefficient not right at λ. On data
//! shaped like the product's (44 485 rows, positions 1000 ± 500 mm, roll near 0° and near 170°,
//! λ = 10⁻³, degree 2–4 libraries, every support STLSQ visits), Cholesky's largest coefficient
//! error against QR on the materialised Ψ_S was at most `10⁻¹¹/rcond · λ`, while the
//! coefficients nearest to λ sat `5·10⁻³·λ` from it. [`RCOND_TOLERANCE`] = 10⁻⁸ (≈ √ε: Cholesky
//! keeps at least half of the 16 digits) bounds that error by 10⁻³·λ, five times below the
//! closest margin seen; at 10⁻¹⁰ it would reach 10⁻¹·λ, at the old 10⁻¹² (with the diagonal
//! estimate, effectively 10⁻¹⁵) several λ.
//!
//! The paper's degree-2 library stays on Cholesky: its estimate is 8.8·10⁻⁷ on pose data and
//! 6.4·10⁻⁸ with roll near 170° (true 1.7·10⁻⁶ and 1.1·10⁻⁷), where Cholesky's error is below
//! 5·10⁻⁵·λ — QR for every final support would cost a ~30 ms factorisation of `[Ψ | Y]` against
//! a 2.9 ms fit, to change nothing a threshold can see. From degree 3 on, the full support
//! (estimates 10⁻⁹ and below) falls back to QR.
//!
//! The kernel works in the space of a [`ScaledProblem`], so callers that normalise columns get
//! the same kernel on `D·G·D`; mapping back to the user's units is the caller's last step.
//!
//! # Example
//! A solver of another crate can use the kernel as this crate's solvers do: one kernel per
//! problem (it shares its condition estimates and QR factor across targets and supports).
//! ```
//! use ndarray::array;
//! use sins_core::{LinearProblem, NormalEquations};
//! use sins_solvers::linalg::LeastSquares;
//! use sins_solvers::normalize::{Normalization, ScaledProblem};
//!
//! // y = 1 + 2·x exactly, with a second, unused column.
//! let psi = array![[1.0, 0.0, 1.0], [1.0, 1.0, -1.0], [1.0, 2.0, 1.0], [1.0, 3.0, -1.0]];
//! let y = array![[1.0], [3.0], [5.0], [7.0]];
//! let ne = NormalEquations::from_design(psi.view(), y.view())?;
//! let problem = LinearProblem::from_normal(ne, vec![true, false, false])?;
//! let working = ScaledProblem::new(&problem, Normalization::None);
//! let mut kernel = LeastSquares::new(&working);
//! // Target 0 on the support {0, 1}, without ridge.
//! let fit = kernel.solve(0, &[0, 1], 0.0)?;
//! assert!((fit.coef[0] - 1.0).abs() < 1e-12 && (fit.coef[1] - 2.0).abs() < 1e-12);
//! assert!(fit.diagnostic.is_none()); // Cholesky was trusted: no fallback
//! # Ok::<(), sins_core::CoreError>(())
//! ```

mod cholesky;
mod condition;
mod eigen;
mod qr;

use faer::Mat;
use sins_core::{CoreError, Diagnostic, Result};

use crate::normalize::ScaledProblem;
use qr::FactoredSupport;

/// Below this estimated reciprocal condition number of the equilibrated Gram matrix on the
/// support, Cholesky's answer is not trusted and a fallback solves the problem (see
/// [the module documentation](self#the-switch) for the choice).
pub const RCOND_TOLERANCE: f64 = 1e-8;

/// Name of the QR fallback in [`Diagnostic::IllConditioned`].
pub const QR_FALLBACK: &str = "column-pivoted QR on Ψ";

/// Name of the eigen fallback in [`Diagnostic::IllConditioned`].
pub const EIGEN_FALLBACK: &str = "eigen pseudo-inverse";

/// The kernel's answer for one target on one support.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportFit {
    /// `φ_S`, one coefficient per support entry, in the order of the support, in the working
    /// space of the [`ScaledProblem`] (map back with
    /// [`ScaledProblem::to_user_units`](crate::normalize::ScaledProblem::to_user_units)).
    pub coef: Vec<f64>,
    /// `Some(Diagnostic::IllConditioned { .. })` when a fallback replaced Cholesky.
    pub diagnostic: Option<Diagnostic>,
}

/// Checks a ridge parameter: α must be finite and ≥ 0. `name` is the parameter's field name
/// (`"ridge_alpha"`), so the error tells the user what to change.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `name`.
pub fn check_ridge_alpha(name: &'static str, alpha: f64) -> Result<()> {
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

/// The least-squares kernel on one problem, as described in the [module documentation](self).
///
/// It remembers what the targets of one problem share: the supports whose condition estimate
/// passed (the Gram matrix does not depend on the target, and a subset of a passed support
/// passes too, see step 3), and the QR factorisation of the last support that needed the
/// fallback (every target's first STLSQ solve, every OLS solve factor it once).
#[derive(Debug)]
pub struct LeastSquares<'s, 'p, 'a> {
    system: &'s ScaledProblem<'p, 'a>,
    /// Supports (as term masks) with their ridge α that passed the condition estimate.
    well_conditioned: Vec<(f64, Vec<bool>)>,
    factored: Option<FactoredSupport>,
}

impl<'s, 'p, 'a> LeastSquares<'s, 'p, 'a> {
    /// The kernel on `system`.
    pub fn new(system: &'s ScaledProblem<'p, 'a>) -> Self {
        Self {
            system,
            well_conditioned: Vec::new(),
            factored: None,
        }
    }

    /// The problem the kernel solves, in its working space.
    pub fn system(&self) -> &'s ScaledProblem<'p, 'a> {
        self.system
    }

    /// Whether `support` lies inside a support that passed the estimate with the same α.
    fn inside_well_conditioned(&self, support: &[usize], alpha: f64) -> bool {
        self.well_conditioned
            .iter()
            .any(|(a, mask)| *a == alpha && support.iter().all(|&j| mask[j]))
    }

    /// Whether Cholesky's factor `l` of `support`'s system passes the condition estimate (given
    /// `‖A‖₁`); a support that passes is remembered.
    fn passes_estimate(
        &mut self,
        support: &[usize],
        alpha: f64,
        l: &Mat<f64>,
        a_norm: f64,
    ) -> bool {
        if cholesky::reciprocal_condition(l, a_norm) < RCOND_TOLERANCE {
            return false;
        }
        let mut mask = vec![false; self.system.n_terms()];
        for &j in support {
            mask[j] = true;
        }
        self.well_conditioned.push((alpha, mask));
        true
    }

    /// Least squares for target `target` restricted to the terms `support` (indices into the
    /// terms, in any order, without repeats): solves `(G[S,S] + α·I)·φ_S = b[S]` in the working
    /// space of the system.
    ///
    /// An empty support gives an empty coefficient vector. Singular or degenerate systems
    /// (duplicate or zero columns, fewer rows than terms) never panic: they take a fallback and
    /// are reported in [`SupportFit::diagnostic`].
    ///
    /// # Errors
    /// [`CoreError::Numerical`] when the Gram matrix or right-hand side on the support is not
    /// finite (e.g. overflow in Ψ), or a fallback fails.
    ///
    /// # Panics
    /// If `target` or a support index is out of range, or `alpha` is negative — programming
    /// errors of the caller, never user data (parameters are checked by [`check_ridge_alpha`]).
    pub fn solve(&mut self, target: usize, support: &[usize], alpha: f64) -> Result<SupportFit> {
        debug_assert!(alpha >= 0.0, "alpha is checked by the caller");
        let k = support.len();
        if k == 0 {
            return Ok(SupportFit {
                coef: Vec::new(),
                diagnostic: None,
            });
        }
        let system = self.system;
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
        let scaled_gram = || {
            Mat::from_fn(k, k, |r, c| {
                let ridge = if r == c { alpha } else { 0.0 };
                e[r] * (g[(support[r], support[c])] + ridge) * e[c]
            })
        };
        let a = scaled_gram();
        let rhs: Vec<f64> = support
            .iter()
            .zip(&e)
            .map(|(&j, &ej)| ej * b[(j, target)])
            .collect();
        if !rhs.iter().all(|v| v.is_finite())
            || !(0..k).all(|c| a.col_as_slice(c).iter().all(|v| v.is_finite()))
        {
            return Err(CoreError::Numerical(format!(
                "the normal equations of target {target} hold non-finite values (overflow in \
                 the library columns?); scale the inputs or use a lower degree"
            )));
        }
        // A stable problem solves from R whenever it has one: no Cholesky.
        let stable = system.problem().is_stable() && system.r_factor().is_some();
        // Inside a support that passed, rcond₂ is at least that one's (interlacing): no estimate,
        // and no ‖A‖₁ for it (taken before the factorisation overwrites A).
        let inside = self.inside_well_conditioned(support, alpha);
        let a_norm = (stable || !inside).then(|| condition::one_norm(a.as_ref()));
        if !stable && let Some(coef) = self.cholesky(support, alpha, a, a_norm, &rhs, &e) {
            return Ok(SupportFit {
                coef,
                diagnostic: None,
            });
        }

        // Fallback (or the stable path). Each path rebuilds what it needs.
        let a_norm = a_norm.unwrap_or_else(|| condition::one_norm(scaled_gram().as_ref()));
        let (z, rcond, fallback) = match system.r_factor() {
            Some(r) => {
                let factored = match self.factored.take() {
                    Some(f) if f.matches(support, alpha) => f,
                    _ => {
                        let scale: Vec<f64> = support
                            .iter()
                            .zip(&e)
                            .map(|(&j, &ej)| system.scale(j) * ej)
                            .collect();
                        FactoredSupport::new(r, support, &scale, alpha, system.n_rows())
                    }
                };
                let z = factored.solve(r, system.n_terms(), target);
                let rcond = factored.reciprocal_condition(a_norm);
                self.factored = Some(factored);
                (z, rcond, QR_FALLBACK)
            }
            None => {
                let (z, rcond) = eigen::pseudo_solve(scaled_gram(), &rhs)?;
                (z, rcond, EIGEN_FALLBACK)
            }
        };
        // Both solved for the equilibrated columns (QR's are the working space's Ψ·D times E).
        let coef: Vec<f64> = z.iter().zip(&e).map(|(zi, ei)| zi * ei).collect();
        if !coef.iter().all(|v| v.is_finite()) {
            return Err(CoreError::Numerical(format!(
                "the least-squares fallback ({fallback}) of target {target} gave non-finite \
                 coefficients"
            )));
        }
        // The stable path reports only what the fallback would have: a Gram it cannot trust.
        let diagnostic = (!stable || rcond < RCOND_TOLERANCE).then(|| Diagnostic::IllConditioned {
            target,
            reciprocal_condition: rcond,
            fallback: fallback.to_owned(),
        });
        Ok(SupportFit { coef, diagnostic })
    }

    /// Cholesky on the equilibrated system `a` (consumed) of `support`, when it is trusted:
    /// positive pivots, and the condition estimate passes (`a_norm` is `None` inside a support
    /// that passed already). The coefficients are `E·z`.
    fn cholesky(
        &mut self,
        support: &[usize],
        alpha: f64,
        mut a: Mat<f64>,
        a_norm: Option<f64>,
        rhs: &[f64],
        e: &[f64],
    ) -> Option<Vec<f64>> {
        let trusted = cholesky::factor_in_place(a.as_mut())
            && match a_norm {
                None => true,
                Some(norm) => self.passes_estimate(support, alpha, &a, norm),
            };
        if !trusted {
            return None;
        }
        let mut z = rhs.to_vec();
        cholesky::solve_in_place(&a, &mut z);
        let coef: Vec<f64> = z.iter().zip(e).map(|(zi, ei)| zi * ei).collect();
        coef.iter().all(|v| v.is_finite()).then_some(coef)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, array};
    use sins_core::{Features, LinearProblem, NormalEquations, Term};

    /// One solve with a fresh kernel.
    fn solve(
        s: &ScaledProblem<'_, '_>,
        target: usize,
        support: &[usize],
        alpha: f64,
    ) -> Result<SupportFit> {
        LeastSquares::new(s).solve(target, support, alpha)
    }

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
        let fit = solve(&s, 0, &[2, 0], 0.0).unwrap();
        assert!(close(&fit.coef, &[-3.0, 2.0], 1e-13), "{:?}", fit.coef);
        assert!(fit.diagnostic.is_none());
        assert!(solve(&s, 0, &[], 0.0).unwrap().coef.is_empty());
    }

    #[test]
    fn ridge_solves_the_regularised_system() {
        let psi = array![[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]];
        let y = array![[1.0], [0.0], [2.0]];
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        let alpha = 0.7;
        let fit = solve(&s, 0, &[0, 1], alpha).unwrap();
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
        let fit = solve(&s, 0, &support, 0.0).unwrap();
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
            let fit = solve(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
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
        let fit = solve(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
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
        let fit = solve(&s, 0, &[0, 1, 2], 0.0).unwrap();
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
        let fit = solve(&s, 0, &[0, 1], alpha).unwrap();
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

    /// Columns 1, x, x², x³ with x = 1000 + 50·sin(t): full rank, but the equilibrated Gram's
    /// true rcond (from the singular values of the materialised, equilibrated Ψ) is 6·10⁻¹²,
    /// where Cholesky's error (~ε/rcond ≈ 4·10⁻⁵) is far above QR's (~10⁻⁹ here).
    fn offset_cubic() -> (Features, Array2<f64>, Array2<f64>) {
        let f = Features::new(
            (0..4u32)
                .map(|p| match p {
                    0 => Term::Constant,
                    _ => Term::Monomial {
                        factors: vec![(0, p)],
                    },
                })
                .collect(),
            1,
        )
        .unwrap();
        let x = Array2::from_shape_fn((500, 1), |(i, _)| 1000.0 + 50.0 * (i as f64 / 9.0).sin());
        let y = Array2::from_shape_fn((500, 2), |(i, t)| {
            let d = x[(i, 0)] - 1000.0;
            [3.0 + 0.5 * d - 0.02 * d * d + 1e-3 * d * d * d, -d][t] + ((i * 7) % 5) as f64 * 1e-3
        });
        (f, x, y)
    }

    /// The true 2-norm reciprocal condition number of the equilibrated Gram matrix on `support`.
    fn true_rcond(psi: &Array2<f64>, support: &[usize]) -> f64 {
        let norms: Vec<f64> = support
            .iter()
            .map(|&j| psi.column(j).dot(&psi.column(j)).sqrt())
            .collect();
        let a = Mat::from_fn(psi.nrows(), support.len(), |i, c| {
            psi[(i, support[c])] / norms[c]
        });
        let s = a.singular_values().unwrap();
        (s[s.len() - 1] / s[0]).powi(2)
    }

    #[test]
    fn ill_conditioned_support_falls_back_and_matches_qr_on_psi() {
        let (f, x, y) = offset_cubic();
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        let psi = f.eval(x.view()).unwrap();
        let s = ScaledProblem::new(&p, false);
        let all = [0, 1, 2, 3];
        let truth = true_rcond(&psi, &all);
        assert!(truth < 1e-10, "{truth}");
        let mut shared = LeastSquares::new(&s);
        for t in 0..2 {
            let fit = shared.solve(t, &all, 0.0).unwrap();
            let Some(Diagnostic::IllConditioned {
                reciprocal_condition,
                fallback,
                ..
            }) = &fit.diagnostic
            else {
                panic!("expected the QR fallback, got {:?}", fit.diagnostic);
            };
            assert_eq!(fallback, QR_FALLBACK);
            // The estimate (1-norm, from QR's R) brackets the truth within the factor the norms
            // allow (rcond₂/k ≤ rcond₁ ≤ rcond₂) and the estimator's factor 3.
            assert!(
                (truth / 4.0 / 3.0..=truth * 3.0).contains(reciprocal_condition),
                "estimate {reciprocal_condition:e}, truth {truth:e}"
            );
            let reference = qr_reference(&psi, &y, t, &all);
            assert!(
                close(&fit.coef, &reference, 1e-7),
                "{:?} vs {reference:?}",
                fit.coef
            );
            // The second target reuses the first one's factorisation: same answer as a fresh
            // kernel, to the bit.
            assert_eq!(fit, solve(&s, t, &all, 0.0).unwrap());
        }
        // A well-conditioned subset (1, x) stays on Cholesky and is exact to rounding.
        assert!(true_rcond(&psi, &[0, 1]) > 1e-8);
        let fit = solve(&s, 1, &[0, 1], 0.0).unwrap();
        assert!(fit.diagnostic.is_none());
        assert!(close(&fit.coef, &qr_reference(&psi, &y, 1, &[0, 1]), 1e-9));
    }

    #[test]
    fn condition_estimate_is_not_the_diagonal_ratio() {
        // On (1, x, x²) at the offset, the old (min L_ii / max L_ii)² estimate is an order of
        // magnitude above the truth; the Hager–Higham estimate is within the norms' factor of it.
        let (f, x, _) = offset_cubic();
        let psi = f.eval(x.view()).unwrap();
        let support = [0, 1, 2];
        let truth = true_rcond(&psi, &support);
        let g = psi.t().dot(&psi);
        let a = Mat::from_fn(3, 3, |i, j| g[(i, j)] / (g[(i, i)] * g[(j, j)]).sqrt());
        let norm = condition::one_norm(a.as_ref());
        let mut l = a.clone();
        assert!(cholesky::factor_in_place(l.as_mut()));
        let estimate = cholesky::reciprocal_condition(&l, norm);
        let diagonal = (0..3)
            .map(|i| l[(i, i)])
            .fold(f64::INFINITY, f64::min)
            .powi(2)
            / (0..3).map(|i| l[(i, i)]).fold(0.0, f64::max).powi(2);
        assert!(
            diagonal > 10.0 * truth,
            "diagonal {diagonal:e} truth {truth:e}"
        );
        assert!(
            (truth / 9.0..=truth * 3.0).contains(&estimate),
            "estimate {estimate:e} truth {truth:e}"
        );
    }

    /// QR on the materialised Ψ[:, S] for target t (the independent reference).
    fn qr_reference(psi: &Array2<f64>, y: &Array2<f64>, t: usize, support: &[usize]) -> Vec<f64> {
        use faer::linalg::solvers::SolveLstsq;
        let a = Mat::from_fn(psi.nrows(), support.len(), |i, c| psi[(i, support[c])]);
        let b = Mat::from_fn(psi.nrows(), 1, |i, _| y[(i, t)]);
        let z = a.col_piv_qr().solve_lstsq(b);
        (0..support.len()).map(|c| z[(c, 0)]).collect()
    }

    #[test]
    fn non_finite_gram_is_an_error() {
        let psi = array![[1e200, 1.0], [1e200, 2.0]];
        let y = array![[1.0], [2.0]];
        let p = from_design(&psi, &y);
        let s = ScaledProblem::new(&p, false);
        assert!(matches!(
            solve(&s, 0, &[0, 1], 0.0),
            Err(CoreError::Numerical(_))
        ));
    }

    #[test]
    fn alpha_is_checked() {
        assert!(check_ridge_alpha("alpha", 0.0).is_ok());
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let err = check_ridge_alpha("alpha", bad).unwrap_err().to_string();
            assert!(err.contains("`alpha`"), "{err}");
        }
    }
}
