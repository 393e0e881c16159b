//! The solver interface shared by every sparse-regression algorithm.

use std::fmt;

use ndarray::{Array2, ArrayView1};
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};
use crate::problem::LinearProblem;

/// A sparse-regression algorithm: finds Φ (terms × targets) with `Y ≈ Ψ·Φ`.
///
/// Solvers are configured before they run (their constructors or `check()` reject invalid
/// hyperparameters) and never change their configuration while solving, so one solver value can
/// fit many problems, from many threads.
pub trait Solver: fmt::Debug + Send + Sync {
    /// Short machine name, e.g. `"stlsq"`.
    fn name(&self) -> &'static str;

    /// The configuration as JSON, stored in the model file so a fit can be repeated.
    fn config(&self) -> serde_json::Value;

    /// Solves every target of `problem`.
    ///
    /// # Errors
    /// Only for failures no fallback can mend; conditions a user should know about but that
    /// still give a result (eliminated targets, ill-conditioning) are [`Diagnostic`]s.
    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution>;

    /// Solves target `target` of `problem` alone: the same coefficients, support, iterations
    /// and diagnostics as column `target` of [`Solver::solve`], at the cost of one target.
    ///
    /// The default solves every target and keeps one (correct for any solver, but k times the
    /// work); the solvers of `sins-solvers` override it with a solve of that target only, so a
    /// per-target choice of configuration costs one solve per target.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `target` is not a target of `problem`; otherwise as
    /// [`Solver::solve`].
    fn solve_target(&self, problem: &LinearProblem<'_>, target: usize) -> Result<TargetSolution> {
        check_target(problem, target)?;
        Ok(self.solve(problem)?.target(target))
    }
}

/// [`CoreError::Shape`] unless `target` is one of `problem`'s targets: the check every
/// [`Solver::solve_target`] starts with.
///
/// # Errors
/// [`CoreError::Shape`] naming the target and the number of targets.
pub fn check_target(problem: &LinearProblem<'_>, target: usize) -> Result<()> {
    if target < problem.n_targets() {
        Ok(())
    } else {
        Err(CoreError::Shape(format!(
            "target {target} requested from a problem with {} targets",
            problem.n_targets()
        )))
    }
}

/// What a solver found for one target ([`Solver::solve_target`]): one column of a
/// [`Solution`].
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSolution {
    /// φ of the target, one coefficient per term, in the user's units.
    pub coefficients: Vec<f64>,
    /// Which coefficients are active.
    pub support: Vec<bool>,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the iteration converged before its limit.
    pub converged: bool,
    /// Conditions worth reporting, each naming this target's index in the problem.
    pub diagnostics: Vec<Diagnostic>,
}

/// What a solver found.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Φ, n_terms × n_targets, in the user's units.
    pub coefficients: Array2<f64>,
    /// Which coefficients are active (may include exact zeros a solver kept on purpose).
    pub support: Array2<bool>,
    /// Iterations per target.
    pub iterations: Vec<usize>,
    /// Whether each target's iteration converged before its limit.
    pub converged: Vec<bool>,
    /// Conditions worth reporting that did not prevent a result.
    pub diagnostics: Vec<Diagnostic>,
}

impl Solution {
    /// Assembles the solution of every target from the per-target ones, in the targets' order.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the targets do not all have `n_terms` coefficients and support
    /// entries.
    pub fn from_targets(n_terms: usize, targets: Vec<TargetSolution>) -> Result<Self> {
        let k = targets.len();
        let mut out = Self {
            coefficients: Array2::zeros((n_terms, k)),
            support: Array2::from_elem((n_terms, k), false),
            iterations: Vec::with_capacity(k),
            converged: Vec::with_capacity(k),
            diagnostics: Vec::new(),
        };
        for (t, ts) in targets.into_iter().enumerate() {
            if ts.coefficients.len() != n_terms || ts.support.len() != n_terms {
                return Err(CoreError::Shape(format!(
                    "target {t} has {} coefficients and {} support entries for {n_terms} terms",
                    ts.coefficients.len(),
                    ts.support.len()
                )));
            }
            out.coefficients
                .column_mut(t)
                .assign(&ArrayView1::from(&ts.coefficients));
            out.support
                .column_mut(t)
                .assign(&ArrayView1::from(&ts.support));
            out.iterations.push(ts.iterations);
            out.converged.push(ts.converged);
            out.diagnostics.extend(ts.diagnostics);
        }
        Ok(out)
    }

    /// Column `target` as a [`TargetSolution`], with the diagnostics about that target.
    ///
    /// # Panics
    /// If `target` is not a column of the solution (a programming error; [`check_target`]
    /// checks a user's index against the problem).
    pub fn target(&self, target: usize) -> TargetSolution {
        TargetSolution {
            coefficients: self.coefficients.column(target).to_vec(),
            support: self.support.column(target).to_vec(),
            iterations: self.iterations[target],
            converged: self.converged[target],
            diagnostics: self
                .diagnostics
                .iter()
                .filter(|d| d.target() == target)
                .cloned()
                .collect(),
        }
    }

    /// Number of active coefficients per target.
    pub fn nonzeros(&self) -> Vec<usize> {
        self.support
            .columns()
            .into_iter()
            .map(|c| c.iter().filter(|&&s| s).count())
            .collect()
    }
}

/// A condition a solver reports beside its result.
///
/// New conditions are added as the solvers grow, hence `#[non_exhaustive]`: a `match` needs a
/// wildcard arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Diagnostic {
    /// Thresholding removed every term of a target: its model predicts 0.
    AllTermsEliminated {
        /// Target index.
        target: usize,
        /// Whether the columns were normalised (then normalising is no advice to give).
        #[serde(default)]
        normalized: bool,
        /// The ridge weight α of the fits between thresholds (a large one shrinks every
        /// coefficient under the threshold).
        #[serde(default)]
        ridge_alpha: f64,
    },
    /// The normal equations were too ill-conditioned for Cholesky; a fallback solved them.
    IllConditioned {
        /// Target index.
        target: usize,
        /// Estimated reciprocal condition number of the equilibrated (unit-diagonal) Gram matrix
        /// on the support, in the 1-norm (LAPACK's `dpocon` estimate, from the fallback's QR
        /// factor; 0 when the support is rank deficient; λ_min/λ_max for the eigen fallback).
        reciprocal_condition: f64,
        /// The method used instead.
        fallback: String,
    },
    /// The iteration limit was reached before the solver finished: STLSQ's support was still
    /// changing, or the LASSO's coordinate descent (also Clarabel's fallback and safety net)
    /// had not met its KKT tolerance.
    NotConverged {
        /// Target index.
        target: usize,
        /// Iterations run.
        iterations: usize,
    },
    /// A status reported by an inner solver (e.g. Clarabel's `AlmostSolved`).
    SolverStatus {
        /// Target index.
        target: usize,
        /// The status, as the inner solver names it.
        status: String,
    },
    /// A penalised fit (LASSO, elastic net, ridge) on columns of very different scales without
    /// normalisation: the penalty then depends on the units of the inputs, and terms with small
    /// columns (large coefficients) are shrunk far more than the others. glmnet standardises
    /// the columns by default; scikit-learn asks its users to.
    ScaleDependentPenalty {
        /// Target index.
        target: usize,
        /// Largest over smallest 2-norm of the penalised, nonzero, non-constant columns
        /// (more than [`SCALE_RATIO_LIMIT`]).
        norm_ratio: f64,
        /// The solver's name (`"lasso"`, `"elastic_net"`, `"ridge"`).
        solver: String,
    },
    /// A penalised fit whose α is at or above `alpha_max`, where the penalty sets every
    /// penalised coefficient to zero: the model is its unpenalised terms alone (the mean, with
    /// an intercept).
    PenaltyZeroesEveryTerm {
        /// Target index.
        target: usize,
        /// The α of the fit.
        alpha: f64,
        /// The smallest α at which every penalised coefficient is zero (scikit-learn's
        /// `alpha_max`, in the units the penalty is applied in).
        alpha_max: f64,
    },
    /// On held-out rows the model's mean absolute error is worse than that of the uncorrected
    /// estimate (the target's paired input): applying the model makes the estimate worse.
    WorseThanUncorrected {
        /// Target index.
        target: usize,
        /// The model's validation (or cross-validated) MAE.
        mae: f64,
        /// The uncorrected estimate's MAE on the same rows.
        uncorrected_mae: f64,
        /// Whether the model is in the residual form (it decides what to try).
        residual: bool,
    },
}

/// Above this ratio of the largest to the smallest penalised column norm, a penalised fit
/// without normalisation reports [`Diagnostic::ScaleDependentPenalty`].
pub const SCALE_RATIO_LIMIT: f64 = 1e3;

impl Diagnostic {
    /// The target the diagnostic is about.
    pub fn target(&self) -> usize {
        match self {
            Self::AllTermsEliminated { target, .. }
            | Self::IllConditioned { target, .. }
            | Self::NotConverged { target, .. }
            | Self::SolverStatus { target, .. }
            | Self::ScaleDependentPenalty { target, .. }
            | Self::PenaltyZeroesEveryTerm { target, .. } => *target,
            Self::WorseThanUncorrected { target, .. } => *target,
        }
    }

    /// A sentence for the user, naming the target.
    ///
    /// Parameters are named as the solvers' fields, in backticks (`` `threshold` ``,
    /// `` `normalize` ``), so that a front end can rename them (the `sins` CLI shows its flags).
    pub fn describe(&self, target_names: &[String]) -> String {
        let t = self.target();
        let name = target_names
            .get(t)
            .cloned()
            .unwrap_or_else(|| format!("target {t}"));
        match self {
            Self::AllTermsEliminated {
                normalized,
                ridge_alpha,
                ..
            } => {
                let lower = if *ridge_alpha > 0.0 {
                    "lower `threshold` or `alpha`"
                } else {
                    "lower `threshold`"
                };
                let scale = if *normalized {
                    ""
                } else {
                    ", or set `normalize` if its inputs are on very different scales"
                };
                format!(
                    "{name}: every coefficient fell below the threshold and was eliminated; the \
                     model predicts 0 for it, or in the residual form no correction ({lower}{scale})"
                )
            }
            Self::IllConditioned {
                reciprocal_condition,
                fallback,
                ..
            } => format!(
                "{name}: the normal equations are ill-conditioned (reciprocal condition \
                 {reciprocal_condition:.1e}); solved with {fallback} instead of Cholesky"
            ),
            Self::NotConverged { iterations, .. } => format!(
                "{name}: not converged after {iterations} iterations (STLSQ's support was still \
                 changing, or the LASSO's coordinate descent had not met its tolerance; raise \
                 `max_iter`)"
            ),
            Self::SolverStatus { status, .. } => format!("{name}: solver status {status}"),
            Self::ScaleDependentPenalty {
                norm_ratio, solver, ..
            } => format!(
                "{name}: the {solver} penalty is scale-dependent: the library columns' norms \
                 differ by a factor {norm_ratio:.1e}, so terms are penalised by their units \
                 rather than their importance (set `normalize` to scale the columns first, as \
                 glmnet does by default)"
            ),
            Self::PenaltyZeroesEveryTerm {
                alpha, alpha_max, ..
            } => format!(
                "{name}: `alpha` {} is at or above {} (alpha_max), where the penalty sets every \
                 penalised coefficient to 0: the model is its unpenalised terms alone (lower \
                 `alpha`)",
                crate::numbers::significant(*alpha, 4),
                crate::numbers::significant(*alpha_max, 4),
            ),
            Self::WorseThanUncorrected {
                mae,
                uncorrected_mae,
                residual,
                ..
            } => format!(
                "{name}: the model's held-out MAE {} is worse than the uncorrected estimate's {} \
                 (the paired input taken as is): the model makes the estimate worse; {}",
                crate::numbers::significant(*mae, 6),
                crate::numbers::significant(*uncorrected_mae, 6),
                if *residual {
                    "raise the threshold or α (sins select chooses it by cross-validation and \
                     keeps the uncorrected estimate when no correction helps)"
                } else {
                    "try --residual (fit the correction, which shrinks toward none) and \
                     --normalize"
                }
            ),
        }
    }
}
