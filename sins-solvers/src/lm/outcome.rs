//! How a run ended: why it stopped ([`LmTermination`]) and what it found ([`LmReport`]).

use argmin::core::{OptimizationResult, State, TerminationReason};
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

use super::{EVAL_COUNT, LevenbergMarquardt, LmError, LmState};

/// Why the iterations stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LmTermination {
    /// The step became small relative to the parameters: `‖δ‖ ≤ xtol·(‖p‖ + xtol)`.
    SmallStep,
    /// The gradient is orthogonal to the residuals up to `gtol`: the largest cosine between `r`
    /// and a column of `J` is at most `gtol` (zero residuals included).
    SmallGradient,
    /// An accepted step decreased the cost by at most `ftol` relative to the cost before it, or
    /// the next step's predicted decrease was at most `ftol_predicted` relative (then the run
    /// stops before that step).
    SmallCostDecrease,
    /// `max_iters` iterations were done without meeting a convergence test.
    MaxIterations,
    /// λ exceeded `lambda_max`: no step of any length along the damped direction decreases the
    /// cost (typically a minimum limited by rounding, or a non-finite region around `p`).
    LambdaOverflow,
    /// The argmin executor stopped the run for its own reason (its `max_iters`, timeout,
    /// interrupt); the text is argmin's.
    Executor(String),
}

impl LmTermination {
    /// True for the three convergence tests (step, gradient, cost decrease).
    pub fn converged(&self) -> bool {
        matches!(
            self,
            Self::SmallStep | Self::SmallGradient | Self::SmallCostDecrease
        )
    }

    /// The argmin termination reason reported through the executor.
    pub(super) fn to_argmin(&self) -> TerminationReason {
        match self {
            Self::MaxIterations => TerminationReason::MaxItersReached,
            Self::Executor(text) => TerminationReason::SolverExit(text.clone()),
            other if other.converged() => TerminationReason::SolverConverged,
            other => TerminationReason::SolverExit(other.to_string()),
        }
    }
}

impl std::fmt::Display for LmTermination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::SmallStep => f.write_str("relative step below xtol"),
            Self::SmallGradient => f.write_str("gradient below gtol"),
            Self::SmallCostDecrease => f.write_str("relative cost decrease below ftol"),
            Self::MaxIterations => f.write_str("maximum number of iterations reached"),
            Self::LambdaOverflow => f.write_str("damping λ exceeded lambda_max"),
            Self::Executor(text) => write!(f, "stopped by the executor: {text}"),
        }
    }
}

/// The outcome of a run, the same whether it went through the executor or [`LevenbergMarquardt::minimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct LmReport<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Final parameters.
    pub param: OVector<f64, D>,
    /// `½‖r‖²` at `param`.
    pub cost: f64,
    /// `JᵀJ` at `param` (for a covariance `σ²·(JᵀJ)⁻¹`).
    pub jtj: OMatrix<f64, D, D>,
    /// `Jᵀr` at `param`.
    pub jtr: OVector<f64, D>,
    /// Iterations done.
    pub iterations: u64,
    /// Evaluations of the normal equations, the initial one included.
    pub evaluations: u64,
    /// Damping at the end.
    pub lambda: f64,
    /// Why the run stopped.
    pub termination: LmTermination,
}

impl<D: Dim> LmReport<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// True if a convergence test stopped the run.
    pub fn converged(&self) -> bool {
        self.termination.converged()
    }

    /// Builds the report of an executor run.
    ///
    /// # Errors
    /// [`LmError::MissingInitialParam`] if the run never initialised its state.
    pub fn from_executor<O>(
        result: OptimizationResult<O, LevenbergMarquardt, LmState<D>>,
    ) -> Result<Self, LmError> {
        let evaluations = result.problem.counts.get(EVAL_COUNT).copied().unwrap_or(0);
        Self::from_state(result.state, &result.solver, evaluations)
    }

    pub(super) fn from_state(
        mut state: LmState<D>,
        solver: &LevenbergMarquardt,
        evaluations: u64,
    ) -> Result<Self, LmError> {
        let termination = match (&solver.status, state.get_termination_reason()) {
            (Some(status), _) => status.clone(),
            (None, Some(reason)) => LmTermination::Executor(reason.text().to_owned()),
            (None, None) => LmTermination::Executor("not terminated".to_owned()),
        };
        Ok(Self {
            cost: state.get_cost(),
            iterations: state.get_iter(),
            param: state.take_param().ok_or(LmError::MissingInitialParam)?,
            jtj: state.take_hessian().ok_or(LmError::MissingInitialParam)?,
            jtr: state.take_gradient().ok_or(LmError::MissingInitialParam)?,
            evaluations,
            lambda: solver.lambda,
            termination,
        })
    }
}
