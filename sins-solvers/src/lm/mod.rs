//! Levenberg–Marquardt for nonlinear least squares, as an argmin [`Solver`].
//!
//! argmin 0.11 ships Gauss–Newton and trust-region methods but no Levenberg–Marquardt, so it is
//! written here. The solver minimises the cost `½‖r(p)‖²` by solving the damped normal equations
//!
//! ```text
//! (JᵀJ + λ·D) δ = −Jᵀr,    D = diag(max((JᵀJ)ᵢᵢ, floor))
//! ```
//!
//! (Marquardt's scaling, which makes the step invariant to the units of each parameter), with
//! λ multiplied by 10 after a rejected step and divided by 10 after an accepted one.
//!
//! Problems are anything implementing [`LeastSquaresProblem`], which is generic over the nalgebra
//! dimension of the parameter vector:
//! - every argmin problem with `Operator` (residuals) and `Jacobian` on `DVector<f64>` /
//!   `DMatrix<f64>` implements it for [`Dyn`] automatically;
//! - small problems with a fixed number of parameters (a 6-DoF pose) implement it directly for
//!   `U6` and accumulate `JᵀJ`, `Jᵀr` in stack-allocated matrices, which avoids heap allocation in
//!   the iterations and makes a solve several times faster.
//!
//! Two ways to run it share one implementation of the iteration: the argmin
//! [`Executor`](argmin::core::Executor) (observers, checkpoints, timeouts), and
//! [`LevenbergMarquardt::minimize`], a plain loop for hot paths that calls the same
//! `init` / `next_iter` / `terminate` logic. Both give bit-identical results.
//!
//! Forming `JᵀJ` squares the condition number of `J`: on badly scaled problems the result is
//! resolved to about `1e-16·cond(J)²` relative, which is ample for pose estimation (cond ≈ 1e3
//! after Marquardt scaling) but visible on Brown's badly scaled function.
//!
//! The cost stored in the argmin state is `½‖r‖²` (argmin's Gauss–Newton reports `‖r‖`).
//! The state's `hessian` holds `JᵀJ` at the current parameters and its `gradient` holds `Jᵀr`,
//! so a caller can form a covariance `σ²·(JᵀJ)⁻¹` from the final state.

use argmin::core::{
    Error, IterState, Jacobian, KV, Operator, OptimizationResult, Problem, Solver, State,
    TerminationReason, TerminationStatus,
};
use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector};

/// The argmin state the solver works on: parameters and `Jᵀr` as vectors, `JᵀJ` as the Hessian
/// approximation, cost `½‖r‖²`.
pub type LmState<D> = IterState<OVector<f64, D>, OVector<f64, D>, (), OMatrix<f64, D, D>, (), f64>;

/// Everything Levenberg–Marquardt needs from one evaluation at a parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalEquations<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// `½‖r‖²`. A non-finite cost marks a parameter vector outside the problem's domain; such a
    /// trial step is rejected like one that increases the cost.
    pub cost: f64,
    /// `JᵀJ`, the Gauss–Newton approximation of the Hessian.
    pub jtj: OMatrix<f64, D, D>,
    /// `Jᵀr`, the gradient of the cost.
    pub jtr: OVector<f64, D>,
}

/// A nonlinear least-squares problem, seen through its normal equations.
///
/// Implemented automatically (for `D = Dyn`) by every argmin problem that provides residuals
/// through [`Operator`] and their Jacobian through [`Jacobian`] on nalgebra's `DVector<f64>` /
/// `DMatrix<f64>`. Implement it directly for a fixed dimension (e.g. `U6`) to accumulate the
/// normal equations without forming `J` or allocating.
pub trait LeastSquaresProblem<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Cost, `JᵀJ` and `Jᵀr` at `param`.
    ///
    /// # Errors
    /// Whatever the problem cannot evaluate; the solver stops and passes the error on.
    fn normal_equations(&self, param: &OVector<f64, D>) -> Result<NormalEquations<D>, Error>;
}

impl<O> LeastSquaresProblem<Dyn> for O
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    fn normal_equations(&self, param: &DVector<f64>) -> Result<NormalEquations<Dyn>, Error> {
        let r = self.apply(param)?;
        let j = self.jacobian(param)?;
        if j.nrows() != r.len() || j.ncols() != param.len() {
            return Err(LmError::Shape {
                jacobian: (j.nrows(), j.ncols()),
                residuals: r.len(),
                params: param.len(),
            }
            .into());
        }
        Ok(NormalEquations {
            cost: 0.5 * r.norm_squared(),
            jtj: j.tr_mul(&j),
            jtr: j.tr_mul(&r),
        })
    }
}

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
    fn to_argmin(&self) -> TerminationReason {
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

/// Errors of the Levenberg–Marquardt solver.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LmError {
    /// A hyperparameter is outside its valid range.
    #[error("Levenberg-Marquardt parameter {name} = {value} is invalid: it must be {requirement}")]
    InvalidParameter {
        /// The field of [`LmParams`].
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The argmin state held no initial parameter vector.
    #[error("no initial parameter vector: configure the executor with `state.param(p0)`")]
    MissingInitialParam,
    /// The argmin `Problem` wrapper held no problem (it was taken out before the run).
    #[error("the argmin Problem holds no problem to evaluate")]
    MissingProblem,
    /// The initial parameters or the cost there are NaN or infinite.
    #[error("the initial parameters or the cost at them are not finite; start from a valid point")]
    NonFiniteStart,
    /// The Jacobian's shape does not match the residuals and parameters.
    #[error(
        "the Jacobian is {}×{} but there are {residuals} residuals and {params} parameters",
        jacobian.0,
        jacobian.1
    )]
    Shape {
        /// Rows and columns of the Jacobian returned.
        jacobian: (usize, usize),
        /// Length of the residual vector.
        residuals: usize,
        /// Length of the parameter vector.
        params: usize,
    },
    /// The problem failed to evaluate.
    #[error("evaluating the least-squares problem failed: {0}")]
    Evaluation(Error),
}

impl LmError {
    /// Recovers an `LmError` that went through argmin's error type, wrapping anything else.
    fn from_argmin(err: Error) -> Self {
        err.downcast::<LmError>()
            .unwrap_or_else(LmError::Evaluation)
    }
}

/// Unchecked hyperparameters; [`LmParams::check`] turns them into a solver.
#[derive(Debug, Clone, PartialEq)]
pub struct LmParams {
    /// Initial damping λ0 (> 0).
    pub lambda0: f64,
    /// λ above which the solver gives up with [`LmTermination::LambdaOverflow`] (> `lambda0`).
    pub lambda_max: f64,
    /// Lower bound of λ after repeated ÷10, so that it can recover quickly when a later step
    /// needs damping again (≥ 0, < `lambda0`).
    pub lambda_min: f64,
    /// Relative step tolerance (≥ 0).
    pub xtol: f64,
    /// Gradient tolerance on the cosine between `r` and the columns of `J` (≥ 0).
    pub gtol: f64,
    /// Relative cost-decrease tolerance (≥ 0).
    pub ftol: f64,
    /// Relative *predicted* cost-decrease tolerance (≥ 0; 0 disables the test). Before a trial
    /// step is evaluated, if its decrease predicted by the damped quadratic model,
    /// `−δᵀJᵀr − ½δᵀJᵀJδ`, is at most `ftol_predicted` times the cost, the run stops at the
    /// current parameters with [`LmTermination::SmallCostDecrease`], saving the confirming
    /// evaluation that the `ftol` test needs. Applied only to the first trial of an iteration
    /// and while λ ≤ `lambda0`, where the model is trusted (a step shortened by heavy damping
    /// predicts little for another reason).
    pub ftol_predicted: f64,
    /// Floor of the scaling diagonal relative to its largest entry (> 0), so that a parameter
    /// with a vanishing column of `J` still gets damped instead of making the system singular.
    pub diag_floor: f64,
    /// Maximum number of iterations (each one ends in an accepted step or a termination).
    pub max_iters: u64,
}

impl Default for LmParams {
    fn default() -> Self {
        Self {
            lambda0: 1e-3,
            lambda_max: 1e16,
            lambda_min: 1e-12,
            xtol: 1e-10,
            gtol: 1e-12,
            ftol: 1e-12,
            ftol_predicted: 0.0,
            diag_floor: 1e-12,
            max_iters: 100,
        }
    }
}

impl LmParams {
    /// Validates the hyperparameters.
    ///
    /// # Errors
    /// [`LmError::InvalidParameter`] naming the first invalid field.
    pub fn check(self) -> Result<LevenbergMarquardt, LmError> {
        let invalid = |name, value, requirement| {
            Err(LmError::InvalidParameter {
                name,
                value,
                requirement,
            })
        };
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.lambda0) && self.lambda0 > 0.0) {
            return invalid("lambda0", self.lambda0, "finite and > 0");
        }
        if !(ok(self.lambda_max) && self.lambda_max > self.lambda0) {
            return invalid("lambda_max", self.lambda_max, "finite and > lambda0");
        }
        if !(ok(self.lambda_min) && self.lambda_min < self.lambda0) {
            return invalid("lambda_min", self.lambda_min, "finite, ≥ 0 and < lambda0");
        }
        for (name, value) in [
            ("xtol", self.xtol),
            ("gtol", self.gtol),
            ("ftol", self.ftol),
            ("ftol_predicted", self.ftol_predicted),
        ] {
            if !ok(value) {
                return invalid(name, value, "finite and ≥ 0");
            }
        }
        if !(ok(self.diag_floor) && self.diag_floor > 0.0) {
            return invalid("diag_floor", self.diag_floor, "finite and > 0");
        }
        Ok(LevenbergMarquardt {
            params: self,
            lambda: 0.0,
            status: None,
        })
    }
}

/// The Levenberg–Marquardt solver (build it with [`LmParams::check`] or `default()`).
#[derive(Debug, Clone)]
pub struct LevenbergMarquardt {
    params: LmParams,
    /// Current damping; reset to `lambda0` by `init`.
    lambda: f64,
    /// Set by an iteration that met a stopping test; read by `terminate`.
    status: Option<LmTermination>,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            params: LmParams::default(),
            lambda: 0.0,
            status: None,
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

    fn from_state(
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

/// Key of the evaluation counter in argmin's `Problem::counts`.
const EVAL_COUNT: &str = "normal_equations_count";

impl LevenbergMarquardt {
    /// The hyperparameters.
    pub fn params(&self) -> &LmParams {
        &self.params
    }

    /// Why the last run stopped, if one of the solver's own tests stopped it.
    pub fn termination(&self) -> Option<&LmTermination> {
        self.status.as_ref()
    }

    /// Runs the iterations directly, without the executor's bookkeeping (timer, observers,
    /// checkpoints, Ctrl-C handler). Same iterations and results as an [`Executor`] run.
    ///
    /// [`Executor`]: argmin::core::Executor
    ///
    /// # Errors
    /// [`LmError::NonFiniteStart`] for a non-finite start, or the problem's own error.
    pub fn minimize<O, D>(&self, problem: &O, p0: OVector<f64, D>) -> Result<LmReport<D>, LmError>
    where
        O: LeastSquaresProblem<D>,
        D: Dim,
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let mut solver = self.clone();
        let mut evaluations = 0;
        let mut state = solver
            .start(problem, LmState::new().param(p0), &mut evaluations)
            .map_err(LmError::from_argmin)?;
        // The same sequence as `Executor::run`: update, test, iterate, update, count.
        state.update();
        loop {
            if let TerminationStatus::Terminated(reason) =
                Solver::<O, LmState<D>>::terminate_internal(&mut solver, &state)
            {
                state = state.terminate_with(reason);
                break;
            }
            state = solver
                .iterate(problem, state, &mut evaluations)
                .map_err(LmError::from_argmin)?;
            state.update();
            state.increment_iter();
        }
        LmReport::from_state(state, &solver, evaluations)
    }

    /// Evaluates the start and resets the damping: the body of `init`.
    fn start<O, D>(
        &mut self,
        problem: &O,
        mut state: LmState<D>,
        evaluations: &mut u64,
    ) -> Result<LmState<D>, Error>
    where
        O: LeastSquaresProblem<D>,
        D: Dim,
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let p = state.take_param().ok_or(LmError::MissingInitialParam)?;
        if p.iter().any(|v| !v.is_finite()) {
            return Err(LmError::NonFiniteStart.into());
        }
        let ne = problem.normal_equations(&p)?;
        *evaluations += 1;
        if !ne.cost.is_finite() {
            return Err(LmError::NonFiniteStart.into());
        }
        self.lambda = self.params.lambda0;
        self.status = self
            .gradient_small(&ne.jtj, &ne.jtr, ne.cost)
            .then_some(LmTermination::SmallGradient);
        Ok(state
            .param(p)
            .cost(ne.cost)
            .gradient(ne.jtr)
            .hessian(ne.jtj))
    }

    /// One iteration: damped steps with growing λ until one decreases the cost or a stopping
    /// test is met. The body of `next_iter`.
    fn iterate<O, D>(
        &mut self,
        problem: &O,
        mut state: LmState<D>,
        evaluations: &mut u64,
    ) -> Result<LmState<D>, Error>
    where
        O: LeastSquaresProblem<D>,
        D: Dim,
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let missing = || Error::from(LmError::MissingInitialParam);
        let p = state.take_param().ok_or_else(missing)?;
        let jtj = state.take_hessian().ok_or_else(missing)?;
        let jtr = state.take_gradient().ok_or_else(missing)?;
        let cost = state.get_cost();
        let p_norm = p.norm();
        let mut first_trial = true;
        while self.status.is_none() {
            if let Some(delta) = self.damped_step(&jtj, &jtr) {
                if delta.norm() <= self.params.xtol * (p_norm + self.params.xtol) {
                    self.status = Some(LmTermination::SmallStep);
                    break;
                }
                if first_trial
                    && self.params.ftol_predicted > 0.0
                    && self.lambda <= self.params.lambda0
                {
                    let predicted = -delta.dot(&jtr) - 0.5 * delta.dot(&(&jtj * &delta));
                    if predicted <= self.params.ftol_predicted * cost {
                        self.status = Some(LmTermination::SmallCostDecrease);
                        break;
                    }
                }
                first_trial = false;
                let trial = &p + delta;
                let ne = problem.normal_equations(&trial)?;
                *evaluations += 1;
                if ne.cost < cost {
                    self.lambda = (self.lambda / 10.0).max(self.params.lambda_min);
                    self.status = if cost - ne.cost <= self.params.ftol * cost {
                        Some(LmTermination::SmallCostDecrease)
                    } else if self.gradient_small(&ne.jtj, &ne.jtr, ne.cost) {
                        Some(LmTermination::SmallGradient)
                    } else {
                        None
                    };
                    return Ok(state
                        .param(trial)
                        .cost(ne.cost)
                        .gradient(ne.jtr)
                        .hessian(ne.jtj));
                }
            }
            // Rejected (cost not lower, or non-finite), or the damped system was not positive
            // definite in floating point: more damping shortens the step and makes the system
            // diagonally dominant, which is the fallback for a failed Cholesky factorisation.
            self.lambda *= 10.0;
            if self.lambda > self.params.lambda_max {
                self.status = Some(LmTermination::LambdaOverflow);
            }
        }
        Ok(state.param(p).cost(cost).gradient(jtr).hessian(jtj))
    }

    /// Solves `(JᵀJ + λ·D) δ = −Jᵀr` by Cholesky; `None` if the factorisation fails.
    fn damped_step<D>(
        &self,
        jtj: &OMatrix<f64, D, D>,
        jtr: &OVector<f64, D>,
    ) -> Option<OVector<f64, D>>
    where
        D: Dim,
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let max_diag = jtj.diagonal().iter().fold(0.0_f64, |m, &v| m.max(v));
        let floor = (self.params.diag_floor * max_diag).max(f64::MIN_POSITIVE);
        let mut a = jtj.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += self.lambda * jtj[(i, i)].max(floor);
        }
        let delta = a.cholesky()?.solve(&(-jtr));
        delta.iter().all(|v| v.is_finite()).then_some(delta)
    }

    /// The gradient test: the largest cosine between `r` and a column of `J`,
    /// `|(Jᵀr)ⱼ| / (‖Jⱼ‖·‖r‖)`, is at most `gtol`. Scale-free, unlike a test on `‖Jᵀr‖`.
    fn gradient_small<D>(&self, jtj: &OMatrix<f64, D, D>, jtr: &OVector<f64, D>, cost: f64) -> bool
    where
        D: Dim,
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let r_norm = (2.0 * cost).sqrt();
        if r_norm == 0.0 {
            return true;
        }
        let max_cos = jtr
            .iter()
            .zip(jtj.diagonal().iter())
            .filter(|&(_, &d)| d > 0.0)
            .fold(0.0_f64, |m, (&g, &d)| m.max(g.abs() / (d.sqrt() * r_norm)));
        max_cos <= self.params.gtol
    }
}

impl<O, D> Solver<O, LmState<D>> for LevenbergMarquardt
where
    O: LeastSquaresProblem<D>,
    D: Dim,
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState<D>,
    ) -> Result<(LmState<D>, Option<KV>), Error> {
        let mut evaluations = 0;
        let inner = problem.problem.as_ref().ok_or(LmError::MissingProblem)?;
        let state = self.start(inner, state, &mut evaluations)?;
        *problem.counts.entry(EVAL_COUNT).or_insert(0) += evaluations;
        Ok((state, None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState<D>,
    ) -> Result<(LmState<D>, Option<KV>), Error> {
        let mut evaluations = 0;
        let inner = problem.problem.as_ref().ok_or(LmError::MissingProblem)?;
        let state = self.iterate(inner, state, &mut evaluations)?;
        *problem.counts.entry(EVAL_COUNT).or_insert(0) += evaluations;
        Ok((state, None))
    }

    fn terminate(&mut self, state: &LmState<D>) -> TerminationStatus {
        if self.status.is_none() && state.get_iter() >= self.params.max_iters {
            self.status = Some(LmTermination::MaxIterations);
        }
        match &self.status {
            Some(status) => TerminationStatus::Terminated(status.to_argmin()),
            None => TerminationStatus::NotTerminated,
        }
    }
}

#[cfg(test)]
mod tests;
