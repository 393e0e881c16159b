//! Property tests of STLSQ and OLS against independent references.
//!
//! The reference least-squares solution is faer's Householder QR on the materialised Ψ[:, S]
//! (`solve_lstsq`), which never forms the normal equations — independent of the Gram/Cholesky
//! kernel under test. Random data come from a ChaCha RNG seeded by proptest, so every case is
//! reproducible.

use faer::Mat;
use faer::linalg::solvers::{DenseSolveCore, SolveLstsq};
use ndarray::{Array2, ArrayView2, Axis};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use sins_core::{
    CoreError, Diagnostic, Features, LinearProblem, NormalEquations, Solution, Solver, Term,
};
use sins_solvers::{Ols, OlsParams, Stlsq, StlsqParams};

fn config() -> ProptestConfig {
    ProptestConfig::with_cases(64)
}

fn normal_matrix(rng: &mut ChaCha8Rng, rows: usize, cols: usize, sd: f64) -> Array2<f64> {
    let d = Normal::new(0.0, sd).unwrap();
    Array2::from_shape_fn((rows, cols), |_| d.sample(rng))
}

/// A problem known only by its normal equations (no fallback to the data).
fn gram_problem<'a>(psi: &Array2<f64>, y: &Array2<f64>) -> LinearProblem<'a> {
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    LinearProblem::from_normal(ne, vec![false; psi.ncols()]).unwrap()
}

/// Reference least squares on the columns `support` of `psi`, by QR on Ψ[:, S].
fn qr_lstsq(psi: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>, support: &[usize]) -> Vec<f64> {
    let a = Mat::from_fn(psi.nrows(), support.len(), |i, j| psi[(i, support[j])]);
    let b = Mat::from_fn(y.nrows(), 1, |i, _| y[(i, 0)]);
    let x = a.qr().solve_lstsq(b);
    (0..support.len()).map(|j| x[(j, 0)]).collect()
}

fn assert_close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * (1.0 + b.abs()),
        "{what}: {a} vs {b} (rel tol {rel})"
    );
}

/// The support of target `t`, as term indices.
fn support_of(sol: &Solution, t: usize) -> Vec<usize> {
    (0..sol.support.nrows())
        .filter(|&j| sol.support[(j, t)])
        .collect()
}

/// Degree ≤ 2 monomials of `n_inputs` inputs, the paper's order (1, x_i, x_i x_j for i ≤ j).
fn quadratic_terms(n_inputs: usize) -> Vec<Term> {
    let mut terms = vec![Term::Constant];
    terms.extend((0..n_inputs).map(Term::linear));
    for i in 0..n_inputs {
        for j in i..n_inputs {
            terms.push(Term::Monomial {
                factors: if i == j {
                    vec![(i, 2)]
                } else {
                    vec![(i, 1), (j, 1)]
                },
            });
        }
    }
    terms
}

/// A sparse Φ (n × k): each entry nonzero with probability ½, magnitude in [0.5, 2], sign
/// random; at least one nonzero per target.
fn sparse_phi(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Array2<f64> {
    let u = Uniform::new(0.0, 1.0).unwrap();
    let mut phi = Array2::from_shape_fn((n, k), |_| {
        if u.sample(rng) < 0.5 {
            let mag = 0.5 + 1.5 * u.sample(rng);
            if u.sample(rng) < 0.5 { -mag } else { mag }
        } else {
            0.0
        }
    });
    for t in 0..k {
        if phi.column(t).iter().all(|&v| v == 0.0) {
            phi[(t % n, t)] = 1.0;
        }
    }
    phi
}

proptest! {
    #![proptest_config(config())]

    /// λ = 0 never thresholds: STLSQ is OLS (the same kernel, so bit-identical), and OLS
    /// agrees with QR on Ψ.
    #[test]
    fn zero_threshold_is_ols_and_ols_is_qr(seed in any::<u64>(), n in 2usize..9, extra in 3usize..40, k in 1usize..4) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let m = n + extra;
        let psi = normal_matrix(&mut rng, m, n, 1.0);
        let y = normal_matrix(&mut rng, m, k, 1.0);
        let p = gram_problem(&psi, &y);
        let stlsq = Stlsq::new(0.0).unwrap().solve(&p).unwrap();
        let ols = Ols::new().solve(&p).unwrap();
        prop_assert_eq!(&stlsq.coefficients, &ols.coefficients);
        prop_assert!(stlsq.support.iter().all(|&s| s));
        prop_assert_eq!(stlsq.iterations, vec![1; k]);
        let all: Vec<usize> = (0..n).collect();
        for t in 0..k {
            let reference = qr_lstsq(psi.view(), y.slice(ndarray::s![.., t..=t]), &all);
            for (j, r) in reference.iter().enumerate() {
                assert_close(ols.coefficients[(j, t)], *r, 1e-9, "OLS vs QR");
            }
        }
    }

    /// The result is a fixed point: every kept |φ| ≥ λ, the kept coefficients are the least
    /// squares on their support (checked by QR on Ψ[:, S]), everything else is exactly 0.
    #[test]
    fn result_is_a_fixed_point(seed in any::<u64>(), n in 2usize..10, extra in 5usize..40, lambda in 0.01f64..1.0) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let m = n + extra;
        let psi = normal_matrix(&mut rng, m, n, 1.0);
        let phi = normal_matrix(&mut rng, n, 2, 1.0);
        let y = psi.dot(&phi) + normal_matrix(&mut rng, m, 2, 0.3);
        let p = gram_problem(&psi, &y);
        let sol = Stlsq::new(lambda).unwrap().solve(&p).unwrap();
        for t in 0..2 {
            let s = support_of(&sol, t);
            for j in 0..n {
                if !sol.support[(j, t)] {
                    prop_assert_eq!(sol.coefficients[(j, t)], 0.0);
                }
            }
            if s.is_empty() {
                let eliminated = sol.diagnostics.iter().any(
                    |d| matches!(d, Diagnostic::AllTermsEliminated { target, .. } if *target == t),
                );
                prop_assert!(
                    eliminated,
                    "{:?}",
                    sol.diagnostics
                );
                continue;
            }
            let reference = qr_lstsq(psi.view(), y.slice(ndarray::s![.., t..=t]), &s);
            for (i, &j) in s.iter().enumerate() {
                assert_close(sol.coefficients[(j, t)], reference[i], 1e-9, "refit vs QR");
            }
            if sol.converged[t] {
                prop_assert!(s.iter().all(|&j| sol.coefficients[(j, t)].abs() >= lambda));
                prop_assert!(sol.iterations[t] <= 10);
            } else {
                prop_assert_eq!(sol.iterations[t], 10);
                prop_assert!(
                    sol.diagnostics.contains(&Diagnostic::NotConverged { target: t, iterations: 10 }),
                    "{:?}",
                    sol.diagnostics
                );
            }
        }
    }

    /// Data from a known sparse Φ on the quadratic library, with noise σ well below λ, give
    /// back exactly its support, and values within 8 standard errors of the least-squares
    /// estimator (σ·√[(Ψ_SᵀΨ_S)⁻¹]_jj, computed from the data).
    #[test]
    fn recovers_a_known_sparse_model(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (m, n_inputs, k, sigma, lambda) = (300, 3, 2, 1e-4, 0.1);
        let features = Features::new(quadratic_terms(n_inputs), n_inputs).unwrap();
        let u = Uniform::new(-1.0, 1.0).unwrap();
        let x = Array2::from_shape_fn((m, n_inputs), |_| u.sample(&mut rng));
        let psi = features.eval(x.view()).unwrap();
        let phi = sparse_phi(&mut rng, features.n_terms(), k);
        let y = psi.dot(&phi) + normal_matrix(&mut rng, m, k, sigma);
        let p = LinearProblem::new(&features, x.view(), y.view()).unwrap();
        let sol = Stlsq::new(lambda).unwrap().solve(&p).unwrap();
        prop_assert!(sol.diagnostics.is_empty(), "{:?}", sol.diagnostics);
        for t in 0..k {
            let truth: Vec<usize> = (0..features.n_terms()).filter(|&j| phi[(j, t)] != 0.0).collect();
            prop_assert_eq!(&support_of(&sol, t), &truth);
            // Standard errors from (Ψ_SᵀΨ_S)⁻¹, by QR solves against the identity columns.
            let a = Mat::from_fn(m, truth.len(), |i, j| psi[(i, truth[j])]);
            let gram = a.transpose() * &a;
            let inv = gram.llt(faer::Side::Lower).unwrap().inverse();
            for (i, &j) in truth.iter().enumerate() {
                let tol = 8.0 * sigma * inv[(i, i)].sqrt();
                prop_assert!((sol.coefficients[(j, t)] - phi[(j, t)]).abs() <= tol,
                    "term {j}: {} vs {} (tol {tol})", sol.coefficients[(j, t)], phi[(j, t)]);
            }
        }
    }

    /// Permuting the columns of Ψ permutes the coefficients; permuting the inputs (and
    /// re-indexing the terms to read the same inputs) leaves them unchanged.
    #[test]
    fn permutations_permute_coefficients(seed in any::<u64>(), normalize in any::<bool>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (m, n_inputs) = (120, 3);
        let terms = quadratic_terms(n_inputs);
        let n = terms.len();
        let features = Features::new(terms.clone(), n_inputs).unwrap();
        let u = Uniform::new(-1.0, 1.0).unwrap();
        let x = Array2::from_shape_fn((m, n_inputs), |_| u.sample(&mut rng));
        let psi = features.eval(x.view()).unwrap();
        let phi = sparse_phi(&mut rng, n, 2);
        let y = psi.dot(&phi) + normal_matrix(&mut rng, m, 2, 1e-3);
        let solver = StlsqParams::new(0.1).normalize(normalize).check().unwrap();
        let base = solver.solve(&gram_problem(&psi, &y)).unwrap();

        // Term columns: a random permutation π (Fisher–Yates on the seeded RNG).
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = Uniform::new_inclusive(0, i).unwrap().sample(&mut rng);
            perm.swap(i, j);
        }
        let psi_p = psi.select(Axis(1), &perm);
        let permuted = solver.solve(&gram_problem(&psi_p, &y)).unwrap();
        for (new, &old) in perm.iter().enumerate() {
            for t in 0..2 {
                prop_assert_eq!(permuted.support[(new, t)], base.support[(old, t)]);
                assert_close(permuted.coefficients[(new, t)], base.coefficients[(old, t)], 1e-9, "term permutation");
            }
        }

        // Inputs: x' = x[:, σ], terms re-indexed so term j reads the same input as before.
        let sigma = [2usize, 0, 1];
        let mut position = [0usize; 3];
        for (new, &old) in sigma.iter().enumerate() {
            position[old] = new;
        }
        let x_p = x.select(Axis(1), &sigma);
        let remapped: Vec<Term> = terms.iter().map(|t| match t {
            Term::Monomial { factors } => {
                let mut f: Vec<(usize, u32)> = factors.iter().map(|&(i, p)| (position[i], p)).collect();
                f.sort_unstable();
                Term::Monomial { factors: f }
            }
            other => other.clone(),
        }).collect();
        let features_p = Features::new(remapped, n_inputs).unwrap();
        let p = LinearProblem::new(&features_p, x_p.view(), y.view()).unwrap();
        let inputs_permuted = solver.solve(&p).unwrap();
        prop_assert_eq!(&inputs_permuted.support, &base.support);
        for (a, b) in inputs_permuted.coefficients.iter().zip(&base.coefficients) {
            assert_close(*a, *b, 1e-9, "input permutation");
        }
    }

    /// With normalisation on, rescaling an input column (mm ↔ m, say) selects the same
    /// support, and the coefficients rescale as their terms do (φ_j / c^p).
    #[test]
    fn normalized_support_is_scale_invariant(seed in any::<u64>(), input in 0usize..3, log_scale in -3.0f64..3.0) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (m, n_inputs) = (150, 3);
        let features = Features::new(quadratic_terms(n_inputs), n_inputs).unwrap();
        let u = Uniform::new(-1.0, 1.0).unwrap();
        let x = Array2::from_shape_fn((m, n_inputs), |_| u.sample(&mut rng));
        let psi = features.eval(x.view()).unwrap();
        let phi = sparse_phi(&mut rng, features.n_terms(), 2);
        let y = psi.dot(&phi) + normal_matrix(&mut rng, m, 2, 1e-3);
        let solver = StlsqParams::new(0.05).normalize(true).check().unwrap();
        let base = solver.solve(&LinearProblem::new(&features, x.view(), y.view()).unwrap()).unwrap();
        let c = 10f64.powf(log_scale);
        let mut xs = x.clone();
        xs.column_mut(input).mapv_inplace(|v| v * c);
        let scaled = solver.solve(&LinearProblem::new(&features, xs.view(), y.view()).unwrap()).unwrap();
        prop_assert_eq!(&scaled.support, &base.support);
        for (j, term) in features.terms().iter().enumerate() {
            let power = match term {
                Term::Monomial { factors } => factors.iter().filter(|f| f.0 == input).map(|f| f.1).sum(),
                _ => 0,
            };
            for t in 0..2 {
                let expect = base.coefficients[(j, t)] / c.powi(power as i32);
                assert_close(scaled.coefficients[(j, t)], expect, 1e-7, "rescaled coefficient");
            }
        }
    }

    /// Duplicate columns make the Gram matrix singular: the fallback is reported, and the fit
    /// is still a least-squares solution (its fitted values equal QR's projection of y).
    #[test]
    fn duplicate_columns_take_the_fallback(seed in any::<u64>(), dup in 1usize..4, with_data in any::<bool>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (m, n_inputs) = (60, 3);
        let mut terms = quadratic_terms(n_inputs);
        terms.push(terms[dup].clone());
        let features = Features::new(terms, n_inputs).unwrap();
        let u = Uniform::new(-1.0, 1.0).unwrap();
        let x = Array2::from_shape_fn((m, n_inputs), |_| u.sample(&mut rng));
        let psi = features.eval(x.view()).unwrap();
        let y = normal_matrix(&mut rng, m, 1, 1.0);
        let p = if with_data {
            LinearProblem::new(&features, x.view(), y.view()).unwrap()
        } else {
            gram_problem(&psi, &y)
        };
        for solver in [&Stlsq::new(0.0).unwrap() as &dyn Solver, &Ols::new()] {
            let sol = solver.solve(&p).unwrap();
            let expected_method = if with_data { "column-pivoted QR on Ψ" } else { "eigen pseudo-inverse" };
            prop_assert!(
                matches!(sol.diagnostics.as_slice(), [Diagnostic::IllConditioned { target: 0, fallback, reciprocal_condition }]
                    if fallback == expected_method && *reciprocal_condition < 1e-12),
                "{:?}", sol.diagnostics
            );
            let unique: Vec<usize> = (0..features.n_terms() - 1).collect();
            let reference = qr_lstsq(psi.view(), y.view(), &unique);
            let fitted_ref = psi.select(Axis(1), &unique).dot(&ndarray::Array1::from(reference));
            let fitted = psi.dot(&sol.coefficients.column(0));
            for (a, b) in fitted.iter().zip(&fitted_ref) {
                assert_close(*a, *b, 1e-7, "fitted values");
            }
        }
    }

    /// A threshold above every coefficient eliminates all terms: zeros and one diagnostic per
    /// target, not an error.
    #[test]
    fn all_eliminated_gives_zeros_and_diagnostics(seed in any::<u64>(), k in 1usize..4) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let psi = normal_matrix(&mut rng, 30, 4, 1.0);
        let y = normal_matrix(&mut rng, 30, k, 1.0);
        let sol = Stlsq::new(1e6).unwrap().solve(&gram_problem(&psi, &y)).unwrap();
        prop_assert!(sol.coefficients.iter().all(|&c| c == 0.0));
        prop_assert!(sol.support.iter().all(|&s| !s));
        let expected: Vec<Diagnostic> = (0..k).map(|target| Diagnostic::AllTermsEliminated { target, normalized: false, ridge_alpha: 0.0 }).collect();
        prop_assert_eq!(sol.diagnostics, expected);
        prop_assert_eq!(sol.converged, vec![true; k]);
    }
}

/// Fewer rows than terms on the support: never a panic; a least-squares fit through the
/// fallback (it interpolates the data exactly).
#[test]
fn underdetermined_problem_interpolates() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let features = Features::new(quadratic_terms(3), 3).unwrap();
    let u = Uniform::new(-1.0, 1.0).unwrap();
    let x = Array2::from_shape_fn((6, 3), |_| u.sample(&mut rng));
    let y = normal_matrix(&mut rng, 6, 1, 1.0);
    let p = LinearProblem::new(&features, x.view(), y.view()).unwrap();
    let sol = Ols::new().solve(&p).unwrap();
    assert!(matches!(
        sol.diagnostics.as_slice(),
        [Diagnostic::IllConditioned { .. }]
    ));
    let fitted = features.eval(x.view()).unwrap().dot(&sol.coefficients);
    for (a, b) in fitted.iter().zip(&y) {
        assert_close(*a, *b, 1e-8, "interpolation");
    }
}

#[test]
fn bad_parameters_are_errors_naming_the_parameter() {
    let cases: [(Result<Stlsq, CoreError>, &str); 6] = [
        (Stlsq::new(-0.1), "threshold"),
        (Stlsq::new(f64::NAN), "threshold"),
        (StlsqParams::new(0.1).max_iter(0).check(), "max_iter"),
        (
            StlsqParams::new(0.1).ridge_alpha(-1.0).check(),
            "ridge_alpha",
        ),
        (
            StlsqParams::new(0.1)
                .per_target_thresholds(vec![f64::NAN])
                .check(),
            "threshold",
        ),
        (
            StlsqParams::new(0.1).ridge_alpha(f64::INFINITY).check(),
            "ridge_alpha",
        ),
    ];
    for (result, name) in cases {
        let err = result.unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
    }
    let err = OlsParams::ridge(-2.0).check().unwrap_err();
    assert!(err.to_string().contains("`alpha`"), "{err}");
}
