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
mod incremental_cholesky;
mod qr;

use faer::{Mat, MatRef};
use sins_core::{CoreError, Diagnostic, Result};

use crate::normalize::ScaledProblem;
pub(crate) use incremental_cholesky::IncrementalCholesky;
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
    /// The last few trusted Cholesky factors: every target's first solve is on the full
    /// support, whose factor does not depend on the target.
    trusted: Vec<TrustedFactor>,
}

/// A Cholesky factor that passed, with what it was built from.
#[derive(Debug)]
struct TrustedFactor {
    support: Vec<usize>,
    alpha: f64,
    /// The equilibration `E` of the support.
    e: Vec<f64>,
    /// `L` of `E·(G[S,S] + α·I)·E` in the lower triangle.
    l: Mat<f64>,
}

/// How many trusted factors a kernel keeps (the full support's and the latest few).
const TRUSTED_FACTORS: usize = 4;

impl<'s, 'p, 'a> LeastSquares<'s, 'p, 'a> {
    /// The kernel on `system`.
    pub fn new(system: &'s ScaledProblem<'p, 'a>) -> Self {
        Self {
            system,
            well_conditioned: Vec::new(),
            factored: None,
            trusted: Vec::new(),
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
        // A stable problem solves from R whenever it has one: no Cholesky.
        let stable = system.problem().is_stable() && system.r_factor().is_some();
        if !stable && let Some(coef) = self.solve_with_trusted(target, support, alpha)? {
            return Ok(SupportFit {
                coef,
                diagnostic: None,
            });
        }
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
            let mut a = Mat::zeros(k, k);
            for (c, (&jc, &ec)) in support.iter().zip(&e).enumerate() {
                let g_col = g.col(jc).try_as_col_major().map(|col| col.as_slice());
                let column = a.col_as_slice_mut(c);
                for (r, ((v, &jr), &er)) in column.iter_mut().zip(support).zip(&e).enumerate() {
                    let ridge = if r == c { alpha } else { 0.0 };
                    let gv = g_col.map_or_else(|| g[(jr, jc)], |col| col[jr]);
                    *v = er * (gv + ridge) * ec;
                }
            }
            a
        };
        let a = scaled_gram();
        let rhs = equilibrated_rhs(b, target, support, &e);
        if !rhs.iter().all(|v| v.is_finite())
            || !(0..k).all(|c| a.col_as_slice(c).iter().all(|v| v.is_finite()))
        {
            return Err(non_finite_system(target));
        }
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
        let coef = unequilibrated(&z, &e);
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
        let trusted = cholesky::factor_in_place(&mut a)
            && match a_norm {
                None => true,
                Some(norm) => self.passes_estimate(support, alpha, &a, norm),
            };
        if !trusted {
            return None;
        }
        let coef = solve_factor(&a, e, rhs.to_vec());
        if self.trusted.len() == TRUSTED_FACTORS {
            // Keep the first (the full support, shared by every target) and the latest.
            self.trusted.remove(1);
        }
        self.trusted.push(TrustedFactor {
            support: support.to_vec(),
            alpha,
            e: e.to_vec(),
            l: a,
        });
        coef
    }

    /// The coefficients of `support` for `target` from a trusted factor of that support and α
    /// built for an earlier target, if there is one: the same factor the solve would build, so
    /// the same bits. `None` also when they are not finite (the full solve then decides).
    ///
    /// # Errors
    /// [`CoreError::Numerical`] for a non-finite right-hand side, as the full solve.
    fn solve_with_trusted(
        &self,
        target: usize,
        support: &[usize],
        alpha: f64,
    ) -> Result<Option<Vec<f64>>> {
        let Some(f) = self
            .trusted
            .iter()
            .find(|f| f.alpha == alpha && f.support == support)
        else {
            return Ok(None);
        };
        let rhs = equilibrated_rhs(self.system.xty(), target, support, &f.e);
        if !rhs.iter().all(|v| v.is_finite()) {
            return Err(non_finite_system(target));
        }
        Ok(solve_factor(&f.l, &f.e, rhs))
    }
}

/// `E·b[S, target]`, the right-hand side of the equilibrated system of `support`.
fn equilibrated_rhs(b: MatRef<'_, f64>, target: usize, support: &[usize], e: &[f64]) -> Vec<f64> {
    support
        .iter()
        .zip(e)
        .map(|(&j, &ej)| ej * b[(j, target)])
        .collect()
}

/// The coefficients `E·z` of the equilibrated solution `z`.
fn unequilibrated(z: &[f64], e: &[f64]) -> Vec<f64> {
    z.iter().zip(e).map(|(zi, ei)| zi * ei).collect()
}

/// The coefficients from Cholesky's factor `l` of the equilibrated system (equilibration `e`)
/// and its right-hand side `rhs`, when they are finite.
fn solve_factor(l: &Mat<f64>, e: &[f64], mut rhs: Vec<f64>) -> Option<Vec<f64>> {
    cholesky::solve_in_place(l, &mut rhs);
    let coef = unequilibrated(&rhs, e);
    coef.iter().all(|v| v.is_finite()).then_some(coef)
}

/// The error for normal equations of `target` that hold non-finite values.
fn non_finite_system(target: usize) -> CoreError {
    CoreError::Numerical(format!(
        "the normal equations of target {target} hold non-finite values (overflow in the \
         library columns?); scale the inputs or use a lower degree"
    ))
}

#[cfg(test)]
mod tests;
