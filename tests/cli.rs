//! The `sins` command on real files: the happy paths and every bad input of the issue, each
//! with a non-zero exit, a message naming the problem, and no output file.

use std::path::Path;

mod common;
use common::{Fixture, TARGETS, fails, fit_args, on_columns, s, sins, stderr, stdout};

use sins::core::SparseModel;

#[test]
fn fit_writes_the_documented_model_json() {
    let f = Fixture::new();
    let data = f.poses(3000);
    let out = f.path("model.json");
    let mut args = fit_args(s(&data), s(&out));
    args.extend(["--train-fraction", "0.7"]);
    let o = sins(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("y_tx = "), "{}", stdout(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(json["inputs"].as_array().unwrap().len(), 6);
    assert_eq!(json["targets"][5], "y_yaw");
    let terms = json["terms"].as_array().unwrap();
    assert_eq!(terms.len(), 28);
    assert_eq!(terms[0], "1");
    assert_eq!(terms[1], "x_tx");
    assert_eq!(terms[7], "x_tx^2");
    assert_eq!(terms[8], "x_tx*x_ty");
    let coef = json["coefficients"].as_array().unwrap();
    assert_eq!(coef.len(), 28);
    assert!(coef.iter().all(|r| r.as_array().unwrap().len() == 6));
    assert!(json["fit"]["seconds"].as_f64().unwrap() > 0.0);
    assert!(json["fit"]["iterations"].as_u64().unwrap() >= 1);
    let nz = json["fit"]["nonzeros"].as_array().unwrap();
    assert_eq!(nz.len(), 6);
    // nonzeros agree with the coefficients.
    for (t, n) in nz.iter().enumerate() {
        let count = coef
            .iter()
            .filter(|r| r[t].as_f64().unwrap() != 0.0)
            .count() as u64;
        assert_eq!(n.as_u64().unwrap(), count);
    }
    // The model was fitted on the first ⌊0.7·3000⌋ rows.
    assert_eq!(json["fit"]["n_rows"], 2100);
}

#[test]
fn fit_recovers_a_planted_sparse_model() {
    let f = Fixture::new();
    // y = 2 - 3·a·b + 0.5·b², z = a (exactly; no noise).
    let mut text = String::from("a,b,y,z\n");
    for i in 0..200 {
        let a = (i as f64 * 0.37).sin() * 3.0;
        let b = (i as f64 * 0.11).cos() * 2.0 + 0.5;
        text.push_str(&format!(
            "{a},{b},{},{a}\n",
            2.0 - 3.0 * a * b + 0.5 * b * b
        ));
    }
    let data = f.write("planted.csv", &text);
    let out = f.path("m.json");
    let o = sins(&[
        "fit",
        "--data",
        s(&data),
        "--inputs",
        "a,b",
        "--targets",
        "y,z",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = SparseModel::load(&out).unwrap();
    let names = m.term_names();
    assert_eq!(names, ["1", "a", "b", "a^2", "a*b", "b^2"]);
    let c = m.coefficients();
    let expect_y = [2.0, 0.0, 0.0, 0.0, -3.0, 0.5];
    let expect_z = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    for j in 0..6 {
        assert!(
            (c[(j, 0)] - expect_y[j]).abs() < 1e-9,
            "y term {}: {}",
            names[j],
            c[(j, 0)]
        );
        assert!(
            (c[(j, 1)] - expect_z[j]).abs() < 1e-9,
            "z term {}: {}",
            names[j],
            c[(j, 1)]
        );
    }
    assert_eq!(m.fit_report().nonzeros, vec![3, 1]);
}

#[test]
fn predict_writes_one_column_per_target_and_matches_the_api() {
    let f = Fixture::new();
    let data = f.poses(1500);
    let model = f.path("model.json");
    assert!(sins(&fit_args(s(&data), s(&model))).status.success());
    let out = f.path("corrected.csv");
    let o = sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = sins::core::Table::read(&out).unwrap();
    assert_eq!(
        table.headers(),
        TARGETS.split(',').collect::<Vec<_>>().as_slice()
    );
    assert_eq!(table.n_rows(), 1500);
    let m = SparseModel::load(&model).unwrap();
    let expect = m
        .predict_table(&sins::core::Table::read(&data).unwrap())
        .unwrap();
    let got = table.columns(m.targets()).unwrap();
    assert_eq!(
        got, expect,
        "CSV output round-trips the predictions exactly"
    );
}

#[test]
fn cv_prints_the_tables_and_writes_the_json() {
    let f = Fixture::new();
    // Enough rows that even the 30 % split spans several trajectories.
    let data = f.poses(6000);
    let json = f.path("cv.json");
    let o = sins(&on_columns(
        "cv",
        s(&data),
        &["--train-fractions", "0.3,0.5,0.7", "--json", s(&json)],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("Table 1") && text.contains("Table 3") && text.contains("improvement"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let splits = v["splits"].as_array().unwrap();
    assert_eq!(splits.len(), 3);
    for (sp, (p, n)) in splits.iter().zip([(0.3, 1800), (0.5, 3000), (0.7, 4200)]) {
        assert_eq!(sp["train_fraction"].as_f64().unwrap(), p);
        assert_eq!(sp["n_train"].as_u64().unwrap(), n);
        assert_eq!(sp["n_validation"].as_u64().unwrap(), 6000 - n);
        for part in ["baseline", "corrected"] {
            assert_eq!(sp[part]["mae"].as_array().unwrap().len(), 6);
            assert_eq!(sp[part]["std"].as_array().unwrap().len(), 6);
        }
        assert_eq!(sp["nonzeros"].as_array().unwrap().len(), 6);
        // The planted errors are correctable: the model beats the baseline on every axis.
        for t in 0..6 {
            assert!(
                sp["corrected"]["mae"][t].as_f64().unwrap()
                    < sp["baseline"]["mae"][t].as_f64().unwrap()
            );
        }
    }
}

#[test]
fn bad_data_files_are_named_with_row_and_column() {
    let f = Fixture::new();
    let out = f.path("model.json");
    let fit = |data: &Path, needles: &[&str]| {
        fails(
            &[
                "fit",
                "--data",
                s(data),
                "--inputs",
                "a,b",
                "--targets",
                "y",
                "--out",
                s(&out),
            ],
            &out,
            needles,
        );
    };
    fit(&f.path("missing.csv"), &["missing.csv"]);
    fit(
        &f.write("nocol.csv", "a,c,y\n1,2,3\n"),
        &["\"b\"", "nocol.csv", "a, c, y"],
    );
    fit(
        &f.write("dup.csv", "a,b,b,y\n1,2,3,4\n"),
        &["\"b\"", "more than once"],
    );
    fit(
        &f.write("text.csv", "a,b,y\n1,2,3\n4,five,6\n"),
        &["text.csv", "line 3", "\"b\"", "five"],
    );
    fit(
        &f.write("empty.csv", "a,b,y\n1,,3\n"),
        &["line 2", "\"b\"", "empty"],
    );
    fit(
        &f.write("nan.csv", "a,b,y\n1,2,NaN\n"),
        &["line 2", "\"y\"", "finite"],
    );
    fit(
        &f.write("inf.csv", "a,b,y\n1,-inf,3\n"),
        &["line 2", "\"b\"", "finite"],
    );
    fit(
        &f.write("ragged.csv", "a,b,y\n1,2,3\n4,5\n"),
        &["ragged.csv", "line 3"],
    );
    fit(&f.write("norows.csv", "a,b,y\n"), &["no data rows"]);
    fit(&f.write("blank.csv", ""), &["header"]);
    // Duplicate names on the command line.
    let data = f.write("ok.csv", "a,b,y\n1,2,3\n");
    fails(
        &[
            "fit",
            "--data",
            s(&data),
            "--inputs",
            "a,a",
            "--targets",
            "y",
            "--out",
            s(&out),
        ],
        &out,
        &["\"a\""],
    );
}

#[test]
fn bad_parameters_are_refused_before_any_work() {
    let f = Fixture::new();
    let data = f.poses(100);
    let out = f.path("model.json");
    let with = |extra: &[&str], needles: &[&str]| {
        let mut a = fit_args(s(&data), s(&out));
        a.extend_from_slice(extra);
        fails(&a, &out, needles);
    };
    with(&["--train-fraction", "0"], &["--train-fraction"]);
    with(&["--train-fraction", "1.5"], &["--train-fraction"]);
    with(&["--train-fraction", "-0.2"], &["--train-fraction"]);
    with(&["--train-fraction", "NaN"], &["--train-fraction"]);
    with(&["--threshold", "-0.001"], &["--threshold"]);
    with(&["--threshold", "NaN"], &["--threshold"]);
    with(&["--threshold", "abc"], &["--threshold"]);
    with(&["--degree", "0"], &["--degree"]);
    with(&["--degree", "7"], &["--degree"]);
    with(&["--max-iter", "0"], &["max"]);
    // 100 rows × 0.2 = 20 rows for 28 terms.
    with(&["--train-fraction", "0.2"], &["20 training rows", "28"]);
    let json = f.path("cv.json");
    fails(
        &on_columns(
            "cv",
            s(&data),
            &["--train-fractions", "0.5,1.0", "--json", s(&json)],
        ),
        &json,
        &["--train-fractions", "(0, 1)"],
    );
}

#[test]
fn bad_model_files_are_refused() {
    let f = Fixture::new();
    let data = f.poses(300);
    let model = f.path("model.json");
    assert!(sins(&fit_args(s(&data), s(&model))).status.success());
    let out = f.path("corrected.csv");
    let predict = |m: &Path, d: &Path, needles: &[&str]| {
        fails(
            &["predict", "--model", s(m), "--data", s(d), "--out", s(&out)],
            &out,
            needles,
        );
    };
    let good = std::fs::read_to_string(&model).unwrap();
    let v2 = f.write(
        "v2.json",
        &good.replace("\"format_version\": 1", "\"format_version\": 2"),
    );
    predict(&v2, &data, &["v2.json", "format_version"]);
    let corrupt = f.write("corrupt.json", &good[..good.len() / 2]);
    predict(&corrupt, &data, &["corrupt.json", "corrupt"]);
    let renamed = f.write(
        "renamed.json",
        &good.replacen("\"x_tx^2\"", "\"x_tx^3\"", 1),
    );
    predict(&renamed, &data, &["renamed.json", "terms"]);
    predict(&f.path("absent.json"), &data, &["absent.json"]);
    let other = f.write("other.csv", "q,r\n1,2\n");
    predict(&model, &other, &["\"x_tx\"", "other.csv"]);
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    for cmd in [
        "fit",
        "predict",
        "cv",
        "reproduce",
        "marker",
        "detect",
        "target",
    ] {
        let o = sins(&[cmd, "--help"]);
        assert!(o.status.success());
        assert!(
            stdout(&o).contains("Example"),
            "{cmd} --help lacks an example"
        );
    }
}
