//! Sequentially thresholded least squares (STLSQ), the paper's solver.
//!
//! # Algorithm (per target, targets independent)
//! 1. Least squares on all terms.
//! 2. A *thresholding pass*: every coefficient with `|φ_j| < λ` is set to zero and leaves the
//!    support (strictly less: a coefficient equal to λ survives, as PySINDy's `>=` test).
//!    - if no coefficient left the support, the support has converged and the current
//!      coefficients — the least-squares solution on it — are the result (a fixed point:
//!      every kept `|φ_j| ≥ λ`);
//!    - if every coefficient left, the target is reported as
//!      [`Diagnostic::AllTermsEliminated`] and its coefficients are zero;
//!    - otherwise least squares is refitted on the remaining support.
//! 3. Step 2 repeats for at most `max_iter` thresholding passes (default 10).
//!
//! If the last pass still changed the support, the refit after it is kept (its coefficients
//! are the least squares on the final support, some possibly below λ) and the target is
//! reported as [`Diagnostic::NotConverged`] — unless thresholding that refit would keep all of
//! it, in which case it is a fixed point after all and counts as converged.
//!
//! **Iterations** ([`Solution::iterations`]) are the thresholding passes run, so
//! `1 ≤ iterations ≤ max_iter`: a fit whose first pass keeps every term reports 1, one that
//! stops changing its support at pass `k` reports `k`, one still changing after the limit
//! reports `max_iter`. This is PySINDy's count (`len(history_) - 1` for a converged `STLSQ`);
//! the least-squares solves are one more than the passes that changed the support (the first
//! solve comes before any pass). Results match Brunton et al.'s `sparsifyDynamics` (one
//! initial solve, then `max_iter` threshold-and-refit loops; stopping once the support is fixed
//! does not change its result) and PySINDy's `STLSQ` with its `unbias` refit.

//! # Options
//! - **ridge α** (default 0): every solve is `(G + αI)φ = b`, the final one included — the
//!   minimiser of `‖y − Ψφ‖² + α‖φ‖²`, PySINDy's scale (its `ridge_regression` is not divided
//!   by m). α applies to every term, the constant included.
//! - **unbias** (default off): after the last pass, refit the final support by least squares
//!   *without* α, as PySINDy's `unbias=True` (its default): with α > 0 the coefficients are then
//!   PySINDy's `STLSQ(alpha=α)`, without it they stay the ridge fixed point. With α = 0 the
//!   refit changes nothing and is skipped.
//! - **normalization** (default none, as the paper, which thresholds in raw units): columns are
//!   scaled to unit 2-norm (PySINDy's `normalize_columns`) or to unit RMS (independent of the
//!   number of rows) by the shared normalisation step ([`crate::normalize`]), and λ and α act
//!   on the scaled coefficients; the result is mapped back to the user's units.
//! - **per-target thresholds**: one λ per target instead of one for all.
//! - **kept terms**: term indices that are never thresholded (the identity terms of a
//!   correction model); they stay in every support, whatever their size.

use serde_json::json;
use sins_core::{
    CoreError, Diagnostic, LinearProblem, Result, Solution, Solver, TargetSolution, check_target,
};

use crate::linalg::{LeastSquares, check_ridge_alpha};
use crate::normalize::{Normalization, ScaledProblem};

/// The paper's threshold λ.
pub const DEFAULT_THRESHOLD: f64 = 0.001;

/// The paper's (and PySINDy's) number of thresholding passes.
pub const DEFAULT_MAX_ITER: usize = 10;

/// The threshold(s) λ.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Thresholds {
    /// One λ for every target.
    Uniform(f64),
    /// One λ per target, in the targets' order.
    PerTarget(Vec<f64>),
}

/// Unchecked STLSQ hyperparameters (linfa style): build with [`StlsqParams::new`] or
/// [`Default`] (the paper's configuration: λ = 0.001, 10 passes, no ridge, no normalisation),
/// adjust with the builder methods, then [`StlsqParams::check`] into a [`Stlsq`] solver.
///
/// ```
/// use sins_solvers::{Normalization, StlsqParams};
/// let stlsq = StlsqParams::new(0.05)
///     .ridge_alpha(0.05)
///     .unbias(true) // PySINDy's STLSQ(threshold=0.05, alpha=0.05)
///     .normalization(Normalization::Rms)
///     .keep(vec![1])
///     .check()
///     .unwrap();
/// assert!(stlsq.unbias());
/// assert!(StlsqParams::new(-1.0).check().is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub struct StlsqParams {
    thresholds: Thresholds,
    max_iter: usize,
    ridge_alpha: f64,
    normalization: Normalization,
    keep: Vec<usize>,
    unbias: bool,
}

impl Default for StlsqParams {
    fn default() -> Self {
        Self::new(DEFAULT_THRESHOLD)
    }
}

impl StlsqParams {
    /// Threshold λ for every target, other options at their defaults.
    pub fn new(threshold: f64) -> Self {
        Self {
            thresholds: Thresholds::Uniform(threshold),
            max_iter: DEFAULT_MAX_ITER,
            ridge_alpha: 0.0,
            normalization: Normalization::None,
            keep: Vec::new(),
            unbias: false,
        }
    }

    /// One threshold λ for every target (replaces per-target thresholds).
    pub fn threshold(mut self, threshold: f64) -> Self {
        self.thresholds = Thresholds::Uniform(threshold);
        self
    }

    /// One threshold per target, in the targets' order; the length is checked against the
    /// problem when solving.
    pub fn per_target_thresholds(mut self, thresholds: Vec<f64>) -> Self {
        self.thresholds = Thresholds::PerTarget(thresholds);
        self
    }

    /// Maximum number of thresholding passes (≥ 1; default 10).
    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.max_iter = max_iter;
        self
    }

    /// Ridge parameter α ≥ 0 of every least-squares solve (default 0): the weight of α‖φ‖²
    /// beside ‖y − Ψφ‖², PySINDy's `alpha`.
    pub fn ridge_alpha(mut self, alpha: f64) -> Self {
        self.ridge_alpha = alpha;
        self
    }

    /// Normalise the library columns to unit 2-norm before solving and thresholding (`true`),
    /// or not (`false`, the default); [`StlsqParams::normalization`] chooses the RMS scaling.
    pub fn normalize(self, normalize: bool) -> Self {
        self.normalization(normalize.into())
    }

    /// How the library columns are scaled before solving and thresholding (default none).
    pub fn normalization(mut self, normalization: Normalization) -> Self {
        self.normalization = normalization;
        self
    }

    /// Terms (indices into the library's terms) that are never thresholded: every target keeps
    /// them. Checked against the problem when solving.
    pub fn keep(mut self, terms: Vec<usize>) -> Self {
        self.keep = terms;
        self
    }

    /// Refit the final support without the ridge term (PySINDy's `unbias`; default off).
    pub fn unbias(mut self, unbias: bool) -> Self {
        self.unbias = unbias;
        self
    }

    /// Validates the parameters.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `threshold` (a λ negative or not finite, or an
    /// empty per-target list), `max_iter` (0) or `ridge_alpha` (negative or not finite).
    pub fn check(self) -> Result<Stlsq> {
        let check_one = |l: f64| {
            if l.is_finite() && l >= 0.0 {
                Ok(())
            } else {
                Err(CoreError::invalid(
                    "threshold",
                    l,
                    "the threshold λ must be a finite number ≥ 0",
                ))
            }
        };
        match &self.thresholds {
            Thresholds::Uniform(l) => check_one(*l)?,
            Thresholds::PerTarget(ls) if ls.is_empty() => {
                return Err(CoreError::invalid(
                    "threshold",
                    "[]",
                    "give one threshold per target",
                ));
            }
            Thresholds::PerTarget(ls) => ls.iter().try_for_each(|&l| check_one(l))?,
        }
        if self.max_iter == 0 {
            return Err(CoreError::invalid(
                "max_iter",
                0,
                "at least 1 thresholding pass is needed",
            ));
        }
        check_ridge_alpha("ridge_alpha", self.ridge_alpha)?;
        Ok(Stlsq { params: self })
    }
}

/// The STLSQ solver with checked parameters (see the [module documentation](self) for the
/// algorithm and the iteration count).
#[derive(Debug, Clone, PartialEq)]
pub struct Stlsq {
    params: StlsqParams,
}

impl Stlsq {
    /// STLSQ with threshold λ and the other options at their defaults.
    ///
    /// # Errors
    /// As [`StlsqParams::check`].
    pub fn new(threshold: f64) -> Result<Self> {
        StlsqParams::new(threshold).check()
    }

    /// The validated parameters.
    pub fn params(&self) -> &StlsqParams {
        &self.params
    }

    /// The threshold(s).
    pub fn thresholds(&self) -> &Thresholds {
        &self.params.thresholds
    }

    /// Maximum number of thresholding passes.
    pub fn max_iter(&self) -> usize {
        self.params.max_iter
    }

    /// Ridge parameter α.
    pub fn ridge_alpha(&self) -> f64 {
        self.params.ridge_alpha
    }

    /// Whether columns are normalised (either way) before thresholding.
    pub fn normalize(&self) -> bool {
        self.params.normalization.is_some()
    }

    /// How columns are scaled before thresholding.
    pub fn normalization(&self) -> Normalization {
        self.params.normalization
    }

    /// The terms that are never thresholded.
    pub fn kept(&self) -> &[usize] {
        &self.params.keep
    }

    /// Whether the final support is refitted without the ridge term.
    pub fn unbias(&self) -> bool {
        self.params.unbias
    }

    /// λ of target `target` of `n_targets`.
    fn threshold_of(&self, target: usize, n_targets: usize) -> Result<f64> {
        match &self.params.thresholds {
            Thresholds::Uniform(l) => Ok(*l),
            Thresholds::PerTarget(ls) if ls.len() == n_targets => Ok(ls[target]),
            Thresholds::PerTarget(ls) => Err(CoreError::invalid(
                "threshold",
                format!("{} values", ls.len()),
                format!("give one threshold per target: the problem has {n_targets} targets"),
            )),
        }
    }

    /// The kept terms as a mask over `n_terms` terms.
    fn kept_mask(&self, n_terms: usize) -> Result<Vec<bool>> {
        kept_mask(&self.params.keep, n_terms)
    }

    /// One target, with a kernel shared by the targets of one problem.
    fn fit_target(
        &self,
        kernel: &mut LeastSquares<'_, '_, '_>,
        kept: &[bool],
        target: usize,
        lambda: f64,
    ) -> Result<TargetSolution> {
        let system = kernel.system();
        let n_terms = system.n_terms();
        let alpha = self.params.ridge_alpha;
        let mut worst_conditioning: Option<Diagnostic> = None;
        let mut fit = |support: &[usize], alpha: f64| -> Result<Vec<f64>> {
            let f = kernel.solve(target, support, alpha)?;
            // One fallback report per target: the worst-conditioned support seen.
            if let Some(d) = f.diagnostic
                && rcond(&d) < worst_conditioning.as_ref().map_or(f64::INFINITY, rcond)
            {
                worst_conditioning = Some(d);
            }
            Ok(f.coef)
        };
        let survivors = |support: &[usize], coef: &[f64]| -> Vec<usize> {
            support
                .iter()
                .zip(coef)
                .filter(|&(&j, c)| kept[j] || c.abs() >= lambda)
                .map(|(&j, _)| j)
                .collect()
        };

        let mut support: Vec<usize> = (0..n_terms).collect();
        let mut coef = fit(&support, alpha)?;
        let mut passes = 0;
        let mut converged = false;
        while passes < self.params.max_iter {
            passes += 1;
            let kept = survivors(&support, &coef);
            if kept.len() == support.len() {
                converged = true;
                break;
            }
            support = kept;
            if support.is_empty() {
                coef.clear();
                break;
            }
            coef = fit(&support, alpha)?;
        }
        let eliminated = support.is_empty();
        // After the last pass's refit: converged if thresholding would keep it all.
        converged = converged || eliminated || survivors(&support, &coef).len() == support.len();
        if self.params.unbias && alpha > 0.0 && !eliminated {
            coef = fit(&support, 0.0)?;
        }

        let mut diagnostics: Vec<Diagnostic> = worst_conditioning.into_iter().collect();
        if eliminated {
            diagnostics.push(Diagnostic::AllTermsEliminated {
                target,
                normalized: self.normalize(),
                ridge_alpha: alpha,
            });
        } else if !converged {
            diagnostics.push(Diagnostic::NotConverged {
                target,
                iterations: passes,
            });
        }
        system.column_to_user_units(&support, &mut coef);
        let mut out = TargetSolution {
            coefficients: vec![0.0; n_terms],
            support: vec![false; n_terms],
            iterations: passes,
            converged,
            diagnostics,
        };
        for (&j, &c) in support.iter().zip(&coef) {
            out.coefficients[j] = c;
            out.support[j] = true;
        }
        Ok(out)
    }
}

/// `terms` as a mask over `n_terms` terms.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `keep` when an index is not a term.
pub(crate) fn kept_mask(terms: &[usize], n_terms: usize) -> Result<Vec<bool>> {
    let mut mask = vec![false; n_terms];
    for &j in terms {
        match mask.get_mut(j) {
            Some(m) => *m = true,
            None => {
                return Err(CoreError::invalid(
                    "keep",
                    j,
                    format!("kept terms are term indices below the library's {n_terms} terms"),
                ));
            }
        }
    }
    Ok(mask)
}

fn rcond(d: &Diagnostic) -> f64 {
    match d {
        Diagnostic::IllConditioned {
            reciprocal_condition,
            ..
        } => *reciprocal_condition,
        _ => f64::INFINITY,
    }
}

impl Solver for Stlsq {
    fn name(&self) -> &'static str {
        "stlsq"
    }

    /// `{"solver", "max_iter", "ridge_alpha", "normalize", "threshold" | "thresholds"}`, and
    /// `"keep"` and `"unbias"` when they are not at their defaults (so a default
    /// configuration's JSON is what it always was).
    fn config(&self) -> serde_json::Value {
        let mut config = json!({
            "solver": self.name(),
            "max_iter": self.params.max_iter,
            "ridge_alpha": self.params.ridge_alpha,
            "normalize": self.params.normalization,
        });
        match &self.params.thresholds {
            Thresholds::Uniform(l) => config["threshold"] = json!(l),
            Thresholds::PerTarget(ls) => config["thresholds"] = json!(ls),
        }
        if !self.params.keep.is_empty() {
            config["keep"] = json!(self.params.keep);
        }
        if self.params.unbias {
            config["unbias"] = json!(true);
        }
        config
    }

    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let system = ScaledProblem::new(problem, self.params.normalization);
        let (n, k) = (system.n_terms(), system.n_targets());
        let kept = self.kept_mask(n)?;
        // One kernel for every target: they share the first, full-support solve's fallback.
        let mut kernel = LeastSquares::new(&system);
        let targets = (0..k)
            .map(|t| self.fit_target(&mut kernel, &kept, t, self.threshold_of(t, k)?))
            .collect::<Result<Vec<_>>>()?;
        Solution::from_targets(n, targets)
    }

    fn solve_target(&self, problem: &LinearProblem<'_>, target: usize) -> Result<TargetSolution> {
        check_target(problem, target)?;
        let lambda = self.threshold_of(target, problem.n_targets())?;
        let system = ScaledProblem::new(problem, self.params.normalization);
        let kept = self.kept_mask(system.n_terms())?;
        self.fit_target(&mut LeastSquares::new(&system), &kept, target, lambda)
    }
}

#[cfg(test)]
mod tests;
