//! Streaming input: `--stream` gives the model, the predictions, and the reports of cv, path,
//! select and compare, of reading the file whole, on CSV and NumPy files of several chunks (the chunks
//! are 64 Ki rows), in the direct and the residual form, with angles that cross ±180° (a second
//! pass); a bad value deep in a streamed file is reported by file, line and column and writes
//! nothing.

mod common;

use std::fs::File;
use std::path::{Path, PathBuf};

use common::{Fixture, fails, ok, read_json, s, sins, stderr};
use ndarray::{Array2, s};
use ndarray_npy::{NpzWriter, WriteNpyExt};

const INPUTS: &str = "x_tx,x_roll";
const TARGETS: &str = "y_tx,y_roll";
/// Three chunks and a part: the 70 % split ends inside the second.
const ROWS: usize = 150_000;

/// Rows of x_tx, x_roll, y_tx, y_roll; with `crossing`, the roll columns circle 180°.
fn values(crossing: bool) -> Array2<f64> {
    let wrap = |d: f64| if d > 180.0 { d - 360.0 } else { d };
    Array2::from_shape_fn((ROWS, 4), |(i, j)| {
        let t = i as f64;
        let x_tx = 1000.0 + 50.0 * (0.0013 * t).cos();
        let roll = if crossing { 178.0 } else { 0.0 } + 20.0 * (0.005 * t).sin();
        match j {
            0 => x_tx,
            1 => wrap(roll),
            2 => x_tx + 1.0 + 1e-3 * (x_tx - 1000.0).powi(2) + 0.1 * (0.7 * t).sin(),
            _ => wrap(roll + 0.5 + 1e-4 * x_tx + 0.01 * (1.3 * t).sin()),
        }
    })
}

fn write_csv(f: &Fixture, name: &str, v: &Array2<f64>, bad_row: Option<usize>) -> PathBuf {
    let mut text = String::from("x_tx,x_roll,y_tx,y_roll\n");
    for (i, row) in v.rows().into_iter().enumerate() {
        let mut cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
        if bad_row == Some(i) {
            cells[1] = "abc".into();
        }
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    f.write(name, &text)
}

/// `sins COMMAND` on the columns of `data`, then `extra`.
fn args<'a>(command: &'a str, data: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        command,
        "--data",
        data,
        "--inputs",
        INPUTS,
        "--targets",
        TARGETS,
    ];
    a.extend_from_slice(extra);
    a
}

/// A model file without its timings.
fn model(path: &Path) -> serde_json::Value {
    let mut m = read_json(path);
    let fit = m["fit"].as_object_mut().expect("a fit report");
    fit.remove("seconds");
    fit.remove("prepare_seconds");
    m
}

/// Asserts two models are the same but for coefficients within 1e-9 relative.
fn same_model(a: &Path, b: &Path) {
    let (mut a, mut b) = (model(a), model(b));
    let coefficients = |m: &mut serde_json::Value| -> Vec<f64> {
        let c = m["coefficients"].take();
        c.as_array()
            .expect("rows")
            .iter()
            .flat_map(|r| r.as_array().expect("a row").clone())
            .map(|v| v.as_f64().expect("a number"))
            .collect()
    };
    let (ca, cb) = (coefficients(&mut a), coefficients(&mut b));
    assert_eq!(ca.len(), cb.len());
    for (x, y) in ca.iter().zip(&cb) {
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(y.abs()),
            "coefficients {x} and {y}"
        );
    }
    assert_eq!(a, b);
}

/// `v`'s columns as a `.npz` archive, one member per column, deflated or stored.
fn write_npz(f: &Fixture, name: &str, v: &Array2<f64>, compressed: bool) -> PathBuf {
    let npz = f.path(name);
    let file = File::create(&npz).unwrap();
    let mut archive = if compressed {
        NpzWriter::new_compressed(file)
    } else {
        NpzWriter::new(file)
    };
    for (j, name) in ["x_tx", "x_roll", "y_tx", "y_roll"].iter().enumerate() {
        archive.add_array(*name, &v.column(j).to_owned()).unwrap();
    }
    archive.finish().unwrap();
    npz
}

/// Fits `data` whole and streamed with `extra`, and checks the models agree.
fn fits_alike(f: &Fixture, data: &Path, whole: Option<&Path>, extra: &[&str]) {
    let (m1, m2) = (f.path("whole.json"), f.path("streamed.json"));
    let reference = whole.unwrap_or(data);
    let mut a = args("fit", s(reference), &["--out", s(&m1)]);
    a.extend_from_slice(extra);
    ok(&sins(&a));
    let mut b = args("fit", s(data), &["--stream", "--out", s(&m2)]);
    b.extend_from_slice(extra);
    let o = sins(&b);
    ok(&o);
    assert!(!stderr(&o).contains('\u{1b}'), "no progress bar in a pipe");
    same_model(&m1, &m2);
}

const FIT: &[&str] = &["--degree", "2", "--threshold", "1e-6"];

#[test]
fn streamed_fits_equal_fits_in_memory() {
    let f = Fixture::new();
    let csv = write_csv(&f, "d.csv", &values(false), None);
    for extra in [
        &[FIT, &["--train-fraction", "0.7"]].concat(),
        &[FIT, &["--train-fraction", "1"]].concat(),
        &[FIT, &["--train-fraction", "0.7", "--residual"]].concat(),
        &[FIT, &["--train-fraction", "0.7", "--stable"]].concat(),
        &[
            FIT,
            &["--solver", "lasso", "--alpha", "0.01", "--normalize"],
        ]
        .concat(),
    ] {
        fits_alike(&f, &csv, None, extra);
    }
}

#[test]
fn angles_across_180_take_a_second_pass_and_still_agree() {
    let f = Fixture::new();
    let csv = write_csv(&f, "d.csv", &values(true), None);
    fits_alike(
        &f,
        &csv,
        None,
        &[FIT, &["--train-fraction", "0.7"]].concat(),
    );
    let m = read_json(&f.path("streamed.json"));
    let kinds: Vec<&str> = m["fit"]["angle_diagnostics"]
        .as_array()
        .expect("angle diagnostics")
        .iter()
        .map(|d| d["kind"].as_str().expect("a kind"))
        .collect();
    assert!(kinds.contains(&"crosses_wrap"), "{kinds:?}");
}

/// `v` as `d.npy` (all columns) and as `x.npy` (the first two) beside `y.npy` (the rest).
fn write_npy_files(f: &Fixture, v: &Array2<f64>) -> (PathBuf, PathBuf, PathBuf) {
    let npy = f.path("d.npy");
    v.write_npy(File::create(&npy).unwrap()).unwrap();
    let (x, y) = (f.path("x.npy"), f.path("y.npy"));
    v.slice(s![.., ..2])
        .to_owned()
        .write_npy(File::create(&x).unwrap())
        .unwrap();
    v.slice(s![.., 2..])
        .to_owned()
        .write_npy(File::create(&y).unwrap())
        .unwrap();
    (npy, x, y)
}

#[test]
fn numpy_files_stream_to_the_same_model() {
    let f = Fixture::new();
    let v = values(false);
    let csv = write_csv(&f, "d.csv", &v, None);
    let (npy, x, y) = write_npy_files(&f, &v);
    let extra = [FIT, &["--train-fraction", "0.7"]].concat();
    fits_alike(&f, &npy, Some(&csv), &extra);
    // Stored and deflated members both stream, each column through its own reader.
    for compressed in [false, true] {
        let npz = write_npz(&f, &format!("d{compressed}.npz"), &v, compressed);
        fits_alike(&f, &npz, Some(&csv), &extra);
        fits_alike(&f, &npz, None, &extra);
    }
    // Read whole, two .npy files give the CSV's model (tests/cli_npy.rs).
    fits_alike(
        &f,
        &x,
        None,
        &[extra.as_slice(), &["--targets-data", s(&y)]].concat(),
    );
}

/// The predictions of `model` on `data`, whole and streamed, as numbers.
fn predictions(f: &Fixture, model: &Path, data: &Path) -> (Vec<f64>, Vec<f64>) {
    let read = |p: &Path| -> Vec<f64> {
        let text = std::fs::read_to_string(p).expect("predictions");
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("y_tx,y_roll"));
        lines
            .flat_map(|l| l.split(',').map(|c| c.parse::<f64>().expect("a number")))
            .collect()
    };
    let (p1, p2) = (f.path("p1.csv"), f.path("p2.csv"));
    let run = |out: &Path, stream: bool| {
        let mut a = vec![
            "predict",
            "--model",
            s(model),
            "--data",
            s(data),
            "--out",
            s(out),
        ];
        if stream {
            a.push("--stream");
        }
        ok(&sins(&a));
    };
    run(&p1, false);
    run(&p2, true);
    (read(&p1), read(&p2))
}

#[test]
fn streamed_predictions_equal_predictions_in_memory() {
    let f = Fixture::new();
    let v = values(true);
    let csv = write_csv(&f, "d.csv", &v, None);
    let m = f.path("m.json");
    ok(&sins(&args(
        "fit",
        s(&csv),
        &[FIT, &["--train-fraction", "0.7", "--out", s(&m)]].concat(),
    )));
    let x = f.path("x.npy");
    v.slice(s![.., ..2])
        .to_owned()
        .write_npy(File::create(&x).unwrap())
        .unwrap();
    for data in [&csv, &x] {
        let (whole, streamed) = predictions(&f, &m, data);
        assert_eq!(whole.len(), ROWS * 2);
        assert_eq!(whole.len(), streamed.len());
        for (a, b) in whole.iter().zip(&streamed) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} and {b}");
        }
    }
}

#[test]
fn a_bad_value_deep_in_a_streamed_file_names_its_line_and_writes_nothing() {
    let f = Fixture::new();
    let v = values(false);
    // Row 100 000 (line 100 002) is in the second chunk, within the 70 % split.
    let csv = write_csv(&f, "bad.csv", &v, Some(100_000));
    let out = f.path("m.json");
    let needles = ["bad.csv", "100002", "x_roll"];
    let extra = [FIT, &["--train-fraction", "0.7", "--out", s(&out)]].concat();
    let whole = fails(&args("fit", s(&csv), &extra), &out, &needles);
    let streamed = fails(
        &args("fit", s(&csv), &[extra.as_slice(), &["--stream"]].concat()),
        &out,
        &needles,
    );
    assert_eq!(stderr(&whole), stderr(&streamed));
    // Predictions: nothing written, not even the rows before the bad one.
    let good = write_csv(&f, "good.csv", &v, None);
    let m = f.path("model.json");
    ok(&sins(&args(
        "fit",
        s(&good),
        &[FIT, &["--out", s(&m)]].concat(),
    )));
    let p = f.path("p.csv");
    fails(
        &[
            "predict",
            "--model",
            s(&m),
            "--data",
            s(&csv),
            "--out",
            s(&p),
            "--stream",
        ],
        &p,
        &needles,
    );
}

/// Asserts two JSON reports are the same but for numbers within 1e-9 relative (and timings).
fn same_report(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys = |o: &serde_json::Map<String, Value>| o.keys().cloned().collect::<Vec<_>>();
            assert_eq!(keys(x), keys(y), "the fields of {at}");
            for (k, v) in x.iter().filter(|(k, _)| !k.contains("seconds")) {
                same_report(v, &y[k], &format!("{at}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "the length of {at}");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                same_report(u, v, &format!("{at}[{i}]"));
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap_or(0.0), y.as_f64().unwrap_or(0.0));
            // A standard error over folds is the spread of nearly equal MAEs: it cancels
            // their digits (~3 here), so their rounding shows 1000 times larger in it.
            // A compare level is a grid point; STLSQ's grid ends at the least |φ| of a
            // least-squares fit on all terms, which on an ill-conditioned library (the cubic,
            // the trigonometric) is known to its conditioning only: a QR of Ψ in memory, a
            // TSQR streamed (1e-7 relative here). The same point is chosen: the models agree.
            let tol = if at.ends_with("standard_error") || at.contains(".levels[") {
                1e-6
            } else {
                1e-9
            };
            assert!(
                (x - y).abs() <= tol * x.abs().max(y.abs()),
                "{at}: {x} in memory, {y} streamed"
            );
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

/// Runs `command` on `data` in memory and streamed, with `extra`, and checks their JSON
/// (`--json`) and, for select, their models (`--out`) agree, and that they say the same.
fn evaluations_alike(f: &Fixture, command: &str, data: &Path, extra: &[&str]) {
    let run = |name: &str, stream: &[&str]| {
        let (json, model) = (
            f.path(&format!("{name}.json")),
            f.path(&format!("{name}-m.json")),
        );
        let mut a = args(command, s(data), &["--json", s(&json)]);
        if command == "select" {
            a.extend_from_slice(&["--out", s(&model)]);
        }
        a.extend_from_slice(extra);
        a.extend_from_slice(stream);
        let o = sins(&a);
        ok(&o);
        (json, model, o)
    };
    let (j1, m1, o1) = run("whole", &[]);
    let (j2, m2, o2) = run("streamed", &["--stream"]);
    let what = format!("{command} {}", extra.join(" "));
    same_report(&read_json(&j1), &read_json(&j2), &what);
    if command == "select" {
        // The chosen levels too are equal to rounding, not bit for bit.
        same_report(&model(&m1), &model(&m2), &what);
    }
    assert_eq!(stderr(&o1), stderr(&o2), "{what}");
}

#[test]
fn streamed_cv_path_and_select_equal_them_in_memory() {
    let f = Fixture::new();
    for crossing in [false, true] {
        let csv = write_csv(&f, "d.csv", &values(crossing), None);
        let alike = |command: &str, extra: &[&str]| evaluations_alike(&f, command, &csv, extra);
        // Three splits, one in each of the file's three chunks; residual; a QR factor.
        alike("cv", &[]);
        alike("cv", &["--residual", "--train-fractions", "0.2,0.9"]);
        alike("cv", &["--stable", "--degree", "3"]);
        // A holdout path, STLSQ and LASSO, direct and residual.
        alike("path", &["--n-points", "12"]);
        alike(
            "path",
            &["--solver", "lasso", "--residual", "--n-points", "12"],
        );
        // Rolling-origin folds, with a gap, the 1-SE rule, the residual form and a QR factor.
        alike("select", &["--solver", "lasso", "--n-points", "10"]);
        alike(
            "select",
            &[
                "--grid",
                "0.1,0.01,0.001,1e-5",
                "--gap",
                "100",
                "--rule",
                "1se",
            ],
        );
        alike(
            "select",
            &[
                "--residual",
                "--solver",
                "lasso",
                "--folds",
                "3",
                "--n-points",
                "10",
            ],
        );
        // STLSQ's default grid ends at the smallest |φ_OLS| of all rows, a coefficient known
        // only to the library's conditioning (1e-8 relative here, QR of Ψ against a TSQR): a
        // given grid compares the selection itself.
        alike(
            "select",
            &["--stable", "--folds", "4", "--grid", "0.01,0.001,1e-4"],
        );
    }
}

#[test]
fn a_streamed_comparison_equals_the_comparison_in_memory() {
    let f = Fixture::new();
    for crossing in [false, true] {
        let csv = write_csv(&f, "d.csv", &values(crossing), None);
        // The defaults: the baseline, STLSQ, LASSO and ridge at levels chosen by CV (direct and
        // residual), the cubic and trigonometric libraries (ill-conditioned here: their solves
        // fall back on R, a TSQR streamed), OLS.
        evaluations_alike(&f, "compare", &csv, &["--folds", "3"]);
        // The residual form at a fixed level, a restricted library, a tensor product, the
        // elastic net at a CV-chosen level by the 1-SE rule with a gap, another split.
        evaluations_alike(
            &f,
            "compare",
            &csv,
            &[
                "--variant",
                "residual=poly:2/stlsq:1e-4/residual",
                "--variant",
                "tx-only=poly:3@x_tx/ols",
                "--variant",
                "product=poly:1*trig:1@x_roll/ridge:0.01/normalize",
                "--variant",
                "net=poly:2/lasso:cv/normalize,l1_ratio=0.5,iter=500",
                "--variant",
                "residual-cv=poly:2/stlsq:cv/residual,iter=5",
                "--rule",
                "1se",
                "--gap",
                "100",
                "--n-points",
                "8",
                "--train-fraction",
                "0.6",
            ],
        );
    }
}

#[test]
fn numpy_files_stream_cv_path_and_select_alike() {
    let f = Fixture::new();
    let v = values(true);
    let (npy, x, y) = write_npy_files(&f, &v);
    evaluations_alike(&f, "cv", &npy, &["--residual"]);
    let npz = write_npz(&f, "d.npz", &v, true);
    evaluations_alike(&f, "cv", &npz, &["--residual"]);
    evaluations_alike(&f, "path", &x, &["--targets-data", s(&y)]);
    evaluations_alike(
        &f,
        "select",
        &x,
        &[
            "--targets-data",
            s(&y),
            "--solver",
            "lasso",
            "--n-points",
            "8",
        ],
    );
    let variants = [
        "--variant",
        "residual-cv=poly:2/lasso:cv/normalize,residual",
        "--variant",
        "cubic=poly:3/stlsq:0.01",
    ];
    evaluations_alike(&f, "compare", &npy, &variants);
    evaluations_alike(&f, "compare", &npz, &variants);
    evaluations_alike(
        &f,
        "compare",
        &x,
        &[variants.as_slice(), &["--targets-data", s(&y)]].concat(),
    );
}

#[test]
fn a_bad_value_deep_in_a_streamed_evaluation_names_its_line_and_writes_nothing() {
    let f = Fixture::new();
    let v = values(false);
    // Row 100 000 is a training row of every fold and split but the first (30 %); row 140 000
    // is a validation row only, met in the second pass.
    for bad in [100_000, 140_000] {
        let csv = write_csv(&f, "bad.csv", &v, Some(bad));
        let line = (bad + 2).to_string();
        let needles = ["bad.csv", line.as_str(), "x_roll"];
        let (json, model) = (f.path("out.json"), f.path("model.json"));
        for command in ["cv", "path", "select", "compare"] {
            let mut a = args(command, s(&csv), &["--json", s(&json)]);
            if command == "select" {
                a.extend_from_slice(&["--out", s(&model)]);
            }
            let whole = fails(&a, &json, &needles);
            a.push("--stream");
            let streamed = fails(&a, &json, &needles);
            assert!(!model.exists(), "{command}: no model written");
            assert_eq!(stderr(&whole), stderr(&streamed), "{command}, row {bad}");
        }
    }
}
