//! The solver interface shared by every sparse-regression algorithm.

use std::fmt;

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::error::Result;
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Diagnostic {
    /// Thresholding removed every term of a target: its model predicts 0.
    AllTermsEliminated {
        /// Target index.
        target: usize,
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

impl Diagnostic {
    /// The target the diagnostic is about.
    pub fn target(&self) -> usize {
        match self {
            Self::AllTermsEliminated { target }
            | Self::IllConditioned { target, .. }
            | Self::NotConverged { target, .. }
            | Self::SolverStatus { target, .. }
            | Self::WorseThanUncorrected { target, .. } => *target,
        }
    }

    /// A sentence for the user, naming the target.
    pub fn describe(&self, target_names: &[String]) -> String {
        let t = self.target();
        let name = target_names
            .get(t)
            .cloned()
            .unwrap_or_else(|| format!("target {t}"));
        match self {
            Self::AllTermsEliminated { .. } => format!(
                "{name}: every coefficient fell below the threshold and was eliminated; the model \
                 predicts 0 for it (lower --threshold, or use --normalize if its inputs are on \
                 very different scales)"
            ),
            Self::IllConditioned {
                reciprocal_condition,
                fallback,
                ..
            } => format!(
                "{name}: the normal equations are ill-conditioned (reciprocal condition \
                 {reciprocal_condition:.1e}); solved with {fallback} instead of Cholesky"
            ),
            Self::NotConverged { iterations, .. } => format!(
                "{name}: the support was still changing after {iterations} iterations \
                 (raise --max-iter)"
            ),
            Self::SolverStatus { status, .. } => format!("{name}: solver status {status}"),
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
