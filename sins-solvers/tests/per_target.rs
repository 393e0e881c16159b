//! Per-target solving, per-target thresholds, kept terms, the RMS normalisation, the scale
//! diagnostic and STLSQ's unbias refit, against independent references.
//!
//! The PySINDy reference is implemented here on the materialised Ψ (dense QR of the stacked
//! ridge system `[Ψ_S; √α·I]` and plain QR for the unbias refit, faer's Householder QR: it never
//! forms the normal equations), following `pysindy/optimizers/stlsq.py` and `base.py`: ridge on
//! the current support, threshold `|w| ≥ λ`, stop when the support no longer changes, then an
//! unregularised least-squares refit of the final support; columns optionally divided by their
//! 2-norms first (`normalize_columns`) and the coefficients divided by them at the end.

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use ndarray::{Array2, Axis};
use sins_core::{Diagnostic, Features, LinearProblem, Solution, Solver, TargetSolution};
use sins_library::Polynomial;
use sins_solvers::select::PerTarget;
use sins_solvers::{LassoMethod, LassoParams, Normalization, Ols, OlsParams, Stlsq, StlsqParams};

/// Deterministic inputs in [-1, 1] (3 inputs), scaled per column by `scales`.
fn inputs(m: usize, scales: [f64; 3]) -> Array2<f64> {
    Array2::from_shape_fn((m, 3), |(i, j)| {
        let u = ((i * (7 + 4 * j) + 13 * j * j) % 97) as f64 / 48.0 - 1.0;
        let v = ((i as f64) * (0.37 + 0.11 * j as f64)).sin();
        scales[j] * (0.6 * u + 0.4 * v)
    })
}

/// Degree-2 library on `x` and three targets planted on it (with a small deterministic
/// wiggle so that no fit is exact).
fn planted(x: &Array2<f64>) -> (Features, Array2<f64>) {
    let f = Features::from_library(&Polynomial::new(2).unwrap(), 3).unwrap();
    let psi = f.eval(x.view()).unwrap();
    let m = x.nrows();
    let y = Array2::from_shape_fn((m, 3), |(i, t)| {
        let w = 0.003 * (((i * 31) % 11) as f64 - 5.0);
        let r = psi.row(i);
        match t {
            0 => 1.0 + 2.0 * r[1] - 0.5 * r[3] + 0.02 * r[4] + w,
            1 => -0.3 + 0.8 * r[2] + 0.05 * r[7] + w,
            _ => 0.7 * r[3] - 1.5 * r[9] + 0.001 * r[1] + w,
        }
    });
    (f, y)
}

fn assert_target_eq(all: &Solution, t: usize, one: &TargetSolution) {
    assert_eq!(all.target(t), *one, "target {t}");
}

#[test]
fn solve_target_equals_the_column_of_solve() {
    let x = inputs(300, [1.0, 2.0, 0.5]);
    let (f, y) = planted(&x);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let solvers: Vec<Box<dyn Solver>> = vec![
        Box::new(Stlsq::new(0.01).unwrap()),
        Box::new(
            StlsqParams::new(0.05)
                .ridge_alpha(0.1)
                .unbias(true)
                .normalization(Normalization::Rms)
                .keep(vec![4])
                .check()
                .unwrap(),
        ),
        Box::new(
            StlsqParams::new(0.0)
                .per_target_thresholds(vec![0.01, 0.1, 0.3])
                .normalize(true)
                .check()
                .unwrap(),
        ),
        Box::new(Ols::new()),
        Box::new(Ols::ridge(0.5).unwrap()),
        Box::new(LassoParams::new(0.01).check().unwrap()),
        Box::new(
            LassoParams::new(0.005)
                .method(LassoMethod::CoordinateDescent)
                .normalization(Normalization::L2)
                .keep(vec![9])
                .unbias(true)
                .check()
                .unwrap(),
        ),
        Box::new(PerTarget::new(
            "stlsq",
            vec![
                Box::new(Stlsq::new(0.01).unwrap()),
                Box::new(Stlsq::new(0.1).unwrap()),
                Box::new(Stlsq::new(0.2).unwrap()),
            ],
        )),
    ];
    for s in &solvers {
        let all = s.solve(&p).unwrap();
        for t in 0..3 {
            assert_target_eq(&all, t, &s.solve_target(&p, t).unwrap());
        }
        let err = s.solve_target(&p, 3).unwrap_err().to_string();
        assert!(
            err.contains("target 3") && err.contains("3 targets"),
            "{err}"
        );
    }
}

#[test]
fn per_target_thresholds_equal_separate_fits() {
    let x = inputs(300, [1.0, 2.0, 0.5]);
    let (f, y) = planted(&x);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let lambdas = [0.01, 0.1, 0.002];
    let joint = StlsqParams::new(0.0)
        .per_target_thresholds(lambdas.to_vec())
        .check()
        .unwrap()
        .solve(&p)
        .unwrap();
    for (t, &l) in lambdas.iter().enumerate() {
        let alone = Stlsq::new(l).unwrap().solve(&p).unwrap();
        assert_eq!(joint.target(t), alone.target(t), "target {t}");
    }
    // The levels differ where it matters: target 0 keeps its 0.02 term at λ = 0.01 only.
    assert!(joint.support[(4, 0)]);
    assert!(!Stlsq::new(0.1).unwrap().solve(&p).unwrap().support[(4, 0)]);
}

#[test]
fn kept_terms_survive_the_threshold_and_the_penalty() {
    let x = inputs(300, [1.0, 2.0, 0.5]);
    let (f, y) = planted(&x);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    // Target 2 has 0.001·x0 (term 1): λ = 0.05 drops it, unless it is kept.
    let plain = Stlsq::new(0.05).unwrap().solve(&p).unwrap();
    assert!(!plain.support[(1, 2)]);
    let kept = StlsqParams::new(0.05)
        .keep(vec![1])
        .check()
        .unwrap()
        .solve(&p)
        .unwrap();
    assert!((0..3).all(|t| kept.support[(1, t)]));
    // The rest of target 2's support is unchanged, and its coefficients are the least squares
    // on it: 0.001 recovered to within the wiggle's effect.
    let support: Vec<usize> = (0..f.n_terms()).filter(|&j| kept.support[(j, 2)]).collect();
    assert_eq!(support, [1, 3, 9]);
    assert!(
        (kept.coefficients[(1, 2)] - 0.001).abs() < 5e-4,
        "{}",
        kept.coefficients
    );
    // An index that is no term is an error naming `keep`.
    let err = StlsqParams::new(0.05)
        .keep(vec![99])
        .check()
        .unwrap()
        .solve(&p);
    assert!(err.unwrap_err().to_string().contains("`keep`"));

    // LASSO: at an α that zeroes every penalised term, the kept term is still fitted, with the
    // intercept: the least squares on {1, x0}.
    let lasso = LassoParams::new(1e3).keep(vec![1]).check().unwrap();
    let sol = lasso.solve(&p).unwrap();
    let psi = f.eval(x.view()).unwrap();
    for t in 0..3 {
        let active: Vec<usize> = (0..f.n_terms()).filter(|&j| sol.support[(j, t)]).collect();
        assert_eq!(active, [0, 1], "target {t}");
        let reference = qr_lstsq(&psi, &y, t, &[0, 1]);
        for (k, &j) in [0, 1].iter().enumerate() {
            let c = sol.coefficients[(j, t)];
            assert!((c - reference[k]).abs() <= 1e-9 * (1.0 + reference[k].abs()));
        }
    }
}

#[test]
fn rms_and_l2_normalisation_agree_when_the_levels_are_scaled_by_root_m() {
    let x = inputs(400, [1.0, 3.0, 0.2]);
    let (f, y) = planted(&x);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let m = 400f64;
    for (lambda_rms, alpha_rms) in [(0.01, 0.0), (0.05, 0.0), (0.02, 4.0)] {
        let rms = StlsqParams::new(lambda_rms)
            .ridge_alpha(alpha_rms)
            .normalization(Normalization::Rms)
            .check()
            .unwrap()
            .solve(&p)
            .unwrap();
        // φ'_l2 = √m·φ'_rms: the same support at λ·√m, the same ridge at α/m.
        let l2 = StlsqParams::new(lambda_rms * m.sqrt())
            .ridge_alpha(alpha_rms / m)
            .normalization(Normalization::L2)
            .check()
            .unwrap()
            .solve(&p)
            .unwrap();
        assert_eq!(rms.support, l2.support, "λ_rms = {lambda_rms}");
        for (a, b) in rms.coefficients.iter().zip(&l2.coefficients) {
            assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
    // The LASSO: α/√m with the 2-norm scaling is α with the RMS one.
    let lasso = |alpha: f64, n: Normalization| {
        LassoParams::new(alpha)
            .normalization(n)
            .method(LassoMethod::CoordinateDescent)
            .check()
            .unwrap()
            .solve(&p)
            .unwrap()
    };
    let (rms, l2) = (
        lasso(0.002, Normalization::Rms),
        lasso(0.002 / m.sqrt(), Normalization::L2),
    );
    assert_eq!(rms.support, l2.support);
    for (a, b) in rms.coefficients.iter().zip(&l2.coefficients) {
        assert!((a - b).abs() <= 1e-7 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

fn scale_warnings(s: &Solution) -> Vec<&Diagnostic> {
    s.diagnostics
        .iter()
        .filter(|d| matches!(d, Diagnostic::ScaleDependentPenalty { .. }))
        .collect()
}

#[test]
fn scale_diagnostic_fires_only_for_unnormalised_penalties_on_disparate_columns() {
    // Positions in mm around 1000 (squares ~10⁶) beside angles of a few degrees.
    let x = inputs(300, [1.0, 1.0, 1.0]);
    let x_mm = Array2::from_shape_fn((300, 3), |(i, j)| {
        if j == 0 {
            1000.0 + 400.0 * x[(i, j)]
        } else {
            x[(i, j)]
        }
    });
    let (f, y) = planted(&x_mm);
    let p = LinearProblem::new(&f, x_mm.view(), y.view()).unwrap();
    let ridge = Ols::ridge(1.0).unwrap().solve(&p).unwrap();
    let w = scale_warnings(&ridge);
    assert_eq!(w.len(), 3);
    let Diagnostic::ScaleDependentPenalty {
        norm_ratio, solver, ..
    } = w[0]
    else {
        unreachable!()
    };
    assert!(
        *norm_ratio > 1e3 && solver == "ridge",
        "{norm_ratio} {solver}"
    );
    let lasso = LassoParams::new(0.1).check().unwrap().solve(&p).unwrap();
    assert_eq!(scale_warnings(&lasso).len(), 3);
    let enet = LassoParams::new(0.1).l1_ratio(0.5).check().unwrap();
    assert!(scale_warnings(&enet.solve(&p).unwrap()).iter().all(
        |d| matches!(d, Diagnostic::ScaleDependentPenalty { solver, .. } if solver == "elastic_net")
    ));
    let text = w[0].describe(&["y_tx".into()]);
    assert!(
        text.contains("`normalize`") && text.starts_with("y_tx"),
        "{text}"
    );
    // Not with normalisation, not without a penalty, not on columns of like scales.
    for quiet in [
        OlsParams::ridge(1.0)
            .normalize(true)
            .check()
            .unwrap()
            .solve(&p)
            .unwrap(),
        Ols::new().solve(&p).unwrap(),
        Stlsq::new(0.01).unwrap().solve(&p).unwrap(),
        LassoParams::new(0.1)
            .normalization(Normalization::Rms)
            .check()
            .unwrap()
            .solve(&p)
            .unwrap(),
    ] {
        assert!(scale_warnings(&quiet).is_empty());
    }
    let (f1, y1) = planted(&x);
    let like = LinearProblem::new(&f1, x.view(), y1.view()).unwrap();
    assert!(scale_warnings(&Ols::ridge(1.0).unwrap().solve(&like).unwrap()).is_empty());
}

/// Least squares of target `t` on the columns `support` of `psi`, by QR on Ψ[:, S].
fn qr_lstsq(psi: &Array2<f64>, y: &Array2<f64>, t: usize, support: &[usize]) -> Vec<f64> {
    ridge_qr(psi, y, t, support, 0.0)
}

/// argmin ‖y − Ψ_S w‖² + α‖w‖², by QR of `[Ψ_S; √α·I]` (the normal equations never formed).
fn ridge_qr(
    psi: &Array2<f64>,
    y: &Array2<f64>,
    t: usize,
    support: &[usize],
    alpha: f64,
) -> Vec<f64> {
    let (m, k) = (psi.nrows(), support.len());
    let extra = if alpha > 0.0 { k } else { 0 };
    let a = Mat::from_fn(m + extra, k, |i, c| {
        if i < m {
            psi[(i, support[c])]
        } else if i - m == c {
            alpha.sqrt()
        } else {
            0.0
        }
    });
    let b = Mat::from_fn(m + extra, 1, |i, _| if i < m { y[(i, t)] } else { 0.0 });
    let z = a.col_piv_qr().solve_lstsq(b);
    (0..k).map(|c| z[(c, 0)]).collect()
}

/// PySINDy's `STLSQ(threshold, alpha, max_iter, normalize_columns, unbias=True)` on the
/// materialised Ψ, one target at a time (its targets are independent).
fn pysindy_stlsq(
    psi: &Array2<f64>,
    y: &Array2<f64>,
    threshold: f64,
    alpha: f64,
    max_iter: usize,
    normalize_columns: bool,
) -> Array2<f64> {
    let n = psi.ncols();
    let norms: Vec<f64> = (0..n)
        .map(|j| {
            if normalize_columns {
                psi.column(j).dot(&psi.column(j)).sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let mut x = psi.clone();
    for (mut col, &d) in x.axis_iter_mut(Axis(1)).zip(&norms) {
        col /= d;
    }
    let mut coef = Array2::<f64>::zeros((n, y.ncols()));
    for t in 0..y.ncols() {
        let mut ind: Vec<usize> = (0..n).collect();
        for _ in 0..max_iter {
            if ind.is_empty() {
                break;
            }
            let w = ridge_qr(&x, y, t, &ind, alpha);
            let big: Vec<usize> = ind
                .iter()
                .zip(&w)
                .filter(|(_, c)| c.abs() >= threshold)
                .map(|(&j, _)| j)
                .collect();
            let unchanged = big.len() == ind.len();
            ind = big;
            if unchanged {
                break;
            }
        }
        // unbias: LinearRegression(fit_intercept=False) on the support.
        for (j, c) in ind.iter().zip(qr_lstsq(&x, y, t, &ind)) {
            coef[(*j, t)] = c / norms[*j];
        }
    }
    coef
}

#[test]
fn unbiased_stlsq_is_pysindys_stlsq() {
    let x = inputs(500, [1.0, 2.0, 0.5]);
    let (f, y) = planted(&x);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let psi = f.eval(x.view()).unwrap();
    for (threshold, alpha, normalize) in [
        (0.05, 0.05, false),
        (0.1, 0.05, false),
        (0.02, 5.0, false),
        (0.5, 0.05, true),
        (2.0, 0.5, true),
    ] {
        let stlsq = |unbias: bool| {
            StlsqParams::new(threshold)
                .ridge_alpha(alpha)
                .unbias(unbias)
                .max_iter(20)
                .normalize(normalize)
                .check()
                .unwrap()
                .solve(&p)
                .unwrap()
        };
        let ours = stlsq(true);
        let reference = pysindy_stlsq(&psi, &y, threshold, alpha, 20, normalize);
        for (a, b) in ours.coefficients.iter().zip(&reference) {
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1e-300) || (a == b),
                "λ {threshold} α {alpha}: {a} vs {b}\n{}\n{reference}",
                ours.coefficients
            );
        }
        assert!(ours.converged.iter().all(|&c| c));
        // Without the refit the result is the ridge fixed point, which differs.
        let ridge_point = stlsq(false);
        assert_eq!(ridge_point.support, ours.support);
        assert_ne!(ridge_point.coefficients, ours.coefficients);
    }
    let config = StlsqParams::new(0.05)
        .unbias(true)
        .check()
        .unwrap()
        .config();
    assert_eq!(config["unbias"], true);
    assert!(Stlsq::new(0.05).unwrap().config().get("unbias").is_none());
}

#[test]
fn library_term_names_resolve_with_near_names() {
    let f = Features::from_library(&Polynomial::new(2).unwrap(), 2).unwrap();
    let names = vec!["x_tx".to_string(), "x_ty".to_string()];
    assert_eq!(
        f.indices_of("keep", &["x_ty".into(), "x_tx".into()], &names)
            .unwrap(),
        [2, 1]
    );
    let err = f
        .indices_of("keep", &["x_tz".into()], &names)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`keep`") && err.contains("\"x_tz\"") && err.contains("x_tx"),
        "{err}"
    );
}
