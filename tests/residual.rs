//! The residual form (a correction of the inputs that estimate the targets) and the uncorrected
//! baseline in every selection: the Rust API against closed-form expectations, and the CLI's
//! flags, files and errors.

mod common;

use std::path::Path;

use common::{Fixture, fails, ok, read_json, s, sins, stderr, stdout};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sins::core::{Dataset, FitOptions, ModelForm, Pairs, SparseModel, evaluate_splits_with};
use sins::library::Polynomial;
use sins::solvers::path::{Grid, holdout_path_with, lasso_family};
use sins::solvers::select::{Rule, cross_validate_with, refit_with, select};
use sins::solvers::{LassoParams, Ols, StlsqParams};

fn names(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{prefix}{i}")).collect()
}

/// Truth Y (m × 3, offsets like positions in mm) and an estimate X = Y + `error(y)` + noise.
fn planted(m: usize, seed: u64, error: impl Fn(&[f64], usize) -> f64, noise: f64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let offsets = [400.0, -250.0, 900.0];
    let y = Array2::from_shape_fn((m, 3), |(_, j)| offsets[j] + rng.random_range(-10.0..10.0));
    let mut x = y.clone();
    for i in 0..m {
        let row: Vec<f64> = y.row(i).to_vec();
        for j in 0..3 {
            x[(i, j)] += error(&row, j) + noise * rng.random_range(-1.0..1.0);
        }
    }
    Dataset::new(x, y, names("x", 3), names("y", 3)).unwrap()
}

/// Every prediction of `a` equals `b`'s to `rel` relative to the data's scale.
fn assert_same_predictions(a: &SparseModel, b: &SparseModel, x: &Array2<f64>, rel: f64) {
    let (pa, pb) = (a.predict(x.view()).unwrap(), b.predict(x.view()).unwrap());
    let scale = pb.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    let worst = (&pa - &pb).iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(worst <= rel * scale, "predictions differ by {worst:e}");
}

#[test]
fn residual_and_direct_agree_without_penalty_on_random_data() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (m, lib) = (300, Polynomial::new(2).unwrap());
    let x = Array2::from_shape_fn((m, 3), |_| rng.random_range(-2.0..2.0));
    let y = Array2::from_shape_fn((m, 3), |_| rng.random_range(-3.0..3.0));
    let data = Dataset::new(x.clone(), y, names("x", 3), names("y", 3)).unwrap();
    let residual = FitOptions::residual();
    let solvers: Vec<Box<dyn sins::core::Solver>> = vec![
        Box::new(Ols::new()),
        Box::new(StlsqParams::new(0.0).check().unwrap()),
        Box::new(LassoParams::new(0.0).check().unwrap()),
    ];
    for solver in &solvers {
        let direct = SparseModel::fit(&data, &lib, solver.as_ref()).unwrap();
        let corr = SparseModel::fit_with(&data, &lib, solver.as_ref(), &residual).unwrap();
        assert_same_predictions(&corr, &direct, &x, 1e-9);
        // The correction's coefficients are the direct ones less the identity.
        for t in 0..3 {
            let j = 1 + t; // the linear term of input t
            let d = direct.coefficients()[(j, t)] - corr.coefficients()[(j, t)];
            assert!((d - 1.0).abs() < 1e-8, "{}: {d}", solver.name());
        }
    }
}

#[test]
fn residual_model_file_round_trips_exactly() {
    let data = planted(200, 3, |y, j| 0.5 + 1e-3 * y[j] * y[(j + 1) % 3], 0.05);
    let pairs = Pairs::Given(vec![
        ("y0".into(), "x2".into()),
        ("y2".into(), "x0".into()),
        ("y1".into(), "x1".into()),
    ]);
    let options = FitOptions {
        residual: true,
        pairs,
        ..FitOptions::default()
    };
    let lib = Polynomial::new(2).unwrap();
    let model = SparseModel::fit_with(&data, &lib, &Ols::new(), &options).unwrap();
    let text = model.to_json().unwrap();
    let back = SparseModel::from_json(&text, Path::new("m.json")).unwrap();
    assert_eq!(back, model);
    assert_eq!(back.to_json().unwrap(), text);
    assert_eq!(
        back.predict(data.inputs()).unwrap(),
        model.predict(data.inputs()).unwrap()
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["format_version"], 2);
    assert_eq!(v["form"]["kind"], "residual");
    assert_eq!(
        v["form"]["pairs"],
        serde_json::json!([["y0", "x2"], ["y1", "x1"], ["y2", "x0"]])
    );
    assert!(model.equations()[0].starts_with("y0 = x2 + ("), "{model}");
    // A direct model's file has no "form" and stays version 1; a file without "form" is direct.
    let direct = SparseModel::fit(&data, &lib, &Ols::new()).unwrap();
    let direct_text = direct.to_json().unwrap();
    assert!(!direct_text.contains("\"form\""));
    assert_eq!(
        SparseModel::from_json(&direct_text, Path::new("d.json"))
            .unwrap()
            .form(),
        ModelForm::Direct
    );
    // Pairs naming an unknown input, or out of the targets' order, are refused.
    let edited = text.replace(
        "[\n        \"y0\",\n        \"x2\"",
        "[\n        \"y0\",\n        \"q\"",
    );
    assert_ne!(edited, text);
    let err = SparseModel::from_json(&edited, Path::new("m.json")).unwrap_err();
    assert!(err.to_string().contains("\"q\""), "{err}");
}

/// X = Y + 0.02·(y_t − c_t)² − 0.5 + noise: the planted error is quadratic in the truth, which
/// the quadratic library of X captures to first order.
fn quadratic_error(y: &[f64], j: usize) -> f64 {
    let c = [400.0, -250.0, 900.0][j];
    0.02 * (y[j] - c).powi(2) - 0.5
}

#[test]
fn residual_lasso_with_cv_recovers_the_planted_correction() {
    let data = planted(1500, 7, quadratic_error, 0.02);
    let lib = Polynomial::new(2).unwrap();
    let family = lasso_family(LassoParams::default().normalize(true));
    let grid = Grid::LogSpaced { n_points: 30 };
    let residual = FitOptions::residual();
    let cv = cross_validate_with(&data, &lib, &family, &grid, 4, 0, &residual).unwrap();
    let choices = select(&cv, Rule::Min);
    let model = refit_with(&data, &lib, &family, &choices, &residual).unwrap();
    let terms = model.term_names();
    for (t, c) in choices.iter().enumerate() {
        assert!(!c.keeps_uncorrected && !c.worse_than_uncorrected, "{c:?}");
        let u = c.uncorrected_mae.unwrap();
        assert!(c.mean_mae < 0.3 * u, "{} vs uncorrected {u}", c.mean_mae);
        // The planted term x_t^2 carries the correction's largest (normalised) weight.
        let square = terms.iter().position(|n| *n == format!("x{t}^2")).unwrap();
        let coef = model.coefficients()[(square, t)];
        assert!(coef < -0.01 && coef > -0.03, "x{t}^2: {coef}");
    }
    assert!(model.equations()[0].starts_with("y0 = x0 + ("));
}

#[test]
fn direct_lasso_that_loses_the_identity_is_flagged() {
    let data = planted(1500, 7, quadratic_error, 0.02);
    let lib = Polynomial::new(2).unwrap();
    // Unnormalised direct LASSO: the penalty shrinks the identity (x_t ≈ y_t at offsets of
    // hundreds of mm) toward a constant.
    let family = lasso_family(LassoParams::default());
    let options = FitOptions::default();
    let cv = cross_validate_with(
        &data,
        &lib,
        &family,
        &Grid::Given(vec![10.0]),
        4,
        0,
        &options,
    )
    .unwrap();
    let choices = select(&cv, Rule::OneStandardError);
    assert!(
        choices.iter().any(|c| c.worse_than_uncorrected),
        "{choices:?}"
    );
    let (t, c) = choices
        .iter()
        .enumerate()
        .find(|(_, c)| c.worse_than_uncorrected)
        .unwrap();
    let d = c.diagnostic(t, false).unwrap();
    let text = d.describe(&cv.targets);
    assert!(
        text.contains("--residual") && text.contains("--normalize"),
        "{text}"
    );
    assert!(text.contains(&cv.targets[t]), "{text}");
}

#[test]
fn selection_keeps_the_uncorrected_estimate_when_no_term_helps() {
    // X = Y + pure noise: no term of X predicts the error.
    let data = planted(3000, 9, |_, _| 0.0, 0.5);
    let lib = Polynomial::new(2).unwrap();
    let residual = FitOptions::residual();
    let grids = [
        (
            lasso_family(LassoParams::default().normalize(true)),
            Rule::OneStandardError,
        ),
        (
            sins::solvers::path::PathFamily::Stlsq(StlsqParams::default().normalize(true)),
            Rule::OneStandardError,
        ),
    ];
    for (family, rule) in grids {
        let grid = Grid::LogSpaced { n_points: 20 };
        let cv = cross_validate_with(&data, &lib, &family, &grid, 4, 0, &residual).unwrap();
        let choices = select(&cv, rule);
        let model = refit_with(&data, &lib, &family, &choices, &residual).unwrap();
        for (t, c) in choices.iter().enumerate() {
            assert!(c.keeps_uncorrected, "{c:?}");
            assert!(!c.worse_than_uncorrected);
            assert_eq!(c.written_mae(), c.uncorrected_mae.unwrap());
            assert_eq!(model.equations()[t], format!("y{t} = x{t}"));
        }
        assert_eq!(model.fit_report().nonzeros, vec![0, 0, 0]);
        assert_eq!(model.predict(data.inputs()).unwrap(), data.inputs());
        // The default grids reach a level that zeroes every (penalised) term on the problem
        // they are made for: STLSQ's first point has no term; the LASSO's keeps only its
        // unpenalised intercept. That level's error is the uncorrected one (or near it).
        let path = holdout_path_with(&data, &lib, &family, &grid, 0.7, &residual).unwrap();
        let limit = if cv.solver == "stlsq" { 0 } else { 1 };
        assert!(
            path.points[0].nonzeros.iter().all(|&n| n <= limit),
            "{path:?}"
        );
        let uncorrected = path.uncorrected_mae.clone().unwrap();
        for (m, u) in path.points[0].validation_mae.iter().zip(&uncorrected) {
            assert!((m - u).abs() <= 0.02 * u, "{m} vs {u}");
        }
    }
}

#[test]
fn cv_flags_splits_worse_than_uncorrected() {
    let data = planted(400, 5, |_, _| 0.0, 0.5);
    // A penalty that wipes the identity out in the direct form.
    let lasso = LassoParams::new(50.0).check().unwrap();
    let lib = Polynomial::new(1).unwrap();
    let report = evaluate_splits_with(&data, &[0.5], &lib, &lasso, &FitOptions::default()).unwrap();
    let split = &report.splits[0];
    let flagged: Vec<usize> = split
        .diagnostics
        .iter()
        .filter_map(|d| match d {
            sins::core::Diagnostic::WorseThanUncorrected {
                target,
                mae,
                uncorrected_mae,
                residual,
            } => {
                assert_eq!(*mae, split.corrected.mae[*target]);
                assert_eq!(*uncorrected_mae, split.baseline.mae[*target]);
                assert!(!residual);
                Some(*target)
            }
            _ => None,
        })
        .collect();
    assert_eq!(flagged, vec![0, 1, 2]);
    // The same penalty on the correction shrinks toward no correction (a constant offset at
    // most): as good as the uncorrected estimate to within its noise.
    let res = evaluate_splits_with(&data, &[0.5], &lib, &lasso, &FitOptions::residual()).unwrap();
    assert!(res.residual);
    let r = &res.splits[0];
    for (c, b) in r.corrected.mae.iter().zip(&r.baseline.mae) {
        assert!(*c <= 1.05 * b, "{c} vs {b}");
    }
    for (c, b) in split.corrected.mae.iter().zip(&split.baseline.mae) {
        assert!(*c > 2.0 * b, "{c} vs {b}");
    }
    assert_eq!(res.pairs[2], ("y2".to_string(), "x2".to_string()));
}

/// A CSV of the planted data set.
fn planted_csv(fx: &Fixture, error: impl Fn(&[f64], usize) -> f64, noise: f64) -> String {
    let d = planted(600, 11, error, noise);
    s(&fx.write("planted.csv", &d.to_csv_string().unwrap())).to_owned()
}

#[test]
fn cli_residual_fit_cv_path_and_select() {
    let fx = Fixture::new();
    let data = planted_csv(&fx, quadratic_error, 0.02);
    let cols = ["--inputs", "x0,x1,x2", "--targets", "y0,y1,y2"];
    let model = fx.path("model.json");
    let mut fit = vec!["fit", "--data", &data, "--solver", "ols", "--residual"];
    fit.extend(cols);
    fit.extend(["--pairs", "y1=x1,y0=x0,y2=x2", "--out", s(&model)]);
    let o = sins(&fit);
    ok(&o);
    assert!(stdout(&o).contains("y0 = x0 + ("), "{}", stdout(&o));
    assert_eq!(read_json(&model)["form"]["kind"], "residual");
    let pred = fx.path("pred.csv");
    ok(&sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        &data,
        "--out",
        s(&pred),
    ]));

    let cv_json = fx.path("cv.json");
    let mut cv = vec!["cv", "--data", &data, "--residual", "--solver", "lasso"];
    cv.extend(cols);
    cv.extend(["--alpha", "0.001", "--train-fractions", "0.5", "--json"]);
    cv.push(s(&cv_json));
    ok(&sins(&cv));
    assert_eq!(read_json(&cv_json)["residual"], true);
    // The direct LASSO with a large α loses the identity: the diagnostic names what to try.
    let mut direct = vec!["cv", "--data", &data, "--solver", "lasso", "--alpha", "50"];
    direct.extend(cols);
    let o = sins(&direct);
    ok(&o);
    assert!(
        stderr(&o).contains("worse than the uncorrected") && stderr(&o).contains("--residual"),
        "{}",
        stderr(&o)
    );

    let path_json = fx.path("path.json");
    let mut path = vec!["path", "--data", &data, "--residual", "--solver", "stlsq"];
    path.extend(cols);
    path.extend(["--n-points", "8", "--json", s(&path_json)]);
    let o = sins(&path);
    ok(&o);
    assert!(stdout(&o).contains("uncorrected"), "{}", stdout(&o));
    let v = read_json(&path_json);
    assert_eq!(v["form"], "residual");
    assert_eq!(v["uncorrected_mae"].as_array().unwrap().len(), 3);
    assert_eq!(v["points"][0]["nonzeros"], serde_json::json!([0, 0, 0]));
    assert_eq!(
        v["points"][0]["validation_mae"], v["uncorrected_mae"],
        "the empty correction is the uncorrected estimate"
    );

    let sel_json = fx.path("sel.json");
    let sel_model = fx.path("sel.json.model");
    for (residual, normalize) in [(true, true), (false, false)] {
        let mut sel = vec![
            "select", "--data", &data, "--solver", "lasso", "--folds", "3",
        ];
        sel.extend(cols);
        // Residual: α = 10 on unit-norm columns leaves only the intercept. Direct: α = 10⁶
        // shrinks the identity away.
        sel.extend([
            "--grid",
            if residual { "10" } else { "1e6" },
            "--rule",
            "1se",
        ]);
        if residual {
            sel.push("--residual");
        }
        if normalize {
            sel.push("--normalize");
        }
        sel.extend(["--out", s(&sel_model), "--json", s(&sel_json)]);
        let o = sins(&sel);
        ok(&o);
        let choices = read_json(&sel_json)["choices"].clone();
        for c in choices.as_array().unwrap() {
            assert!(c["uncorrected_mae"].as_f64().unwrap() > 0.0);
            assert_eq!(c["worse_than_uncorrected"], !residual, "{c}");
            assert_eq!(c["keeps_uncorrected"], residual, "{c}");
        }
        assert_eq!(
            stderr(&o).contains("is worse than the uncorrected"),
            !residual,
            "{}",
            stderr(&o)
        );
    }
}

#[test]
fn cli_pairs_errors_name_the_option_and_write_nothing() {
    let fx = Fixture::new();
    let data = planted_csv(&fx, |_, _| 0.0, 0.1);
    let out = fx.path("model.json");
    let base = |extra: &[&str]| {
        let mut a = vec!["fit", "--data", data.as_str(), "--out", s(&out)];
        a.extend(extra);
        a.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &["--inputs", "x0,x1", "--targets", "y0,y1,y2", "--residual"],
            &["--residual", "3 targets", "--pairs"],
        ),
        (
            &["--inputs", "x0,x1,x2", "--targets", "y0,y1", "--residual"],
            &[],
        ),
        (
            &[
                "--inputs",
                "x0,x1,x2",
                "--targets",
                "y0,y1",
                "--residual",
                "--pairs",
                "y0=x0,y0=x1",
            ],
            &["--pairs", "paired twice", "y0"],
        ),
        (
            &[
                "--inputs",
                "x0,x1,x2",
                "--targets",
                "y0,y1",
                "--residual",
                "--pairs",
                "y0=x0,y1=nope",
            ],
            &["--pairs", "\"nope\""],
        ),
        (
            &[
                "--inputs",
                "x0,x1,x2",
                "--targets",
                "y0,y1",
                "--residual",
                "--pairs",
                "y0=x0,y9=x1",
            ],
            &["--pairs", "\"y9\" is not a target"],
        ),
        (
            &[
                "--inputs",
                "x0,x1,x2",
                "--targets",
                "y0,y1",
                "--residual",
                "--pairs",
                "y0",
            ],
            &["--pairs", "target=input"],
        ),
    ];
    for (extra, needles) in cases {
        let args = base(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        if needles.is_empty() {
            // More inputs than targets pair by position: fine.
            ok(&sins(&args));
            std::fs::remove_file(&out).unwrap();
        } else {
            fails(&args, &out, needles);
        }
    }
    // --pairs without --residual on fit has no use: refused, not ignored.
    let args = base(&[
        "--inputs",
        "x0,x1,x2",
        "--targets",
        "y0,y1",
        "--pairs",
        "y0=x0,y1=x1",
    ]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    fails(&args, &out, &["--pairs", "--residual"]);
    // The selections omit the baseline with a note when targets cannot be paired.
    let json = fx.path("path.json");
    let o = sins(&[
        "path",
        "--data",
        &data,
        "--inputs",
        "x0,x1",
        "--targets",
        "y0,y1,y2",
        "--n-points",
        "4",
        "--json",
        s(&json),
    ]);
    ok(&o);
    assert!(
        stderr(&o).contains("no uncorrected baseline"),
        "{}",
        stderr(&o)
    );
    assert!(read_json(&json).get("uncorrected_mae").is_none());
}
