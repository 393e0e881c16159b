//! The solver's hyperparameters, their validation, and its errors.

use argmin::core::Error;

use super::LevenbergMarquardt;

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
    pub(super) fn from_argmin(err: Error) -> Self {
        err.downcast::<LmError>()
            .unwrap_or_else(LmError::Evaluation)
    }
}

/// Unchecked hyperparameters; [`LmParams::check`] turns them into a solver.
#[derive(Debug, Clone, PartialEq)]
pub struct LmParams {
    /// Initial damping λ0 (> 0).
    pub lambda0: f64,
    /// λ above which the solver gives up with [`LmTermination::LambdaOverflow`](super::LmTermination::LambdaOverflow) (> `lambda0`).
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
    /// current parameters with [`LmTermination::SmallCostDecrease`](super::LmTermination::SmallCostDecrease), saving the confirming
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
