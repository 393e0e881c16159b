//! `sins simulate` and `sins reproduce` on real files: the data set's columns, the ideal
//! scenario's exactness, determinism, scenario files, the report directory, and bad input.

mod common;
use common::{Fixture, fails_with, ok, read_json, s, sins, stdout};

use sins::core::Table;

const COLUMNS: &str = "t,trajectory,stop,visible_markers,x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw,\
                       y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw,missing";

fn column(table: &Table, name: &str) -> Vec<f64> {
    table
        .columns(&[name.to_owned()])
        .unwrap()
        .column(0)
        .to_vec()
}

#[test]
fn the_ideal_scenario_estimates_the_truth() {
    let f = Fixture::new();
    let out = f.path("ideal.csv");
    ok(&sins(&[
        "simulate",
        "--scenario",
        "ideal",
        "--samples",
        "400",
        "--seed",
        "3",
        "--out",
        s(&out),
    ]));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().next().unwrap(), COLUMNS);
    let table = Table::read(&out).unwrap();
    assert_eq!(table.n_rows(), 400);
    for axis in ["tx", "ty", "tz", "roll", "pitch", "yaw"] {
        let x = column(&table, &format!("x_{axis}"));
        let y = column(&table, &format!("y_{axis}"));
        let worst = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{axis}: {worst}");
    }
    // The scenario used is written beside the data, and reads back.
    let scenario = f.path("ideal.scenario.json");
    assert!(read_json(&scenario)["errors"].is_object());
}

#[test]
fn same_seed_same_bytes_and_a_scenario_file_reproduces_its_run() {
    let f = Fixture::new();
    let run = |args: &[&str], name: &str| {
        let out = f.path(name);
        let mut a = vec!["simulate", "--samples", "500", "--out", s(&out)];
        a.extend_from_slice(args);
        ok(&sins(&a));
        std::fs::read(out).unwrap()
    };
    let a = run(&["--seed", "9"], "a.csv");
    let b = run(&["--seed", "9"], "b.csv");
    let c = run(&["--seed", "10"], "c.csv");
    assert_eq!(a, b);
    assert_ne!(a, c);
    let scenario = f.path("a.scenario.json");
    let again = run(&["--seed", "9", "--scenario", s(&scenario)], "again.csv");
    assert_eq!(a, again);
    // Without --samples the file's own count holds: it reproduces the run by itself.
    let alone = f.path("alone.csv");
    ok(&sins(&[
        "simulate",
        "--seed",
        "9",
        "--scenario",
        s(&scenario),
        "--out",
        s(&alone),
    ]));
    assert_eq!(a, std::fs::read(&alone).unwrap());
    // The paper scenario's rows: the camera's errors are real, and stops are named.
    let table = Table::read(f.path("a.csv")).unwrap();
    let (x, y) = (column(&table, "x_tz"), column(&table, "y_tz"));
    let mae = x.iter().zip(&y).map(|(a, b)| (a - b).abs()).sum::<f64>() / x.len() as f64;
    assert!((3.0..60.0).contains(&mae), "{mae}");
}

#[test]
fn reproduce_writes_the_report_directory() {
    let f = Fixture::new();
    let dir = f.path("results");
    let o = sins(&["reproduce", "--samples", "6000", "--out", s(&dir)]);
    ok(&o);
    assert!(stdout(&o).contains("Table 3."));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for heading in [
        "### Table 1.",
        "### Table 2.",
        "### Table 3.",
        "### Table 4.",
    ] {
        assert!(report.contains(heading), "{heading}");
    }
    assert!(report.contains("| LM (paper) | 9.84 (9.86)"));
    assert!(report.contains("](figure4_position.png)"));
    let tables = read_json(&dir.join("tables.json"));
    let splits = tables["splits"].as_array().unwrap();
    assert_eq!(splits.len(), 3);
    for key in [
        "train_fraction",
        "n_train",
        "n_validation",
        "baseline",
        "corrected",
        "nonzeros",
    ] {
        assert!(!splits[0][key].is_null(), "{key}");
    }
    assert_eq!(tables["paper"]["tables"][2]["lm_mae"][0], 10.11);
    assert_eq!(
        tables["table4"]["coefficients"].as_array().unwrap().len(),
        28
    );
    assert!(tables["scenario"]["rig"].is_object());
    assert_eq!(tables["simulation"]["samples"], 6000);
    let data = Table::read(dir.join("dataset.csv")).unwrap();
    assert_eq!(data.n_rows(), 6000);
    for stem in ["figure4_position", "figure5_orientation"] {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("LM + SINS"));
    }
    assert!(dir.join("scenario.json").exists());
    common::assert_no_temporaries(&dir);
}

#[test]
fn bad_scenarios_and_sizes_are_refused_before_any_work() {
    let f = Fixture::new();
    let out = f.path("data.csv");
    let bad = f.write(
        "bad.json",
        r#"{"errors": {"corner_noise": {"sigma_px": -1}}}"#,
    );
    fails_with(
        1,
        &["simulate", "--scenario", s(&bad), "--out", s(&out)],
        &out,
        &["errors.corner_noise.sigma_px"],
    );
    let unknown = f.write("unknown.json", r#"{"camara": {}}"#);
    fails_with(
        1,
        &["simulate", "--scenario", s(&unknown), "--out", s(&out)],
        &out,
        &["camara"],
    );
    fails_with(
        1,
        &[
            "simulate",
            "--scenario",
            s(&f.path("absent.json")),
            "--out",
            s(&out),
        ],
        &out,
        &["absent.json"],
    );
    for n in ["1", "-4", "99999999999"] {
        fails_with(
            1,
            &["simulate", "--samples", n, "--out", s(&out)],
            &out,
            &["--samples"],
        );
    }
    // The data may not overwrite the scenario it was made from.
    let scenario = f.write("mine.json", "{}");
    fails_with(
        1,
        &[
            "simulate",
            "--scenario",
            s(&scenario),
            "--out",
            s(&scenario),
        ],
        &f.path("never.csv"),
        &["--scenario"],
    );
    assert_eq!(std::fs::read_to_string(&scenario).unwrap(), "{}");
    // A report directory that is a file.
    let file = f.write("plain", "x");
    fails_with(
        1,
        &["reproduce", "--samples", "100", "--out", s(&file)],
        &f.path("never"),
        &["not a directory"],
    );
}
