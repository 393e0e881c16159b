use super::*;
use argmin::core::{Error, Executor, Jacobian, Operator, TerminationReason};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix4, U4, Vector2, Vector4, dvector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Rosenbrock as residuals: r1 = 10(y − x²), r2 = 1 − x; minimum (1, 1) with zero cost.
struct Rosenbrock;

impl Operator for Rosenbrock {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(dvector![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]])
    }
}

impl Jacobian for Rosenbrock {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(DMatrix::from_row_slice(
            2,
            2,
            &[-20.0 * p[0], 10.0, -1.0, 0.0],
        ))
    }
}

/// Brown badly scaled (Moré–Garbow–Hillstrom #4): minimum (1e6, 2e-6) with zero cost.
/// Implemented directly on the fixed dimension 2.
struct BrownBadlyScaled;

impl LeastSquaresProblem<nalgebra::U2> for BrownBadlyScaled {
    fn normal_equations(&self, p: &Vector2<f64>) -> Result<NormalEquations<nalgebra::U2>, Error> {
        let r = nalgebra::Vector3::new(p[0] - 1e6, p[1] - 2e-6, p[0] * p[1] - 2.0);
        let j = nalgebra::Matrix3x2::new(1.0, 0.0, 0.0, 1.0, p[1], p[0]);
        Ok(NormalEquations {
            cost: 0.5 * r.norm_squared(),
            jtj: j.transpose() * j,
            jtr: j.transpose() * r,
        })
    }
}

/// Powell singular (MGH #13): minimum 0 at the origin, where JᵀJ is singular.
struct PowellSingular;

impl LeastSquaresProblem<U4> for PowellSingular {
    fn normal_equations(&self, p: &Vector4<f64>) -> Result<NormalEquations<U4>, Error> {
        let s5 = 5.0_f64.sqrt();
        let s10 = 10.0_f64.sqrt();
        let r = Vector4::new(
            p[0] + 10.0 * p[1],
            s5 * (p[2] - p[3]),
            (p[1] - 2.0 * p[2]).powi(2),
            s10 * (p[0] - p[3]).powi(2),
        );
        let d23 = 2.0 * (p[1] - 2.0 * p[2]);
        let d14 = 2.0 * s10 * (p[0] - p[3]);
        #[rustfmt::skip]
        let j = Matrix4::new(
            1.0, 10.0, 0.0, 0.0,
            0.0, 0.0, s5, -s5,
            0.0, d23, -2.0 * d23, 0.0,
            d14, 0.0, 0.0, -d14,
        );
        Ok(NormalEquations {
            cost: 0.5 * r.norm_squared(),
            jtj: j.transpose() * j,
            jtr: j.transpose() * r,
        })
    }
}

/// r = A·p − b, a linear least-squares problem.
struct Linear {
    a: DMatrix<f64>,
    b: DVector<f64>,
}

impl Operator for Linear {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(&self.a * p - &self.b)
    }
}

impl Jacobian for Linear {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, _p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(self.a.clone())
    }
}

fn tight() -> LevenbergMarquardt {
    LmParams {
        xtol: 1e-15,
        ..LmParams::default()
    }
    .check()
    .unwrap()
}

#[test]
fn rosenbrock_reaches_the_minimum() {
    let report = tight().minimize(&Rosenbrock, dvector![-1.2, 1.0]).unwrap();
    assert!(report.converged(), "{:?}", report.termination);
    assert!((report.param[0] - 1.0).abs() < 1e-8, "{}", report.param);
    assert!((report.param[1] - 1.0).abs() < 1e-8, "{}", report.param);
    assert!(report.cost < 1e-20);
    assert!(report.iterations < 50);
}

#[test]
fn executor_and_direct_runs_are_identical() {
    let solver = tight();
    let direct = solver.minimize(&Rosenbrock, dvector![-1.2, 1.0]).unwrap();
    let result = Executor::new(Rosenbrock, solver)
        .configure(|s| s.param(dvector![-1.2, 1.0]))
        .run()
        .unwrap();
    assert_eq!(
        result.state.get_termination_reason(),
        Some(&TerminationReason::SolverConverged)
    );
    let via_executor = LmReport::from_executor(result).unwrap();
    assert_eq!(direct, via_executor);

    let fixed = LevenbergMarquardt::default();
    let direct = fixed
        .minimize(&PowellSingular, Vector4::new(3.0, -1.0, 0.0, 1.0))
        .unwrap();
    let result = Executor::new(PowellSingular, fixed)
        .configure(|s| s.param(Vector4::new(3.0, -1.0, 0.0, 1.0)))
        .run()
        .unwrap();
    assert_eq!(direct, LmReport::from_executor(result).unwrap());
}

#[test]
fn brown_badly_scaled_reaches_the_minimum() {
    // The unscaled relative step test needs a tight xtol when parameters differ by 1e12.
    let report = tight()
        .minimize(&BrownBadlyScaled, Vector2::new(1.0, 1.0))
        .unwrap();
    assert!(report.converged(), "{:?}", report.termination);
    assert!((report.param[0] - 1e6).abs() < 1e-6, "{}", report.param);
    // JᵀJ has condition ~1e12 here, so the normal equations resolve x2 to ~1e-9 relative.
    assert!((report.param[1] - 2e-6).abs() < 1e-14, "{}", report.param);
    // A few ulps of x1 = 1e6 (ulp 1.2e-10) in r1.
    assert!(report.cost < 1e-16, "{}", report.cost);
}

#[test]
fn powell_singular_reaches_the_minimum() {
    let report = LevenbergMarquardt::default()
        .minimize(&PowellSingular, Vector4::new(3.0, -1.0, 0.0, 1.0))
        .unwrap();
    // JᵀJ is singular at the minimum (rank 2), so convergence is linear and stalls where its
    // null-space part drops below the 1e-16 relative precision of the normal equations:
    // the run ends by the iteration limit, at a cost of rounding size.
    assert_eq!(report.termination, LmTermination::MaxIterations);
    assert!(report.param.norm() < 1e-6, "{}", report.param);
    assert!(report.cost < 1e-25, "{}", report.cost);
}

#[test]
fn linear_least_squares_equals_the_closed_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let a = DMatrix::from_fn(30, 4, |_, _| rng.random_range(-1.0..1.0));
    let b = DVector::from_fn(30, |_, _| rng.random_range(-1.0..1.0));
    let closed = (a.transpose() * &a)
        .cholesky()
        .unwrap()
        .solve(&(a.transpose() * &b));
    let report = LevenbergMarquardt::default()
        .minimize(&Linear { a, b }, DVector::zeros(4))
        .unwrap();
    assert!(report.converged(), "{:?}", report.termination);
    assert!(
        (&report.param - &closed).amax() < 1e-12,
        "{} vs {}",
        report.param,
        closed
    );
    // The reported JᵀJ is the normal matrix, ready for a covariance.
    assert_eq!(report.jtj.shape(), (4, 4));
}

#[test]
fn the_predicted_decrease_test_saves_the_confirming_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let a = DMatrix::from_fn(30, 4, |_, _| rng.random_range(-1.0..1.0));
    let b = DVector::from_fn(30, |_, _| rng.random_range(-1.0..1.0));
    let problem = Linear { a, b };
    let plain = LmParams {
        ftol: 1e-10,
        ..LmParams::default()
    };
    let with_prediction = LmParams {
        ftol_predicted: 1e-12,
        ..plain.clone()
    };
    let full = plain
        .check()
        .unwrap()
        .minimize(&problem, DVector::zeros(4))
        .unwrap();
    let early = with_prediction
        .check()
        .unwrap()
        .minimize(&problem, DVector::zeros(4))
        .unwrap();
    assert_eq!(early.termination, LmTermination::SmallCostDecrease);
    assert!(
        early.evaluations < full.evaluations,
        "{} vs {}",
        early.evaluations,
        full.evaluations
    );
    // The same minimum: the cost within the predicted-decrease tolerance.
    assert!(
        (early.cost - full.cost).abs() <= 1e-12 * full.cost,
        "{} vs {}",
        early.cost,
        full.cost
    );
}

#[test]
fn max_iterations_and_invalid_parameters_are_values() {
    let solver = LmParams {
        max_iters: 2,
        ..LmParams::default()
    }
    .check()
    .unwrap();
    let report = solver.minimize(&Rosenbrock, dvector![-1.2, 1.0]).unwrap();
    assert_eq!(report.termination, LmTermination::MaxIterations);
    assert_eq!(report.iterations, 2);
    assert!(!report.converged());

    let err = LmParams {
        lambda0: -1.0,
        ..LmParams::default()
    }
    .check()
    .unwrap_err();
    assert!(err.to_string().contains("lambda0"), "{err}");

    let err = LevenbergMarquardt::default()
        .minimize(&Rosenbrock, dvector![f64::NAN, 1.0])
        .unwrap_err();
    assert!(matches!(err, LmError::NonFiniteStart), "{err}");
}

#[test]
fn a_start_at_the_minimum_stops_at_once() {
    let report = LevenbergMarquardt::default()
        .minimize(
            &BrownBadlyScaled,
            Matrix2::new(1e6, 0.0, 2e-6, 0.0).column(0).into(),
        )
        .unwrap();
    assert_eq!(report.termination, LmTermination::SmallGradient);
    assert_eq!(report.iterations, 0);
    assert_eq!(report.evaluations, 1);
}
