//! `sins path`, `sins select` and the solver options of `sins fit` on real files: the JSON
//! contracts, the λ/α semantics, and bad parameters refused with no output written.

use std::path::{Path, PathBuf};
mod common;
use common::{fails, ok, on_columns, s, sins};

use sins::core::SparseModel;

const INPUTS: &str = "x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw";
const TARGETS: &str = "y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw";

fn poses(dir: &Path) -> PathBuf {
    let p = dir.join("poses.csv");
    let d = sins::experiment::paper_dataset(4000, 5).unwrap();
    std::fs::write(&p, d.to_csv_string().unwrap()).unwrap();
    p
}

#[test]
fn path_json_has_one_point_per_grid_value() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let json = dir.path().join("path.json");
    let base = [
        "path",
        "--data",
        s(&data),
        "--inputs",
        INPUTS,
        "--targets",
        TARGETS,
    ];
    let mut args = base.to_vec();
    args.extend([
        "--solver",
        "stlsq",
        "--grid",
        "1,0.1,0.01,0.001",
        "--json",
        s(&json),
    ]);
    ok(&sins(&args));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    let mut previous = vec![0u64; 6];
    for (p, lambda) in points.iter().zip([1.0, 0.1, 0.01, 0.001]) {
        assert_eq!(p["lambda"].as_f64().unwrap(), lambda);
        assert_eq!(p["validation_mae"].as_array().unwrap().len(), 6);
        let nz: Vec<u64> = p["nonzeros"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .collect();
        // A smaller threshold never keeps fewer terms on this data.
        assert!(
            nz.iter().zip(&previous).all(|(a, b)| a >= b),
            "{nz:?} after {previous:?}"
        );
        previous = nz;
    }
    let mut args = base.to_vec();
    args.extend(["--solver", "lasso", "--n-points", "12", "--json", s(&json)]);
    ok(&sins(&args));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 12);
    assert!(points.iter().all(|p| p["alpha"].as_f64().unwrap() > 0.0));
    // At α_max every penalised term is zero: only the intercept remains.
    assert!(
        points[0]["nonzeros"]
            .as_array()
            .unwrap()
            .iter()
            .all(|n| n.as_u64().unwrap() <= 1)
    );
}

#[test]
fn select_writes_a_model_that_predicts() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let out = dir.path().join("model.json");
    let cv = dir.path().join("cv.json");
    for rule in ["min", "1se"] {
        ok(&sins(&on_columns(
            "select",
            s(&data),
            &[
                "--folds",
                "4",
                "--gap",
                "10",
                "--rule",
                rule,
                "--n-points",
                "8",
                "--out",
                s(&out),
                "--json",
                s(&cv),
            ],
        )));
        let m = SparseModel::load(&out).unwrap();
        assert_eq!(m.terms().len(), 28);
        assert!(cv.exists());
    }
}

#[test]
fn fit_accepts_every_solver_and_lasso_is_sparser_at_larger_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let nonzeros = |extra: &[&str]| -> Vec<usize> {
        let out = dir.path().join("m.json");
        let mut args = vec![
            "fit",
            "--data",
            s(&data),
            "--inputs",
            INPUTS,
            "--targets",
            TARGETS,
            "--out",
            s(&out),
        ];
        args.extend_from_slice(extra);
        ok(&sins(&args));
        SparseModel::load(&out)
            .unwrap()
            .fit_report()
            .nonzeros
            .clone()
    };
    assert_eq!(nonzeros(&["--solver", "ols"]), vec![28; 6]);
    assert_eq!(
        nonzeros(&["--solver", "ridge", "--alpha", "0.5"]),
        vec![28; 6]
    );
    let dense = nonzeros(&["--solver", "lasso", "--alpha", "0.001"]);
    let sparse = nonzeros(&["--solver", "lasso", "--alpha", "1"]);
    assert!(
        sparse.iter().zip(&dense).all(|(a, b)| a <= b) && sparse != dense,
        "{sparse:?} vs {dense:?}"
    );
    let normalized = nonzeros(&["--normalize", "--threshold", "1"]);
    assert!(normalized.iter().all(|&n| n >= 1));
}

#[test]
fn bad_solver_parameters_are_named_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let out = dir.path().join("out.json");
    let run = |args: &[String], needle: &str| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        fails(&args, &out, &[needle]);
    };
    let d = ["--data", s(&data), "--inputs", INPUTS, "--targets", TARGETS];
    let with = |cmd: &'static str, extra: &[&str]| -> Vec<String> {
        let mut a = vec![cmd.to_owned()];
        a.extend(d.iter().chain(extra).map(|x| x.to_string()));
        a
    };
    run(
        &with("fit", &["--solver", "lasso", "--out", s(&out)]),
        "--alpha",
    );
    // A bad grid value is named as --grid's, not as the solver's own option.
    run(
        &with("path", &["--grid", "0.1,-1", "--json", s(&out)]),
        "--grid = -1",
    );
    run(
        &with(
            "fit",
            &["--solver", "lasso", "--alpha", "-1", "--out", s(&out)],
        ),
        "--alpha",
    );
    run(
        &with(
            "fit",
            &["--solver", "ridge", "--alpha", "NaN", "--out", s(&out)],
        ),
        "--alpha",
    );
    run(
        &with("path", &["--grid", "0.1,-2", "--json", s(&out)]),
        "-2",
    );
    run(
        &with("path", &["--train-fraction", "1.5", "--json", s(&out)]),
        "--train-fraction",
    );
    run(
        &with("select", &["--folds", "1", "--out", s(&out)]),
        "--folds",
    );
    run(
        &with(
            "select",
            &["--solver", "lasso", "--l1-ratio", "2", "--out", s(&out)],
        ),
        "--l1-ratio",
    );
}

/// `sins fit` on `data` with `extra` options, writing `out`.
fn fit_with<'a>(data: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = common::fit_args(data, out);
    args.extend_from_slice(extra);
    args
}

#[test]
fn per_target_thresholds_keep_and_normalisation_flags() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let out = dir.path().join("model.json");
    // Six thresholds, the last one large: y_yaw loses terms the others keep.
    let lambdas = "0.001,0.001,0.001,0.001,0.001,0.5";
    ok(&sins(&fit_with(
        s(&data),
        s(&out),
        &["--threshold", lambdas],
    )));
    let per = SparseModel::load(&out).unwrap();
    assert_eq!(
        per.solver()["thresholds"],
        serde_json::json!([0.001, 0.001, 0.001, 0.001, 0.001, 0.5]),
        "{}",
        per.solver()
    );
    let one = dir.path().join("one.json");
    ok(&sins(&fit_with(s(&data), s(&one), &["--threshold", "0.5"])));
    let uniform = SparseModel::load(&one).unwrap();
    assert_eq!(
        per.coefficients().column(5),
        uniform.coefficients().column(5)
    );
    // A wrong count names the option and the number of targets; nothing is written.
    let bad = dir.path().join("bad.json");
    fails(
        &fit_with(s(&data), s(&bad), &["--threshold", "0.001,0.002"]),
        &bad,
        &["--threshold", "2 values", "6 targets"],
    );
    // --keep keeps x_tx in every target even at a threshold that would drop it elsewhere.
    let kept = dir.path().join("kept.json");
    ok(&sins(&fit_with(
        s(&data),
        s(&kept),
        &["--threshold", "100", "--keep", "x_tx,x_ty"],
    )));
    let m = SparseModel::load(&kept).unwrap();
    let names = m.term_names();
    let tx = names.iter().position(|t| t == "x_tx").unwrap();
    let ty = names.iter().position(|t| t == "x_ty").unwrap();
    for t in 0..6 {
        assert!(m.support()[(tx, t)] && m.support()[(ty, t)]);
    }
    assert!(m.support().column(5).iter().filter(|&&s| s).count() >= 2);
    fails(
        &fit_with(s(&data), s(&bad), &["--keep", "x_txx"]),
        &bad,
        &["--keep", "\"x_txx\"", "x_tx"],
    );
    // --normalize alone is the 2-norm; rms is accepted; anything else is refused.
    for (flag, json) in [
        (vec!["--normalize"], serde_json::json!(true)),
        (vec!["--normalize", "rms"], serde_json::json!("rms")),
        (vec!["--normalize=l2"], serde_json::json!(true)),
    ] {
        let o = dir.path().join("norm.json");
        ok(&sins(&fit_with(s(&data), s(&o), &flag)));
        let m = SparseModel::load(&o).unwrap();
        assert_eq!(m.solver()["normalize"], json, "{flag:?}");
    }
    fails(
        &fit_with(s(&data), s(&bad), &["--normalize", "max"]),
        &bad,
        &["--normalize"],
    );
}

#[test]
fn unbias_and_the_scale_warning() {
    let dir = tempfile::tempdir().unwrap();
    let data = poses(dir.path());
    let out = dir.path().join("model.json");
    let o = sins(&fit_with(
        s(&data),
        s(&out),
        &["--alpha", "0.05", "--unbias", "--threshold", "0.01"],
    ));
    ok(&o);
    assert_eq!(SparseModel::load(&out).unwrap().solver()["unbias"], true);
    // Ridge on raw millimetres and their squares: warned, in the CLI's words.
    let o = sins(&fit_with(
        s(&data),
        s(&out),
        &["--solver", "ridge", "--alpha", "1"],
    ));
    ok(&o);
    let err = common::stderr(&o);
    assert!(
        err.contains("scale-dependent") && err.contains("--normalize") && !err.contains('`'),
        "{err}"
    );
    let o = sins(&fit_with(
        s(&data),
        s(&out),
        &["--solver", "ridge", "--alpha", "1", "--normalize"],
    ));
    ok(&o);
    assert!(!common::stderr(&o).contains("scale-dependent"));
}
