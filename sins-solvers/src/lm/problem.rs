//! What the solver asks of a problem: its normal equations at a parameter vector.

use argmin::core::{Error, Jacobian, Operator};
use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector};

use super::LmError;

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
