use super::*;
use ndarray::{Array2, array};
use sins_core::{Features, LinearProblem, NormalEquations, Term};

/// One solve with a fresh kernel.
fn solve(
    s: &ScaledProblem<'_, '_>,
    target: usize,
    support: &[usize],
    alpha: f64,
) -> Result<SupportFit> {
    LeastSquares::new(s).solve(target, support, alpha)
}

fn from_design(psi: &Array2<f64>, y: &Array2<f64>) -> LinearProblem<'static> {
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    LinearProblem::from_normal(ne, vec![false; psi.ncols()]).unwrap()
}

/// Coefficients of the scaled problem mapped back to the data's units.
fn in_user_units(s: &ScaledProblem<'_, '_>, coef: &[f64]) -> Vec<f64> {
    coef.iter()
        .enumerate()
        .map(|(j, c)| c * s.scale(j))
        .collect()
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn exact_solution_on_support() {
    // y = 2·c0 − 3·c2 exactly; c1 off the support.
    let psi = array![
        [1.0, 0.5, 0.0],
        [1.0, -1.0, 1.0],
        [1.0, 2.0, 2.0],
        [1.0, 0.0, 5.0]
    ];
    let y = psi.column(0).mapv(|v| 2.0 * v) - psi.column(2).mapv(|v| 3.0 * v);
    let y = y.insert_axis(ndarray::Axis(1)).to_owned();
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    let fit = solve(&s, 0, &[2, 0], 0.0).unwrap();
    assert!(close(&fit.coef, &[-3.0, 2.0], 1e-13), "{:?}", fit.coef);
    assert!(fit.diagnostic.is_none());
    assert!(solve(&s, 0, &[], 0.0).unwrap().coef.is_empty());
}

#[test]
fn ridge_solves_the_regularised_system() {
    let psi = array![[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]];
    let y = array![[1.0], [0.0], [2.0]];
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    let alpha = 0.7;
    let fit = solve(&s, 0, &[0, 1], alpha).unwrap();
    // (G + αI) φ = b by Cramer's rule.
    let g = psi.t().dot(&psi);
    let b = psi.t().dot(&y);
    let (a11, a12, a22) = (g[(0, 0)] + alpha, g[(0, 1)], g[(1, 1)] + alpha);
    let det = a11 * a22 - a12 * a12;
    let expect = [
        (a22 * b[(0, 0)] - a12 * b[(1, 0)]) / det,
        (a11 * b[(1, 0)] - a12 * b[(0, 0)]) / det,
    ];
    assert!(
        close(&fit.coef, &expect, 1e-13),
        "{:?} vs {expect:?}",
        fit.coef
    );
}

#[test]
fn large_support_uses_blocked_cholesky() {
    // 80 terms > SMALL_SUPPORT: a well-conditioned random-ish design, exact data.
    let (m, n) = (200, 80);
    let psi = Array2::from_shape_fn((m, n), |(i, j)| {
        (((i * 31 + j * 17) % 97) as f64 / 48.0 - 1.0) + if i == j { 3.0 } else { 0.0 }
    });
    let phi = Array2::from_shape_fn((n, 1), |(j, _)| j as f64 / 10.0 - 4.0);
    let y = psi.dot(&phi);
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    let support: Vec<usize> = (0..n).collect();
    let fit = solve(&s, 0, &support, 0.0).unwrap();
    assert!(fit.diagnostic.is_none());
    assert!(close(&fit.coef, phi.column(0).as_slice().unwrap(), 1e-9));
}

fn duplicate_column_problem() -> (Features, Array2<f64>, Array2<f64>) {
    // Columns 1, x0, x0 (duplicate), x1; y = 1 + 2 x0 − x1.
    let f = Features::new(
        vec![
            Term::Constant,
            Term::linear(0),
            Term::linear(0),
            Term::linear(1),
        ],
        2,
    )
    .unwrap();
    let x = Array2::from_shape_fn((50, 2), |(i, j)| ((i * (3 + j * 4)) % 13) as f64 - 6.0);
    let y = Array2::from_shape_fn((50, 1), |(i, _)| 1.0 + 2.0 * x[(i, 0)] - x[(i, 1)]);
    (f, x, y)
}

#[test]
fn duplicate_columns_fall_back_to_qr_with_the_data() {
    let (f, x, y) = duplicate_column_problem();
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    for normalize in [false, true] {
        let s = ScaledProblem::new(&p, normalize);
        let fit = solve(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
        let Some(Diagnostic::IllConditioned {
            fallback,
            reciprocal_condition,
            target: 0,
        }) = &fit.diagnostic
        else {
            panic!("expected a fallback, got {:?}", fit.diagnostic);
        };
        assert_eq!(fallback, QR_FALLBACK);
        assert!(*reciprocal_condition < RCOND_TOLERANCE);
        // Any least-squares solution: the duplicates share 2, the rest is exact.
        let c = in_user_units(&s, &fit.coef);
        assert!(
            (c[0] - 1.0).abs() < 1e-9
                && (c[1] + c[2] - 2.0).abs() < 1e-9
                && (c[3] + 1.0).abs() < 1e-9,
            "{c:?}"
        );
    }
}

#[test]
fn duplicate_columns_fall_back_to_eigen_without_the_data() {
    let (f, x, y) = duplicate_column_problem();
    let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let p = LinearProblem::from_normal(ne, vec![true, false, false, false]).unwrap();
    let s = ScaledProblem::new(&p, false);
    let fit = solve(&s, 0, &[0, 1, 2, 3], 0.0).unwrap();
    assert!(
        matches!(&fit.diagnostic, Some(Diagnostic::IllConditioned { fallback, .. }) if fallback == EIGEN_FALLBACK)
    );
    // The minimum-norm solution splits the duplicate's weight evenly.
    assert!(
        close(&fit.coef, &[1.0, 1.0, 1.0, -1.0], 1e-7),
        "{:?}",
        fit.coef
    );
}

#[test]
fn zero_column_and_too_few_rows_do_not_panic() {
    // A zero column, and 2 rows for 3 terms.
    let psi = array![[1.0, 0.0, 2.0], [1.0, 0.0, -1.0]];
    let y = array![[3.0], [0.0]];
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, true);
    let fit = solve(&s, 0, &[0, 1, 2], 0.0).unwrap();
    assert!(fit.diagnostic.is_some());
    // The zero column gets 0, the rest fits exactly: 1 + 1·2 = 3, 1 − 1 = 0.
    let c = in_user_units(&s, &fit.coef);
    assert!(close(&c, &[1.0, 0.0, 1.0], 1e-9), "{c:?}");
}

#[test]
fn ridge_fallback_stacks_the_penalty() {
    // Two copies of x0 and y = 3·x0: with so small an α the regularised system is
    // nonsingular but its estimate is below tolerance, and QR on [Ψ; √α·E] must give the
    // exact ridge answer, 3g/(2g + α) for both copies (g = ‖x0‖²). y lies in the span, so
    // QR's error is of order κ(Ψ)·ε, not κ².
    let f = Features::new(vec![Term::linear(0), Term::linear(0)], 1).unwrap();
    let x = Array2::from_shape_fn((40, 1), |(i, _)| (i % 7) as f64 - 2.5);
    let y = x.mapv(|v| 3.0 * v);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let s = ScaledProblem::new(&p, false);
    let alpha = 1e-11;
    let fit = solve(&s, 0, &[0, 1], alpha).unwrap();
    assert!(
        matches!(&fit.diagnostic, Some(Diagnostic::IllConditioned { fallback, .. }) if fallback == QR_FALLBACK)
    );
    let g = p.normal().gram()[(0, 0)];
    let each = 3.0 * g / (2.0 * g + alpha);
    assert!(
        close(&fit.coef, &[each, each], 1e-8),
        "{:?} vs {each}",
        fit.coef
    );
}

/// Columns 1, x, x², x³ with x = 1000 + 50·sin(t): full rank, but the equilibrated Gram's
/// true rcond (from the singular values of the materialised, equilibrated Ψ) is 6·10⁻¹²,
/// where Cholesky's error (~ε/rcond ≈ 4·10⁻⁵) is far above QR's (~10⁻⁹ here).
fn offset_cubic() -> (Features, Array2<f64>, Array2<f64>) {
    let f = Features::new(
        (0..4u32)
            .map(|p| match p {
                0 => Term::Constant,
                _ => Term::Monomial {
                    factors: vec![(0, p)],
                },
            })
            .collect(),
        1,
    )
    .unwrap();
    let x = Array2::from_shape_fn((500, 1), |(i, _)| 1000.0 + 50.0 * (i as f64 / 9.0).sin());
    let y = Array2::from_shape_fn((500, 2), |(i, t)| {
        let d = x[(i, 0)] - 1000.0;
        [3.0 + 0.5 * d - 0.02 * d * d + 1e-3 * d * d * d, -d][t] + ((i * 7) % 5) as f64 * 1e-3
    });
    (f, x, y)
}

/// The true 2-norm reciprocal condition number of the equilibrated Gram matrix on `support`.
fn true_rcond(psi: &Array2<f64>, support: &[usize]) -> f64 {
    let norms: Vec<f64> = support
        .iter()
        .map(|&j| psi.column(j).dot(&psi.column(j)).sqrt())
        .collect();
    let a = Mat::from_fn(psi.nrows(), support.len(), |i, c| {
        psi[(i, support[c])] / norms[c]
    });
    let s = a.singular_values().unwrap();
    (s[s.len() - 1] / s[0]).powi(2)
}

#[test]
fn ill_conditioned_support_falls_back_and_matches_qr_on_psi() {
    let (f, x, y) = offset_cubic();
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let psi = f.eval(x.view()).unwrap();
    let s = ScaledProblem::new(&p, false);
    let all = [0, 1, 2, 3];
    let truth = true_rcond(&psi, &all);
    assert!(truth < 1e-10, "{truth}");
    let mut shared = LeastSquares::new(&s);
    for t in 0..2 {
        let fit = shared.solve(t, &all, 0.0).unwrap();
        let Some(Diagnostic::IllConditioned {
            reciprocal_condition,
            fallback,
            ..
        }) = &fit.diagnostic
        else {
            panic!("expected the QR fallback, got {:?}", fit.diagnostic);
        };
        assert_eq!(fallback, QR_FALLBACK);
        // The estimate (1-norm, from QR's R) brackets the truth within the factor the norms
        // allow (rcond₂/k ≤ rcond₁ ≤ rcond₂) and the estimator's factor 3.
        assert!(
            (truth / 4.0 / 3.0..=truth * 3.0).contains(reciprocal_condition),
            "estimate {reciprocal_condition:e}, truth {truth:e}"
        );
        let reference = qr_reference(&psi, &y, t, &all);
        assert!(
            close(&fit.coef, &reference, 1e-7),
            "{:?} vs {reference:?}",
            fit.coef
        );
        // The second target reuses the first one's factorisation: same answer as a fresh
        // kernel, to the bit.
        assert_eq!(fit, solve(&s, t, &all, 0.0).unwrap());
    }
    // A well-conditioned subset (1, x) stays on Cholesky and is exact to rounding.
    assert!(true_rcond(&psi, &[0, 1]) > 1e-8);
    let fit = solve(&s, 1, &[0, 1], 0.0).unwrap();
    assert!(fit.diagnostic.is_none());
    assert!(close(&fit.coef, &qr_reference(&psi, &y, 1, &[0, 1]), 1e-9));
}

#[test]
fn condition_estimate_is_not_the_diagonal_ratio() {
    // On (1, x, x²) at the offset, the old (min L_ii / max L_ii)² estimate is an order of
    // magnitude above the truth; the Hager–Higham estimate is within the norms' factor of it.
    let (f, x, _) = offset_cubic();
    let psi = f.eval(x.view()).unwrap();
    let support = [0, 1, 2];
    let truth = true_rcond(&psi, &support);
    let g = psi.t().dot(&psi);
    let a = Mat::from_fn(3, 3, |i, j| g[(i, j)] / (g[(i, i)] * g[(j, j)]).sqrt());
    let norm = condition::one_norm(a.as_ref());
    let mut l = a.clone();
    assert!(cholesky::factor_in_place(&mut l));
    let estimate = cholesky::reciprocal_condition(&l, norm);
    let diagonal = (0..3)
        .map(|i| l[(i, i)])
        .fold(f64::INFINITY, f64::min)
        .powi(2)
        / (0..3).map(|i| l[(i, i)]).fold(0.0, f64::max).powi(2);
    assert!(
        diagonal > 10.0 * truth,
        "diagonal {diagonal:e} truth {truth:e}"
    );
    assert!(
        (truth / 9.0..=truth * 3.0).contains(&estimate),
        "estimate {estimate:e} truth {truth:e}"
    );
}

/// QR on the materialised Ψ[:, S] for target t (the independent reference).
fn qr_reference(psi: &Array2<f64>, y: &Array2<f64>, t: usize, support: &[usize]) -> Vec<f64> {
    use faer::linalg::solvers::SolveLstsq;
    let a = Mat::from_fn(psi.nrows(), support.len(), |i, c| psi[(i, support[c])]);
    let b = Mat::from_fn(psi.nrows(), 1, |i, _| y[(i, t)]);
    let z = a.col_piv_qr().solve_lstsq(b);
    (0..support.len()).map(|c| z[(c, 0)]).collect()
}

#[test]
fn non_finite_gram_is_an_error() {
    let psi = array![[1e200, 1.0], [1e200, 2.0]];
    let y = array![[1.0], [2.0]];
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    assert!(matches!(
        solve(&s, 0, &[0, 1], 0.0),
        Err(CoreError::Numerical(_))
    ));
}

#[test]
fn alpha_is_checked() {
    assert!(check_ridge_alpha("alpha", 0.0).is_ok());
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let err = check_ridge_alpha("alpha", bad).unwrap_err().to_string();
        assert!(err.contains("`alpha`"), "{err}");
    }
}

#[test]
fn a_factor_shared_by_targets_gives_each_the_fresh_solve() {
    // Three targets on one Gram: the kernel factors the full support once for the first and
    // reuses it for the others, which must get what a fresh kernel computes, to the bit.
    let psi = array![
        [1.0, 0.5, 0.0, 2.0],
        [1.0, -1.0, 1.0, 0.5],
        [1.0, 2.0, 2.0, -1.0],
        [1.0, 0.0, 5.0, 3.0],
        [1.0, 1.5, -2.0, 0.0],
        [1.0, -0.5, 0.5, 1.0]
    ];
    let y = array![
        [1.0, 0.0, 3.0],
        [2.0, 1.0, -1.0],
        [0.5, -2.0, 0.0],
        [1.0, 4.0, 2.0],
        [-1.0, 0.0, 1.0],
        [0.0, 1.0, 0.5]
    ];
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    let mut kernel = LeastSquares::new(&s);
    for (support, alpha) in [(vec![0, 1, 2, 3], 0.0), (vec![3, 1], 0.25)] {
        for target in 0..3 {
            let shared = kernel.solve(target, &support, alpha).unwrap();
            let fresh = solve(&s, target, &support, alpha).unwrap();
            assert_eq!(shared, fresh, "target {target}, support {support:?}");
        }
    }
    assert_eq!(kernel.trusted.len(), 2);
    // Another α or order of the support is another system.
    assert!(kernel.solve(0, &[1, 3], 0.25).is_ok());
    assert!(kernel.solve(0, &[0, 1, 2, 3], 0.5).is_ok());
    assert_eq!(kernel.trusted.len(), 4);
    // Full: the first factor stays, the oldest of the others goes.
    kernel.solve(1, &[0, 2], 0.0).unwrap();
    let kept: Vec<&[usize]> = kernel
        .trusted
        .iter()
        .map(|f| f.support.as_slice())
        .collect();
    assert_eq!(kept, [&[0, 1, 2, 3][..], &[1, 3], &[0, 1, 2, 3], &[0, 2]]);
}

#[test]
fn a_shared_factor_still_refuses_a_non_finite_target() {
    let psi = array![[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]];
    let y = array![[1.0, 1.0], [0.0, f64::INFINITY], [2.0, 0.0]];
    let p = from_design(&psi, &y);
    let s = ScaledProblem::new(&p, false);
    let mut kernel = LeastSquares::new(&s);
    assert!(kernel.solve(0, &[0, 1], 0.0).is_ok());
    assert_eq!(kernel.trusted.len(), 1);
    let err = kernel.solve(1, &[0, 1], 0.0).unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
}
