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
//!   `DMatrix<f64>` implements it for [`Dyn`](nalgebra::Dyn) automatically;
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

mod outcome;
mod params;
mod problem;

use argmin::core::{Error, IterState, KV, Problem, Solver, State, TerminationStatus};
use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

pub use outcome::{LmReport, LmTermination};
pub use params::{LmError, LmParams};
pub use problem::{LeastSquaresProblem, NormalEquations};

/// The argmin state the solver works on: parameters and `Jᵀr` as vectors, `JᵀJ` as the Hessian
/// approximation, cost `½‖r‖²`.
pub type LmState<D> = IterState<OVector<f64, D>, OVector<f64, D>, (), OMatrix<f64, D, D>, (), f64>;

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
