//! LASSO and elastic net on the Gram form, solved by Clarabel or by coordinate descent.
//!
//! Per target the objective is
//!
//! ```text
//! (1/(2m))·‖y − Ψφ‖² + α·( l1_ratio·Σ_j |φ_j| + (1 − l1_ratio)/2·Σ_j φ_j² ),   j not constant
//! ```
//!
//! scikit-learn's `Lasso`/`ElasticNet` convention: the constant term (the intercept) is not
//! penalised; `l1_ratio = 1` is the LASSO, `l1_ratio = 0` ridge with weight α. Kept terms
//! ([`LassoParams::keep`]) are not penalised either: they are eliminated exactly, as the
//! intercept.
//!
//! Without normalisation the penalty depends on the units of the columns: a fit whose
//! penalised columns' norms differ by more than [`sins_core::SCALE_RATIO_LIMIT`] reports
//! [`Diagnostic::ScaleDependentPenalty`] (glmnet standardises by default; scikit-learn asks
//! its users to).
//!
//! Both algorithms solve the same reduced problem (`reduced.rs`), built once per
//! [`LinearProblem`] from the normal equations alone (no pass over the data):
//! 1. the unpenalised columns are eliminated exactly — for the intercept that is centring, as
//!    scikit-learn does, from centred second moments accumulated about the block means (raw
//!    moments minus squared means would cancel catastrophically at offsets of 1000 mm);
//! 2. the remaining columns are scaled to unit variance (θ_j = φ_j/s_j), so the problem handed
//!    to the inner solver is well scaled whatever the units of the inputs (mm and mm² side by
//!    side would otherwise make the interior point's tolerances and the coordinate-descent
//!    stopping rule meaningless). The penalty is carried over exactly (weights α·s_j), so this is
//!    a change of variables, not a change of the problem.
//!
//! Both solvers finish with the same exact *active-set polish* (a feature-sign search, see
//! `active_set.rs`): from the point they reached it repairs the sign pattern and solves the KKT
//! conditions on it directly, and the result is kept only when it verifies every KKT condition.
//! This is why Clarabel and coordinate descent agree to rounding error, why Clarabel's
//! interior-point "zeros" (≈1e-10) become exact zeros, and why coordinate descent need not crawl
//! through the thousands of sweeps an ill-conditioned raw-unit Gram matrix would cost it.

mod active_set;
mod clarabel;
mod coordinate_descent;
mod reduced;
mod workspace;

use std::cell::OnceCell;

use faer::Mat;
use serde::{Deserialize, Serialize};
use sins_core::{
    CoreError, Diagnostic, LinearProblem, Result, Solution, Solver, TargetSolution, check_target,
};

use crate::linalg;
use crate::normalize::{Normalization, ScaledProblem, scale_warning};
use crate::stlsq::kept_mask;

pub(crate) use coordinate_descent::{CdControl, WarmStart};
pub(crate) use reduced::Reduced;
use workspace::Workspace;

/// The algorithm that solves the (reduced, scaled) problem of each target.
///
/// Both give the same coefficients (the shared active-set polish solves the final sign pattern
/// exactly); coordinate descent, the default, is about twenty times faster on the paper's
/// workload (70–100 µs against ~2 ms for 6 targets of 27 free terms) and warm-starts along a
/// path, which an interior point cannot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum LassoMethod {
    /// Clarabel's interior-point method on the quadratic program
    /// `z = [θ; t]`, `−t ≤ θ ≤ t`, cost `½θᵀQθ − cᵀθ + Σ w_j t_j`: an independent second
    /// algorithm for the same problem.
    Clarabel,
    /// Cyclic coordinate descent with covariance updates (cost per sweep independent of m),
    /// strong-rule screening and warm starts.
    #[default]
    CoordinateDescent,
}

/// Tolerances of the Clarabel interior-point solver.
///
/// The interior point only has to locate the solution's sign pattern: the exact active-set finish
/// ([`Lasso`]'s module documentation) then solves that pattern to rounding error, so the
/// defaults (1e-6) give the same coefficients as tighter ones in about half the iterations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClarabelOptions {
    /// Absolute duality-gap tolerance (Clarabel's `tol_gap_abs`).
    pub eps_abs: f64,
    /// Relative duality-gap and feasibility tolerance (`tol_gap_rel`, `tol_feas`).
    pub eps_rel: f64,
    /// Interior-point iteration limit.
    pub max_iter: u32,
}

impl Default for ClarabelOptions {
    fn default() -> Self {
        Self {
            eps_abs: 1e-6,
            eps_rel: 1e-6,
            max_iter: 200,
        }
    }
}

/// Unchecked LASSO / elastic-net hyperparameters; [`LassoParams::check`] turns them into a
/// [`Lasso`] solver.
///
/// ```
/// use sins_solvers::{LassoMethod, LassoParams};
/// let lasso = LassoParams::new(0.01).method(LassoMethod::CoordinateDescent).check().unwrap();
/// assert_eq!(lasso.params().alpha, 0.01);
/// assert!(LassoParams::new(-1.0).check().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[must_use]
pub struct LassoParams {
    /// Penalty weight α ≥ 0.
    pub alpha: f64,
    /// Share of the L1 penalty in [0, 1]: 1 = LASSO, 0 = ridge.
    pub l1_ratio: f64,
    /// The inner algorithm.
    pub method: LassoMethod,
    /// Refit the selected support by unpenalised least squares (removes the LASSO's shrinkage).
    pub unbias: bool,
    /// Penalise the coefficients of scaled columns (through the shared normalisation step):
    /// with [`Normalization::L2`] (PySINDy's `normalize_columns`; `true` in JSON) the penalty on
    /// term j becomes α·‖ψ_j‖₂·|φ_j|, with [`Normalization::Rms`] α·rms(ψ_j)·|φ_j|.
    /// Coefficients are reported in the data's units either way.
    pub normalize: Normalization,
    /// Terms (indices into the library's terms) that are not penalised, as the intercept is.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keep: Vec<usize>,
    /// Coordinate-descent stopping tolerance: the largest violation of the KKT conditions,
    /// relative to the target's standard deviation.
    pub tol: f64,
    /// Coordinate-descent sweep limit.
    pub max_iter: usize,
    /// Clarabel's tolerances.
    pub clarabel: ClarabelOptions,
    /// Interior-point solutions are never exactly sparse: a coefficient of a standardised column
    /// whose magnitude is at most `zero_tol` × the target's standard deviation is set to zero
    /// before the active-set polish. Coordinate descent gives exact zeros and ignores it.
    pub zero_tol: f64,
}

impl Default for LassoParams {
    fn default() -> Self {
        Self::new(1.0)
    }
}

impl LassoParams {
    /// LASSO with penalty `alpha` and the default options (coordinate descent, no unbias).
    pub fn new(alpha: f64) -> Self {
        Self {
            alpha,
            l1_ratio: 1.0,
            method: LassoMethod::default(),
            unbias: false,
            normalize: Normalization::None,
            keep: Vec::new(),
            tol: 1e-9,
            max_iter: 100_000,
            clarabel: ClarabelOptions::default(),
            zero_tol: 1e-7,
        }
    }

    /// Sets α.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// Sets the L1 share (elastic net for values below 1).
    pub fn l1_ratio(mut self, l1_ratio: f64) -> Self {
        self.l1_ratio = l1_ratio;
        self
    }

    /// Sets the algorithm.
    pub fn method(mut self, method: LassoMethod) -> Self {
        self.method = method;
        self
    }

    /// Enables or disables the least-squares refit on the selected support.
    pub fn unbias(mut self, unbias: bool) -> Self {
        self.unbias = unbias;
        self
    }

    /// Enables (2-norm) or disables column normalisation.
    pub fn normalize(self, normalize: bool) -> Self {
        self.normalization(normalize.into())
    }

    /// Sets how the columns are scaled before they are penalised.
    pub fn normalization(mut self, normalization: Normalization) -> Self {
        self.normalize = normalization;
        self
    }

    /// Sets the terms that are never penalised (term indices; checked when solving).
    pub fn keep(mut self, terms: Vec<usize>) -> Self {
        self.keep = terms;
        self
    }

    /// `"elastic_net"` below an L1 share of 1, else `"lasso"`.
    pub(crate) fn solver_name(&self) -> &'static str {
        if self.l1_ratio < 1.0 {
            "elastic_net"
        } else {
            "lasso"
        }
    }

    /// The unpenalised terms of `problem`: its constant terms and the kept ones.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `keep` for an index that is not a term.
    pub(crate) fn unpenalised(&self, problem: &LinearProblem<'_>) -> Result<Vec<bool>> {
        let mut mask = kept_mask(&self.keep, problem.n_terms())?;
        for (m, &c) in mask.iter_mut().zip(problem.constant_terms()) {
            *m |= c;
        }
        Ok(mask)
    }

    /// Sets the coordinate-descent tolerance.
    pub fn tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }

    /// Sets the coordinate-descent sweep limit.
    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.max_iter = max_iter;
        self
    }

    /// Sets Clarabel's tolerances.
    pub fn clarabel(mut self, options: ClarabelOptions) -> Self {
        self.clarabel = options;
        self
    }

    /// Validates every hyperparameter.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first parameter out of range.
    pub fn check(self) -> Result<Lasso> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(CoreError::invalid(
                "alpha",
                self.alpha,
                "must be a finite number ≥ 0 (the LASSO penalty weight)",
            ));
        }
        if !(self.l1_ratio.is_finite() && (0.0..=1.0).contains(&self.l1_ratio)) {
            return Err(CoreError::invalid(
                "l1_ratio",
                self.l1_ratio,
                "must lie in [0, 1]: 1 is the LASSO, 0 ridge",
            ));
        }
        if !positive(self.tol) {
            return Err(CoreError::invalid(
                "tol",
                self.tol,
                "must be a finite number > 0",
            ));
        }
        if self.max_iter == 0 {
            return Err(CoreError::invalid("max_iter", 0, "must be at least 1"));
        }
        let c = &self.clarabel;
        if !positive(c.eps_abs) || !positive(c.eps_rel) {
            return Err(CoreError::invalid(
                "clarabel",
                format!("abs {} rel {}", c.eps_abs, c.eps_rel),
                "Clarabel's tolerances must be finite numbers > 0",
            ));
        }
        if c.max_iter == 0 {
            return Err(CoreError::invalid("clarabel", 0, "must be at least 1"));
        }
        if !(self.zero_tol.is_finite() && self.zero_tol >= 0.0) {
            return Err(CoreError::invalid(
                "zero_tol",
                self.zero_tol,
                "must be a finite number ≥ 0",
            ));
        }
        Ok(Lasso { params: self })
    }
}

/// The LASSO / elastic-net solver (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Lasso {
    params: LassoParams,
}

impl Lasso {
    /// The validated hyperparameters.
    pub fn params(&self) -> &LassoParams {
        &self.params
    }
}

impl Solver for Lasso {
    fn name(&self) -> &'static str {
        self.params.solver_name()
    }

    fn config(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).unwrap_or(serde_json::Value::Null)
    }

    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let reduced = Reduced::of(problem, &self.params)?;
        let mut warm = reduced.cold_starts(problem.n_targets());
        reduced.solve_all(problem, &self.params, &mut warm)
    }

    fn solve_target(&self, problem: &LinearProblem<'_>, target: usize) -> Result<TargetSolution> {
        check_target(problem, target)?;
        let reduced = Reduced::of(problem, &self.params)?;
        let mut warm = reduced.cold_starts(1).remove(0);
        let working = ScaledProblem::new(problem, self.params.normalize);
        let mut solve = TargetSolve::new(&reduced, &working, &self.params)?;
        solve.run(target, &mut warm)
    }
}

/// One target's warm start along a path: its last θ, and the α it is the solution at (when its
/// solve converged), which lets coordinate descent screen by the sequential strong rule.
#[derive(Debug, Clone)]
pub(crate) struct Warm {
    theta: Vec<f64>,
    solves: Option<f64>,
}

/// What every target's solve at one α shares: the penalty weights, the unbias kernel, the
/// scratch space — built once per [`Reduced::solve_all`], not once per target.
struct TargetSolve<'r, 's, 'p, 'a> {
    reduced: &'r Reduced,
    params: &'r LassoParams,
    /// λ_j = α·l1_ratio·s_j and μ_j = α·(1 − l1_ratio)·s_j² of the free coordinates.
    lambda: Vec<f64>,
    mu: Vec<f64>,
    penalised: Vec<bool>,
    /// The factor of the whole free system, shared by the targets (see `Subproblem::whole`).
    whole: OnceCell<Option<linalg::IncrementalCholesky>>,
    kernel: linalg::LeastSquares<'s, 'p, 'a>,
    workspace: Workspace,
}

impl<'r, 's, 'p, 'a> TargetSolve<'r, 's, 'p, 'a> {
    /// The shared state of `params` on `reduced`, `working` the problem in the LASSO's working
    /// space (for the unbias refits and the scale warning).
    fn new(
        reduced: &'r Reduced,
        working: &'s ScaledProblem<'p, 'a>,
        params: &'r LassoParams,
    ) -> Result<Self> {
        let l1 = params.alpha * params.l1_ratio;
        let l2 = params.alpha * (1.0 - params.l1_ratio);
        let penalised = params
            .unpenalised(working.problem())?
            .into_iter()
            .map(|u| !u)
            .collect();
        Ok(Self {
            reduced,
            params,
            lambda: reduced.scale.iter().map(|s| l1 * s).collect(),
            mu: reduced.scale.iter().map(|s| l2 * s * s).collect(),
            penalised,
            whole: OnceCell::new(),
            kernel: linalg::LeastSquares::new(working),
            workspace: Workspace::new(reduced.n_free()),
        })
    }

    /// Solves target `t`, starting from and updating its warm start.
    fn run(&mut self, t: usize, warm: &mut Warm) -> Result<TargetSolution> {
        let (reduced, params) = (self.reduced, self.params);
        let sub = reduced.target(t, params, &self.lambda, &self.mu, &self.whole);
        let theta = &mut warm.theta;
        let outcome = match params.method {
            LassoMethod::CoordinateDescent => {
                let start = match warm.solves {
                    _ if theta.iter().all(|&v| v == 0.0) => WarmStart::SolutionAt {
                        ratio: sub.zero_solution_ratio(),
                    },
                    Some(previous) if previous >= params.alpha && params.alpha > 0.0 => {
                        WarmStart::SolutionAt {
                            ratio: previous / params.alpha,
                        }
                    }
                    _ => WarmStart::Unknown,
                };
                sub.coordinate_descent(theta, start, &mut self.workspace)
            }
            LassoMethod::Clarabel => sub.clarabel(
                theta,
                &params.clarabel,
                params.zero_tol,
                &mut self.workspace,
            ),
        };
        warm.solves = outcome.converged.then_some(params.alpha);
        let mut diagnostics = Vec::new();
        if let Some(status) = outcome.status {
            diagnostics.push(Diagnostic::SolverStatus { target: t, status });
        }
        // Either method can end unconverged (Clarabel through its coordinate-descent fallback
        // or safety net): the status above says what happened, this that it did not finish.
        if !outcome.converged {
            diagnostics.push(Diagnostic::NotConverged {
                target: t,
                iterations: outcome.iterations,
            });
        }
        if params.alpha > 0.0 {
            diagnostics.extend(scale_warning(
                self.kernel.system().problem(),
                params.normalize,
                &self.penalised,
                params.solver_name(),
                t,
            ));
            diagnostics.extend(reduced.zeroed(t, params.alpha, params.l1_ratio, theta));
        }
        let mut out = reduced.write_target(t, theta);
        out.iterations = outcome.iterations;
        out.converged = outcome.converged;
        out.diagnostics = diagnostics;
        if params.unbias {
            unbias(&mut self.kernel, t, &mut out)?;
        }
        Ok(out)
    }
}

impl Reduced {
    /// The reduced problem of `params` on `problem`: its normalisation, with the constant and
    /// the kept terms unpenalised.
    ///
    /// # Errors
    /// As [`Reduced::new`], or a kept term that is not a term.
    pub(crate) fn of(problem: &LinearProblem<'_>, params: &LassoParams) -> Result<Self> {
        Reduced::new(problem, params.normalize, &params.unpenalised(problem)?)
    }

    /// Number of free (penalised) coordinates: the length of a warm start.
    pub(crate) fn n_free(&self) -> usize {
        self.free.len()
    }

    /// Cold starts (θ = 0) for `k` targets.
    pub(crate) fn cold_starts(&self, k: usize) -> Vec<Warm> {
        vec![
            Warm {
                theta: vec![0.0; self.n_free()],
                solves: None,
            };
            k
        ]
    }

    /// Solves every target at `params`, starting from and updating `warm` (one per target).
    pub(crate) fn solve_all(
        &self,
        problem: &LinearProblem<'_>,
        params: &LassoParams,
        warm: &mut [Warm],
    ) -> Result<Solution> {
        let working = ScaledProblem::new(problem, params.normalize);
        let mut solve = TargetSolve::new(self, &working, params)?;
        let targets = warm
            .iter_mut()
            .enumerate()
            .map(|(t, w)| solve.run(t, w))
            .collect::<Result<Vec<_>>>()?;
        Solution::from_targets(self.n_terms, targets)
    }

    /// The subproblem of target `t` with the penalty weights `lambda` and `mu`, sharing the
    /// factor `whole` of the whole free system with the other targets.
    fn target<'s>(
        &'s self,
        t: usize,
        params: &LassoParams,
        lambda: &'s [f64],
        mu: &'s [f64],
        whole: &'s OnceCell<Option<linalg::IncrementalCholesky>>,
    ) -> Subproblem<'s> {
        let y_scale = self.y_scale[t];
        Subproblem {
            q: &self.q,
            c: self.c.col_as_slice(t),
            lambda,
            mu,
            whole,
            control: CdControl {
                tol: params.tol * y_scale,
                max_sweeps: params.max_iter,
            },
            y_scale,
        }
    }

    /// Maps θ of target `t` back to φ in the user's units (iterations and diagnostics left
    /// empty).
    fn write_target(&self, t: usize, theta: &[f64]) -> TargetSolution {
        let mut out = TargetSolution {
            coefficients: vec![0.0; self.n_terms],
            support: vec![false; self.n_terms],
            iterations: 0,
            converged: false,
            diagnostics: Vec::new(),
        };
        for (i, &j) in self.free.iter().enumerate() {
            out.coefficients[j] = self.user_units[j] * self.scale[i] * theta[i];
            out.support[j] = theta[i] != 0.0;
        }
        for (r, &u) in self.unpen.iter().enumerate() {
            let mut v = self.base[(r, t)];
            for (i, th) in theta.iter().enumerate() {
                v -= self.h[(r, i)] * th;
            }
            out.coefficients[u] = self.user_units[u] * v;
            // The intercept and the kept terms are fitted, not selected: always in the model.
            out.support[u] = true;
        }
        out
    }
}

/// Replaces target `t`'s coefficients by the least-squares fit on its support (the shared
/// kernel, in the same working space as the LASSO), keeping the support.
fn unbias(
    kernel: &mut linalg::LeastSquares<'_, '_, '_>,
    t: usize,
    out: &mut TargetSolution,
) -> Result<()> {
    let support: Vec<usize> = (0..out.support.len()).filter(|&j| out.support[j]).collect();
    let mut fit = kernel.solve(t, &support, 0.0)?;
    kernel
        .system()
        .column_to_user_units(&support, &mut fit.coef);
    out.coefficients.iter_mut().for_each(|c| *c = 0.0);
    for (&j, &c) in support.iter().zip(&fit.coef) {
        out.coefficients[j] = c;
    }
    out.diagnostics.extend(fit.diagnostic);
    Ok(())
}

/// One target's reduced problem at one α.
pub(crate) struct Subproblem<'a> {
    q: &'a Mat<f64>,
    c: &'a [f64],
    lambda: &'a [f64],
    mu: &'a [f64],
    /// The Cholesky factor of `Q + diag μ` (`None`: not positive definite), computed on first
    /// use and shared by every target at this α.
    whole: &'a OnceCell<Option<linalg::IncrementalCholesky>>,
    control: CdControl,
    y_scale: f64,
}

/// How an inner solve ended.
pub(crate) struct Outcome {
    iterations: usize,
    converged: bool,
    /// A status worth reporting (Clarabel's, or a fallback).
    status: Option<String>,
}

#[cfg(test)]
mod tests;
