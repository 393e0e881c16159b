//! The solver equivalence suite: Clarabel LASSO = coordinate-descent LASSO, LASSO α → 0 = OLS,
//! KKT conditions, STLSQ λ = 0 = OLS, invariances, and a closed-form scikit-learn-style check.
//!
//! Problems are random but seeded (proptest chooses the seed), well conditioned, with an
//! intercept column; case counts are modest so the suite stays fast in `--release`.

use ndarray::{Array2, Axis, s};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sins_core::{LinearProblem, NormalEquations, Solution, Solver};
use sins_solvers::{LassoMethod, LassoParams, Ols, Stlsq, StlsqParams};

/// A random design: column 0 is the constant, the others Gaussian with random means and scales;
/// y = Ψβ + noise with a sparse β, two targets.
struct Case {
    psi: Array2<f64>,
    y: Array2<f64>,
}

fn case(seed: u64, n: usize, m: usize) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut psi = Array2::<f64>::zeros((m, n));
    psi.column_mut(0).fill(1.0);
    for j in 1..n {
        let (mu, sd) = (rng.random_range(-2.0..2.0), rng.random_range(0.5..2.0));
        for i in 0..m {
            psi[(i, j)] = mu + sd * normal.sample(&mut rng);
        }
    }
    let mut beta = Array2::<f64>::zeros((n, 2));
    for t in 0..2 {
        beta[(0, t)] = rng.random_range(-3.0..3.0);
        for j in 1..n {
            if rng.random_bool(0.5) {
                beta[(j, t)] =
                    rng.random_range(1.0..3.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            }
        }
    }
    let mut y = psi.dot(&beta);
    y.mapv_inplace(|v| v + 0.3 * normal.sample(&mut rng));
    Case { psi, y }
}

fn problem(c: &Case) -> LinearProblem<'static> {
    let ne = NormalEquations::from_design(c.psi.view(), c.y.view()).unwrap();
    let constant = (0..c.psi.ncols()).map(|j| j == 0).collect();
    LinearProblem::from_normal(ne, constant).unwrap()
}

/// Ψᵀ(y − Ψφ)/m per term and target.
fn correlations(c: &Case, coef: &Array2<f64>) -> Array2<f64> {
    let r = &c.y - &c.psi.dot(coef);
    c.psi.t().dot(&r) / c.psi.nrows() as f64
}

/// max_j |Ψ_jᵀ(y − ȳ)|/m over the penalised columns, per target.
fn alpha_max(c: &Case) -> Vec<f64> {
    let centred = &c.y - &c.y.mean_axis(Axis(0)).unwrap();
    let g = c.psi.t().dot(&centred) / c.psi.nrows() as f64;
    (0..c.y.ncols())
        .map(|t| {
            g.slice(s![1.., t])
                .iter()
                .fold(0.0_f64, |a, v| a.max(v.abs()))
        })
        .collect()
}

fn lasso(alpha: f64, method: LassoMethod) -> LassoParams {
    LassoParams::new(alpha).method(method)
}

fn solve(params: LassoParams, p: &LinearProblem<'_>) -> Solution {
    params.check().unwrap().solve(p).unwrap()
}

fn assert_close(a: &Array2<f64>, b: &Array2<f64>, tol: f64, what: &str) {
    for ((i, x), y) in a.indexed_iter().zip(b.iter()) {
        assert!(
            (x - y).abs() <= tol * (1.0 + y.abs()),
            "{what}: {i:?}: {x} vs {y}"
        );
    }
}

/// The KKT conditions of the elastic net at `alpha`, `l1_ratio`.
fn assert_kkt(c: &Case, sol: &Solution, alpha: f64, l1_ratio: f64) {
    let g = correlations(c, &sol.coefficients);
    let tol = 1e-7 * (1.0 + alpha);
    for t in 0..c.y.ncols() {
        assert!(g[(0, t)].abs() <= tol, "intercept: Ψ₀ᵀr/m = {}", g[(0, t)]);
        for j in 1..c.psi.ncols() {
            let phi = sol.coefficients[(j, t)];
            if phi == 0.0 {
                assert!(!sol.support[(j, t)]);
                assert!(
                    g[(j, t)].abs() <= alpha * l1_ratio + tol,
                    "zero {j}: |g| = {} > α",
                    g[(j, t)]
                );
            } else {
                let want = alpha * l1_ratio * phi.signum() + alpha * (1.0 - l1_ratio) * phi;
                assert!(
                    (g[(j, t)] - want).abs() <= tol,
                    "nonzero {j} target {t}: g = {}, want {want}",
                    g[(j, t)]
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn clarabel_equals_coordinate_descent_and_both_satisfy_kkt(
        seed in any::<u64>(), n in 3usize..10, frac in 0.01f64..0.6, l1 in prop::sample::select(vec![1.0, 0.5]),
    ) {
        let c = case(seed, n, 200);
        let p = problem(&c);
        let alpha = frac * alpha_max(&c).iter().copied().fold(f64::INFINITY, f64::min);
        let cl = solve(lasso(alpha, LassoMethod::Clarabel).l1_ratio(l1), &p);
        let cd = solve(lasso(alpha, LassoMethod::CoordinateDescent).l1_ratio(l1), &p);
        assert_kkt(&c, &cd, alpha, l1);
        assert_kkt(&c, &cl, alpha, l1);
        assert_close(&cl.coefficients, &cd.coefficients, 1e-6, "clarabel vs cd");
        prop_assert!(cl.converged.iter().all(|&x| x) && cd.converged.iter().all(|&x| x));
    }

    #[test]
    fn lasso_at_vanishing_alpha_is_ols_and_stlsq_at_zero_is_ols(seed in any::<u64>(), n in 2usize..10) {
        let c = case(seed, n, 150);
        let p = problem(&c);
        let ols = Ols::new().solve(&p).unwrap();
        for method in [LassoMethod::Clarabel, LassoMethod::CoordinateDescent] {
            let l = solve(lasso(1e-10, method), &p);
            assert_close(&l.coefficients, &ols.coefficients, 1e-6, "lasso α→0 vs ols");
            let l0 = solve(lasso(0.0, method), &p);
            assert_close(&l0.coefficients, &ols.coefficients, 1e-9, "lasso α=0 vs ols");
        }
        let st = Stlsq::new(0.0).unwrap().solve(&p).unwrap();
        assert_close(&st.coefficients, &ols.coefficients, 1e-9, "stlsq λ=0 vs ols");
    }

    #[test]
    fn normalised_stlsq_support_ignores_column_scale(
        seed in any::<u64>(), n in 3usize..8, col in 1usize..8, log_scale in -3.0f64..3.0,
    ) {
        let c = case(seed, n, 200);
        let col = col % (n - 1) + 1;
        let mut scaled = Case { psi: c.psi.clone(), y: c.y.clone() };
        scaled.psi.column_mut(col).mapv_inplace(|v| v * 10f64.powf(log_scale));
        // λ = 2 on unit-norm columns: true terms have normalised coefficients ≥ ~14·|β|·sd, noise
        // terms ≈ 0.3, so the choice is far from every threshold.
        let stlsq = StlsqParams::new(2.0).normalize(true).check().unwrap();
        let a = stlsq.solve(&problem(&c)).unwrap();
        let b = stlsq.solve(&problem(&scaled)).unwrap();
        prop_assert_eq!(a.support, b.support);
    }

    #[test]
    fn lasso_ignores_row_order(seed in any::<u64>(), n in 3usize..8, frac in 0.05f64..0.5) {
        let c = case(seed, n, 120);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let mut order: Vec<usize> = (0..120).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let shuffled = Case { psi: c.psi.select(Axis(0), &order), y: c.y.select(Axis(0), &order) };
        let alpha = frac * alpha_max(&c)[0];
        for method in [LassoMethod::Clarabel, LassoMethod::CoordinateDescent] {
            let a = solve(lasso(alpha, method), &problem(&c));
            let b = solve(lasso(alpha, method), &problem(&shuffled));
            assert_close(&a.coefficients, &b.coefficients, 1e-8, "row order");
            prop_assert_eq!(a.support, b.support);
        }
    }

    #[test]
    fn every_solver_permutes_with_column_order(seed in any::<u64>(), n in 3usize..8, frac in 0.05f64..0.5) {
        let c = case(seed, n, 150);
        // Reverse the columns: the constant moves to the end.
        let perm: Vec<usize> = (0..n).rev().collect();
        let psi = c.psi.select(Axis(1), &perm);
        let ne = NormalEquations::from_design(psi.view(), c.y.view()).unwrap();
        let permuted = LinearProblem::from_normal(ne, (0..n).map(|j| j == n - 1).collect()).unwrap();
        let alpha = frac * alpha_max(&c)[0];
        let solvers: Vec<Box<dyn Solver>> = vec![
            Box::new(lasso(alpha, LassoMethod::Clarabel).check().unwrap()),
            Box::new(lasso(alpha, LassoMethod::CoordinateDescent).check().unwrap()),
            Box::new(Stlsq::new(0.5).unwrap()),
            Box::new(Ols::new()),
        ];
        for s in &solvers {
            let a = s.solve(&problem(&c)).unwrap();
            let b = s.solve(&permuted).unwrap();
            let back = b.coefficients.select(Axis(0), &perm);
            assert_close(&back, &a.coefficients, 1e-8, s.name());
            prop_assert_eq!(b.support.select(Axis(0), &perm), a.support);
        }
    }
}

/// scikit-learn's `Lasso(alpha)` with `fit_intercept=True` on a design whose centred columns
/// are orthogonal with ΨᵀΨ/m = I: the intercept is ȳ and every coefficient is the soft-thresholded
/// OLS coefficient, S(ψ_jᵀy/m, α) (Tibshirani 1996, §2.2). Columns are those of an 8×8 Hadamard
/// matrix, so the expected values are exact.
#[test]
fn orthonormal_design_is_soft_thresholding() {
    let m = 8;
    let hadamard = |i: usize, j: usize| {
        if (i & j).count_ones().is_multiple_of(2) {
            1.0
        } else {
            -1.0
        }
    };
    // Columns 1, 2, 3, 5 of H8 (all centred, orthogonal, norm² = 8) plus the constant.
    let cols = [1, 2, 3, 5];
    let mut psi = Array2::<f64>::ones((m, cols.len() + 1));
    for (k, &j) in cols.iter().enumerate() {
        for i in 0..m {
            psi[(i, k + 1)] = hadamard(i, j);
        }
    }
    let y =
        Array2::from_shape_vec((m, 1), vec![3.0, -1.0, 4.0, 1.5, -5.0, 9.0, 2.0, -6.0]).unwrap();
    let c = Case { psi, y };
    let p = problem(&c);
    let ybar = c.y.sum() / m as f64;
    let ols: Vec<f64> = (1..=cols.len())
        .map(|j| c.psi.column(j).dot(&c.y.column(0)) / m as f64)
        .collect();
    for alpha in [0.1, 0.5, 1.0, 2.0, 10.0] {
        for method in [LassoMethod::Clarabel, LassoMethod::CoordinateDescent] {
            let sol = solve(lasso(alpha, method), &p);
            assert!((sol.coefficients[(0, 0)] - ybar).abs() < 1e-10);
            for (j, &b) in ols.iter().enumerate() {
                let want = b.signum() * (b.abs() - alpha).max(0.0);
                let got = sol.coefficients[(j + 1, 0)];
                assert!(
                    (got - want).abs() < 1e-10,
                    "α = {alpha}, term {}: {got} vs {want}",
                    j + 1
                );
                assert_eq!(sol.support[(j + 1, 0)], want != 0.0);
            }
        }
    }
    // Unbiased: the survivors get their OLS values back.
    let sol = solve(lasso(1.0, LassoMethod::Clarabel).unbias(true), &p);
    for (j, &b) in ols.iter().enumerate() {
        let want = if b.abs() > 1.0 { b } else { 0.0 };
        assert!((sol.coefficients[(j + 1, 0)] - want).abs() < 1e-10);
    }
}
