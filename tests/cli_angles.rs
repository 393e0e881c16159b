//! `--angles` on `fit`, `cv`, `path` and `select`: angle columns by name by default, declared,
//! or none (the old behaviour); diagnostics for ±180° and gimbal lock; errors that name the
//! flag.

mod common;

use common::{Fixture, fails, ok, read_json, s, sins, stderr};

/// Rows of x_tx, x_roll, x_pitch and y_tx, y_roll, y_pitch: roll centred at `roll`° (±4°,
/// wrapped to (−180°, 180°]) and pitch at `pitch`° (±2°); y = x + small offsets.
fn csv(rows: usize, roll: f64, pitch: f64) -> String {
    let wrap = sins_core::angles::wrap;
    let mut out = String::from("x_tx,x_roll,x_pitch,y_tx,y_roll,y_pitch\n");
    for i in 0..rows {
        let t = i as f64;
        let tx = 50.0 * (0.013 * t).cos();
        let r = wrap(roll + 4.0 * (0.05 * t).sin() + 0.3 * (0.31 * t).cos());
        let p = pitch + 2.0 * (0.07 * t).sin();
        let y_roll = wrap(r + 0.5 + 0.01 * tx);
        out.push_str(&format!("{tx},{r},{p},{},{y_roll},{}\n", tx + 1.0, p - 0.2));
    }
    out
}

const INPUTS: &str = "x_tx,x_roll,x_pitch";
const TARGETS: &str = "y_tx,y_roll,y_pitch";

/// `COMMAND --data DATA --inputs … --targets … --degree 1` and `extra`.
fn args<'a>(command: &'a str, data: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        command,
        "--data",
        data,
        "--inputs",
        INPUTS,
        "--targets",
        TARGETS,
        "--degree",
        "1",
    ];
    args.extend_from_slice(extra);
    args
}

/// Runs `sins` with [`args`].
fn run(command: &str, data: &str, extra: &[&str]) -> std::process::Output {
    sins(&args(command, data, extra))
}

/// `sins fit` with the threshold low enough to keep the planted terms, writing `out`.
fn fit(data: &str, out: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["--threshold", "1e-6", "--out", out];
    args.extend_from_slice(extra);
    run("fit", data, &args)
}

#[test]
fn fit_unwraps_angles_by_name_and_predict_wraps_back() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(300, 179.0, 10.0));
    let model = f.path("m.json");
    let o = fit(s(&data), s(&model), &[]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("warning: x_roll:") && err.contains("cross ±180°"),
        "{err}"
    );
    assert!(
        err.contains("warning: y_roll:") && !err.contains("gimbal"),
        "{err}"
    );
    let m = read_json(&model);
    let angles = &m["angles"];
    let columns = |part: &str| -> Vec<String> {
        angles[part]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["column"].as_str().unwrap().to_owned())
            .collect()
    };
    assert_eq!(columns("inputs"), ["x_roll", "x_pitch"]);
    assert_eq!(columns("targets"), ["y_roll", "y_pitch"]);
    let centre = angles["inputs"][0]["centre"].as_f64().unwrap();
    assert!(sins_core::angles::angle_difference(centre, 179.0).abs() < 1.0);
    assert_eq!(m["fit"]["angle_diagnostics"][0]["kind"], "crosses_wrap");

    // Predictions are wrapped to (−180°, 180°] and match the wrapped truth.
    let pred = f.path("p.csv");
    ok(&sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--out",
        s(&pred),
    ]));
    let p = sins_core::Table::read(&pred).unwrap();
    let t = sins_core::Table::read(&data).unwrap();
    let col = |table: &sins_core::Table, c: &str| table.columns(&[c.to_owned()]).unwrap();
    let (pr, tr) = (col(&p, "y_roll"), col(&t, "y_roll"));
    for (a, b) in pr.iter().zip(tr.iter()) {
        assert!(*a > -180.0 && *a <= 180.0);
        assert!(
            sins_core::angles::angle_difference(*a, *b).abs() < 1e-6,
            "{a} vs {b}"
        );
    }
}

#[test]
fn angles_none_restores_the_plain_fit() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(300, 179.0, 10.0));
    let model = f.path("m.json");
    let o = fit(s(&data), s(&model), &["--angles", "none"]);
    ok(&o);
    assert!(!stderr(&o).contains("±180°"), "{}", stderr(&o));
    let m = read_json(&model);
    assert!(m.get("angles").is_none() && m["fit"].get("angle_diagnostics").is_none());
    // Away from ±180° the default and `none` give the same model.
    let calm = f.write("calm.csv", &csv(300, 20.0, 10.0));
    let (a, b) = (f.path("a.json"), f.path("b.json"));
    ok(&fit(s(&calm), s(&a), &[]));
    ok(&fit(s(&calm), s(&b), &["--angles", "none"]));
    let (a, b) = (read_json(&a), read_json(&b));
    assert_eq!(a["coefficients"], b["coefficients"]);
    assert!(a.get("angles").is_some() && b.get("angles").is_none());
}

#[test]
fn cv_wraps_errors_and_none_does_not() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(400, 179.0, 10.0));
    let run = |extra: &[&str], json: &str| {
        let out = f.path(json);
        let mut options = vec!["--threshold", "1e-6", "--train-fractions", "0.5,0.7"];
        options.extend_from_slice(&["--json", s(&out)]);
        options.extend_from_slice(extra);
        let o = run("cv", s(&data), &options);
        ok(&o);
        (read_json(&out), stderr(&o))
    };
    let (wrapped, err) = run(&[], "w.json");
    assert!(err.contains("(in 2 of the 2 splits)"), "{err}");
    for split in wrapped["splits"].as_array().unwrap() {
        // y_roll: the baseline |x_roll − y_roll| is under 1.1° wrapped; the model is exact.
        assert!(
            split["baseline"]["max"][1].as_f64().unwrap() < 1.1,
            "{split}"
        );
        assert!(
            split["corrected"]["mae"][1].as_f64().unwrap() < 1e-6,
            "{split}"
        );
    }
    let (plain, err) = run(&["--angles", "none"], "p.json");
    assert!(!err.contains("±180°"), "{err}");
    let split = &plain["splits"][1];
    assert!(
        split["baseline"]["max"][1].as_f64().unwrap() > 300.0,
        "{split}"
    );
    assert!(split.get("angle_diagnostics").is_none());
    // Declared explicitly: only y_roll is an angle, so only its errors are wrapped.
    let (declared, _) = run(&["--angles", "y_roll"], "d.json");
    assert!(
        declared["splits"][1]["baseline"]["max"][1]
            .as_f64()
            .unwrap()
            < 1.1
    );
}

#[test]
fn path_and_select_take_angles() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(400, -179.0, 10.0));
    let json = f.path("path.json");
    let o = run("path", s(&data), &["--grid", "1e-6", "--json", s(&json)]);
    ok(&o);
    assert!(stderr(&o).contains("cross ±180°"), "{}", stderr(&o));
    let p = read_json(&json);
    assert!(
        p["points"][0]["validation_mae"][1].as_f64().unwrap() < 1e-6,
        "{p}"
    );
    assert_eq!(p["angle_diagnostics"][0]["column"], "x_roll");
    let none = ["--grid", "1e-6", "--json", s(&json), "--angles", "none"];
    let o = run("path", s(&data), &none);
    ok(&o);
    let p = read_json(&json);
    assert!(
        p["points"][0]["validation_mae"][1].as_f64().unwrap() > 1.0,
        "{p}"
    );
    assert!(p.get("angle_diagnostics").is_none());

    let model = f.path("m.json");
    let grid = ["--grid", "1e-6,1e-3", "--folds", "3", "--out", s(&model)];
    let o = run("select", s(&data), &grid);
    ok(&o);
    assert!(stderr(&o).contains("warning: x_roll:"), "{}", stderr(&o));
    assert_eq!(
        read_json(&model)["angles"]["targets"][0]["column"],
        "y_roll"
    );
}

#[test]
fn gimbal_lock_is_reported_for_pitch_columns() {
    let f = Fixture::new();
    let near = f.write("near.csv", &csv(200, 20.0, 84.0));
    let o = fit(s(&near), s(&f.path("m.json")), &[]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("warning: x_pitch:") && err.contains("gimbal lock"),
        "{err}"
    );
    assert!(!err.contains("±180°"), "{err}");
    let far = f.write("far.csv", &csv(200, 20.0, 80.0));
    let o = fit(s(&far), s(&f.path("n.json")), &[]);
    ok(&o);
    assert!(!stderr(&o).contains("gimbal"), "{}", stderr(&o));
}

#[test]
fn bad_angle_declarations_are_refused_before_any_output() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(50, 0.0, 0.0));
    let out = f.path("m.json");
    let with = |extra: &[&'static str]| {
        let mut v = vec!["--out", s(&out)];
        v.extend_from_slice(extra);
        args("fit", s(&data), &v)
    };
    fails(
        &with(&["--angles", "x_roll,z_yaw"]),
        &out,
        &[
            "--angles z_yaw",
            "not one of the --inputs or --targets",
            "x_pitch",
        ],
    );
    fails(
        &with(&["--angles", "none,x_roll"]),
        &out,
        &["--angles none"],
    );
    fails(
        &with(&["--angles", "x_roll,,y_roll"]),
        &out,
        &["empty column name"],
    );
    let cv = args("cv", s(&data), &["--angles", "bogus"]);
    fails(&cv, &out, &["--angles bogus"]);
}

#[test]
fn trig_takes_the_declared_angles_in_degrees() {
    let f = Fixture::new();
    let data = f.write("d.csv", &csv(300, 20.0, 10.0));
    // Which inputs of `trig:1@x_roll` the model file says are in degrees, under `extra`.
    let degrees = |name: &str, extra: &[&str]| {
        let model = f.path(name);
        let mut args = vec!["fit", "--data", s(&data), "--inputs", INPUTS, "--targets"];
        args.extend([
            TARGETS,
            "--library",
            "poly:1+trig:1@x_roll",
            "--out",
            s(&model),
        ]);
        args.extend_from_slice(extra);
        ok(&sins(&args));
        let config = &read_json(&model)["library_config"]["parts"][1]["library"];
        assert_eq!(config["kind"], "trigonometric");
        config["angle_inputs"].as_array().unwrap().len()
    };
    assert_eq!(degrees("by_name.json", &[]), 1);
    assert_eq!(degrees("none.json", &["--angles", "none"]), 0);
    assert_eq!(degrees("other.json", &["--angles", "x_pitch"]), 0);
    assert_eq!(degrees("named.json", &["--angles", "x_roll"]), 1);
}
