use super::*;
use ndarray::Array2;
use sins_core::NormalEquations;

/// 1, x, x², sin-like column; 200 rows, one target.
fn problem() -> LinearProblem<'static> {
    let psi = Array2::from_shape_fn((200, 4), |(i, j)| {
        let x = (i as f64 / 17.0).sin() * 3.0;
        [1.0, x, x * x, (i as f64 / 5.0).cos()][j]
    });
    let y = Array2::from_shape_fn((200, 1), |(i, _)| {
        1.0 + 2.0 * psi[(i, 1)] - 0.5 * psi[(i, 2)] + 0.01 * ((i * 13) % 7) as f64
    });
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    LinearProblem::from_normal(ne, vec![true, false, false, false]).unwrap()
}

fn clarabel_limited(max_iter: u32, cd_sweeps: usize) -> Solution {
    let options = ClarabelOptions {
        max_iter,
        ..ClarabelOptions::default()
    };
    LassoParams::new(0.05)
        .method(LassoMethod::Clarabel)
        .clarabel(options)
        .max_iter(cd_sweeps)
        .check()
        .unwrap()
        .solve(&problem())
        .unwrap()
}

#[test]
fn clarabel_out_of_iterations_reports_its_status() {
    // One interior-point iteration: Clarabel stops at MaxIterations, coordinate descent
    // finishes the job, the status says so and the result is converged.
    let sol = clarabel_limited(1, 100_000);
    assert_eq!(sol.converged, [true]);
    assert_eq!(
        sol.diagnostics,
        [Diagnostic::SolverStatus {
            target: 0,
            status: "MaxIterations; continued by coordinate descent".into()
        }]
    );
    // The same optimum as an unhindered solve.
    let full = clarabel_limited(200, 100_000);
    assert!(full.diagnostics.is_empty() && full.converged == [true]);
    for (a, b) in sol.coefficients.iter().zip(&full.coefficients) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

#[test]
fn clarabel_unconverged_is_a_diagnostic() {
    // One interior-point iteration and one sweep: not converged, and both the status and
    // the iteration limit are reported (1 interior-point iteration + 1 sweep).
    let sol = clarabel_limited(1, 1);
    assert_eq!(sol.converged, [false]);
    assert_eq!(sol.iterations, [2]);
    assert_eq!(
        sol.diagnostics,
        [
            Diagnostic::SolverStatus {
                target: 0,
                status: "MaxIterations; continued by coordinate descent".into()
            },
            Diagnostic::NotConverged {
                target: 0,
                iterations: 2
            }
        ]
    );
}

/// 12 correlated Gaussian columns (each shares a common factor) and the constant, 400 rows,
/// two targets with decaying true coefficients: along a path the active set grows one or a
/// few terms at a time.
fn correlated_problem() -> LinearProblem<'static> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let (m, n) = (400, 13);
    let mut psi = Array2::<f64>::ones((m, n));
    for i in 0..m {
        let common: f64 = normal.sample(&mut rng);
        for j in 1..n {
            psi[(i, j)] = 0.6 * common + normal.sample(&mut rng) + j as f64;
        }
    }
    let y = Array2::from_shape_fn((m, 2), |(i, t)| {
        (1..n)
            .map(|j| psi[(i, j)] * (if t == 0 { 1.0 } else { -0.7 }) / (j * j) as f64)
            .sum::<f64>()
            + 0.05 * ((i * 7 + t) % 11) as f64
    });
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    let mut constant = vec![false; n];
    constant[0] = true;
    LinearProblem::from_normal(ne, constant).unwrap()
}

#[test]
fn strong_rule_screening_changes_no_solution_along_a_path() {
    // Every point of a 50-point path, solved with the sequential strong rule from the
    // previous point, equals an unscreened solve from zero (every coordinate swept) to
    // 1e-10 — at the points where the active set grows too; and the rule did screen.
    let problem = correlated_problem();
    let base = LassoParams::new(1.0).method(LassoMethod::CoordinateDescent);
    let reduced = Reduced::of(&problem, &base).unwrap();
    let working = ScaledProblem::new(&problem, base.normalize);
    let p = reduced.n_free();
    let (mut screened_out, mut growths) = (0, 0);
    for t in 0..problem.n_targets() {
        let alpha_max = reduced.alpha_max(t, 1.0);
        let grid = crate::path::log_spaced(alpha_max, alpha_max * 1e-4, 50);
        let mut screened = vec![0.0; p];
        let mut previous: Option<f64> = None;
        let mut ws = Workspace::new(p);
        let mut last_nonzeros = 0;
        for &alpha in &grid {
            let params = base.clone().alpha(alpha);
            let solve = TargetSolve::new(&reduced, &working, &params).unwrap();
            let sub = reduced.target(t, &params, &solve.lambda, &solve.mu, &solve.whole);
            let start = match previous {
                Some(a) => WarmStart::SolutionAt { ratio: a / alpha },
                None => WarmStart::SolutionAt {
                    ratio: sub.zero_solution_ratio(),
                },
            };
            assert!(
                sub.coordinate_descent(&mut screened, start, &mut ws)
                    .converged
            );
            screened_out += p - ws.working.len();
            previous = Some(alpha);
            let mut unscreened = vec![0.0; p];
            let mut ws_all = Workspace::new(p);
            let full = sub.coordinate_descent(&mut unscreened, WarmStart::Unknown, &mut ws_all);
            assert!(full.converged);
            for (a, b) in screened.iter().zip(&unscreened) {
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "target {t}, α = {alpha:e}: {a} vs {b}"
                );
                assert_eq!(*a == 0.0, *b == 0.0, "target {t}, α = {alpha:e}");
            }
            let nonzeros = screened.iter().filter(|v| **v != 0.0).count();
            growths += usize::from(nonzeros > last_nonzeros && last_nonzeros > 0);
            last_nonzeros = nonzeros;
        }
        assert_eq!(last_nonzeros, p, "target {t}: the path ends dense");
    }
    assert!(screened_out > 0, "the strong rule never screened");
    assert!(growths >= 4, "the active set grew at only {growths} points");
}

/// Plain cyclic coordinate descent on `½θᵀQθ − cᵀθ + Σ λ_j|θ_j|`, without screening, starts
/// or polish, until no coordinate moves by more than 1e-15: an independent reference.
fn reference_coordinate_descent(q: &Mat<f64>, c: &[f64], lambda: &[f64]) -> Vec<f64> {
    let p = c.len();
    let mut theta = vec![0.0; p];
    for _ in 0..1_000_000 {
        let mut moved = 0.0_f64;
        for j in 0..p {
            let others: f64 = (0..p)
                .filter(|&i| i != j)
                .map(|i| q[(j, i)] * theta[i])
                .sum();
            let z = c[j] - others;
            let new = z.signum() * (z.abs() - lambda[j]).max(0.0) / q[(j, j)];
            moved = moved.max((new - theta[j]).abs());
            theta[j] = new;
        }
        if moved <= 1e-15 {
            break;
        }
    }
    theta
}

#[test]
fn every_start_reaches_the_reference_solution_along_a_path() {
    // Cold solves (θ = 0) over α_max·[1, 10⁻⁴]: the small α start the polish from the smooth
    // part's minimiser (no sweeps), the large ones sweep; every one equals plain coordinate
    // descent run to convergence, supports included.
    let problem = correlated_problem();
    let base = LassoParams::new(1.0).method(LassoMethod::CoordinateDescent);
    let reduced = Reduced::of(&problem, &base).unwrap();
    let working = ScaledProblem::new(&problem, base.normalize);
    let p = reduced.n_free();
    let (mut shortcuts, mut sweeps) = (0, 0);
    for t in 0..problem.n_targets() {
        let alpha_max = reduced.alpha_max(t, 1.0);
        for alpha in crate::path::log_spaced(alpha_max, alpha_max * 1e-4, 30) {
            let params = base.clone().alpha(alpha);
            let solve = TargetSolve::new(&reduced, &working, &params).unwrap();
            let sub = reduced.target(t, &params, &solve.lambda, &solve.mu, &solve.whole);
            let mut theta = vec![0.0; p];
            let start = WarmStart::SolutionAt {
                ratio: sub.zero_solution_ratio(),
            };
            let outcome = sub.coordinate_descent(&mut theta, start, &mut Workspace::new(p));
            assert!(outcome.converged);
            if outcome.iterations == 0 {
                shortcuts += 1;
            } else {
                sweeps += 1;
            }
            let want = reference_coordinate_descent(&reduced.q, sub.c, &solve.lambda);
            for (a, b) in theta.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "target {t}, α = {alpha:e}: {a} vs {b}"
                );
                assert_eq!(
                    *a == 0.0,
                    *b == 0.0,
                    "target {t}, α = {alpha:e}: {a} vs {b}"
                );
            }
        }
    }
    assert!(
        shortcuts > 0 && sweeps > 0,
        "{shortcuts} shortcuts, {sweeps} swept"
    );
}

/// At α ≥ `alpha_max` every penalised coefficient is zero, and the fit says so, naming
/// `alpha_max`: the same bound the coefficients show (just below it one term enters). At α = 0
/// (least squares) there is no penalty to warn about, whatever the columns' scales.
#[test]
fn a_penalty_that_zeroes_every_term_is_a_diagnostic_and_none_at_zero() {
    let p = problem();
    let zeroes = |sol: &Solution| {
        sol.diagnostics.iter().find_map(|d| match d {
            Diagnostic::PenaltyZeroesEveryTerm { alpha_max, .. } => Some(*alpha_max),
            _ => None,
        })
    };
    let fit = |alpha: f64| LassoParams::new(alpha).check().unwrap().solve(&p).unwrap();
    let above = fit(1e6);
    let alpha_max = zeroes(&above).expect("a diagnostic at α = 1e6");
    assert_eq!(above.nonzeros(), [1]);
    let at = fit(alpha_max);
    assert_eq!(at.nonzeros(), [1]);
    assert!(zeroes(&at).is_some());
    let below = fit(alpha_max * 0.99);
    assert_eq!(below.nonzeros(), [2]);
    assert!(zeroes(&below).is_none());
    let unpenalised = fit(0.0);
    assert!(
        unpenalised.diagnostics.is_empty(),
        "{:?}",
        unpenalised.diagnostics
    );
}
