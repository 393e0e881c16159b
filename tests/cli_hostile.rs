//! What a hostile or careless user tried, each case a test: results that would be silently
//! wrong are errors naming the row and term, sizes are checked against stated limits before
//! anything is allocated, and messages say what the command line means.

use std::path::Path;

mod common;
use common::{
    Fixture, INPUTS, TARGETS, fails, fails_with, fit_args, ok, on_columns, read_json, s, sins,
    stderr,
};

/// The data set with one input cell replaced by `value` on data row `row` (1-based).
fn with_cell(f: &Fixture, name: &str, rows: usize, row: usize, value: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(f.poses(rows)).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut cells: Vec<String> = lines[row].split(',').map(str::to_owned).collect();
    cells[0] = value.to_owned();
    lines[row] = cells.join(",");
    f.write(name, &(lines.join("\n") + "\n"))
}

#[test]
fn a_prediction_that_overflows_is_an_error_naming_line_and_term() {
    let f = Fixture::new();
    let data = f.poses(200);
    let model = f.path("model.json");
    ok(&sins(&fit_args(s(&data), s(&model))));
    let huge = with_cell(&f, "huge.csv", 200, 7, "1e300");
    let out = f.path("corrected.csv");
    fails_with(
        1,
        &[
            "predict",
            "--model",
            s(&model),
            "--data",
            s(&huge),
            "--out",
            s(&out),
        ],
        &out,
        &["huge.csv, line 8", "x_tx^2", "inf"],
    );
}

#[test]
fn cv_and_path_refuse_non_finite_validation_errors() {
    let f = Fixture::new();
    // Row 150 of 200 is a validation row at every split.
    let huge = with_cell(&f, "huge.csv", 200, 150, "1e300");
    let json = f.path("out.json");
    let cv = fails_with(
        1,
        &on_columns("cv", s(&huge), &["--json", s(&json)]),
        &json,
        &["data row 150", "x_tx^2"],
    );
    // No 200-digit number anywhere in the message.
    assert!(stderr(&cv).len() < 400, "{}", stderr(&cv));
    fails_with(
        1,
        &on_columns("path", s(&huge), &["--json", s(&json)]),
        &json,
        &["data row 150", "inf"],
    );
}

#[test]
fn ridge_paths_need_a_grid() {
    let f = Fixture::new();
    let data = f.poses(200);
    let json = f.path("path.json");
    for cmd in ["path", "select"] {
        let mut args = vec![
            cmd,
            "--data",
            s(&data),
            "--inputs",
            INPUTS,
            "--targets",
            TARGETS,
            "--solver",
            "lasso",
            "--l1-ratio",
            "0",
        ];
        if cmd == "select" {
            args.extend(["--out", s(&json)]);
        } else {
            args.extend(["--json", s(&json)]);
        }
        fails_with(1, &args, &json, &["--l1-ratio", "--grid"]);
    }
    // With a grid it runs, and no point has α = 0 unless asked.
    ok(&sins(&on_columns(
        "path",
        s(&data),
        &[
            "--solver",
            "lasso",
            "--l1-ratio",
            "0",
            "--grid",
            "10,1,0.1",
            "--json",
            s(&json),
        ],
    )));
    let points = read_json(&json)["points"].as_array().unwrap().clone();
    assert_eq!(points.len(), 3);
}

/// A model file edited so that it no longer says what it means.
fn edited_model(
    f: &Fixture,
    name: &str,
    edit: impl Fn(&mut serde_json::Value),
) -> std::path::PathBuf {
    let data = f.poses(200);
    let model = f.path("good.json");
    if !model.exists() {
        ok(&sins(&fit_args(s(&data), s(&model))));
    }
    let mut v = read_json(&model);
    edit(&mut v);
    f.write(name, &v.to_string())
}

#[test]
fn inconsistent_model_files_are_refused() {
    let f = Fixture::new();
    let data = f.poses(200);
    let out = f.path("corrected.csv");
    let predict = |m: &Path, needles: &[&str]| {
        fails_with(
            1,
            &[
                "predict",
                "--model",
                s(m),
                "--data",
                s(&data),
                "--out",
                s(&out),
            ],
            &out,
            needles,
        );
    };
    let no_targets = edited_model(&f, "no_targets.json", |v| {
        v["targets"] = serde_json::json!([]);
        v["coefficients"] = serde_json::json!(vec![Vec::<f64>::new(); 28]);
        v["support"] = serde_json::json!(vec![Vec::<bool>::new(); 28]);
    });
    predict(&no_targets, &["no_targets.json", "no targets"]);
    let dup = edited_model(&f, "dup.json", |v| {
        v["targets"][1] = v["targets"][0].clone()
    });
    predict(&dup, &["dup.json", "y_tx", "more than once"]);
    let dup_in = edited_model(&f, "dup_in.json", |v| {
        v["inputs"][1] = v["inputs"][0].clone()
    });
    predict(&dup_in, &["dup_in.json"]);
    // A coefficient the equations would not show.
    let off = edited_model(&f, "off_support.json", |v| {
        v["support"][27][0] = false.into();
        v["coefficients"][27][0] = 0.5.into();
    });
    predict(&off, &["off_support.json", "outside the support"]);
    // A monomial with no factors, and one with an input twice.
    let empty = edited_model(&f, "empty_monomial.json", |v| {
        v["term_definitions"][1] = serde_json::json!({"kind": "monomial", "factors": []});
    });
    predict(&empty, &["empty_monomial.json", "at least one factor"]);
    let twice = edited_model(&f, "twice.json", |v| {
        v["term_definitions"][7] =
            serde_json::json!({"kind": "monomial", "factors": [[0, 1], [0, 1]]});
    });
    predict(&twice, &["twice.json", "x^2"]);
    // A string version is named as such, a BOM is harmless.
    let string_version = edited_model(&f, "string_version.json", |v| {
        v["format_version"] = "1".into();
    });
    predict(
        &string_version,
        &["string_version.json", "must be the number 1"],
    );
    let good = std::fs::read_to_string(f.path("good.json")).unwrap();
    let bom = f.write("bom.json", &format!("\u{feff}{good}"));
    ok(&sins(&[
        "predict",
        "--model",
        s(&bom),
        "--data",
        s(&data),
        "--out",
        s(&out),
    ]));
}

#[test]
fn iteration_counts_and_tiny_validation_sets_are_honest() {
    let f = Fixture::new();
    let data = f.poses(200);
    let model = f.path("model.json");
    let mut args = fit_args(s(&data), s(&model));
    args.extend(["--max-iter", "1"]);
    ok(&sins(&args));
    let fit = &read_json(&model)["fit"];
    assert_eq!(fit["iterations"], 1);
    // 0.999 of 200 rows leaves one validation row: no standard deviation, no ratio.
    let json = f.path("cv.json");
    fails_with(
        1,
        &on_columns(
            "cv",
            s(&data),
            &["--train-fractions", "0.999", "--json", s(&json)],
        ),
        &json,
        &["--train-fractions", "1 validation row"],
    );
}

#[test]
fn sizes_are_checked_against_stated_limits() {
    let f = Fixture::new();
    let data = f.poses(200);
    let json = f.path("out.json");
    for rows in ["18446744073709551615", "100000000000", "-5", "0"] {
        fails_with(
            1,
            &["reproduce", "--rows", rows, "--json", s(&json)],
            &json,
            &["--rows", "10000000"],
        );
    }
    for n in ["18446744073709551615", "10000000000", "-3", "0"] {
        fails_with(
            1,
            &on_columns("path", s(&data), &["--n-points", n, "--json", s(&json)]),
            &json,
            &["--n-points", "10000"],
        );
    }
    fails_with(
        1,
        &on_columns(
            "select",
            s(&data),
            &["--folds", "99999999999999999999", "--out", s(&json)],
        ),
        &json,
        &["--folds"],
    );
}

#[test]
fn negative_and_infinite_values_reach_the_range_checks() {
    let f = Fixture::new();
    let data = f.poses(200);
    let out = f.path("model.json");
    let with = |extra: &[&str], needles: &[&str]| {
        let mut a = fit_args(s(&data), s(&out));
        a.extend_from_slice(extra);
        fails_with(1, &a, &out, needles);
    };
    with(&["--threshold", "-inf"], &["--threshold", "-inf"]);
    with(&["--degree", "-1"], &["--degree", "-1", "1 to 6"]);
    with(&["--max-iter", "-2"], &["--max-iter"]);
    with(&["--solver", "lasso", "--alpha", "-0.5"], &["--alpha"]);
    with(&["--train-fraction", "-inf"], &["--train-fraction"]);
    // A word where a number belongs is command-line syntax: status 2.
    let mut a = fit_args(s(&data), s(&out));
    a.extend(["--degree", "two"]);
    fails_with(2, &a, &out, &["--degree"]);
}

#[test]
fn messages_name_the_options_the_command_has() {
    let f = Fixture::new();
    let data = f.poses(200);
    let json = f.path("out.json");
    // cv and path need a fraction strictly below 1.
    for (cmd, option) in [("cv", "--train-fractions"), ("path", "--train-fraction")] {
        for p in ["0", "1"] {
            fails_with(
                1,
                &[
                    cmd,
                    "--data",
                    s(&data),
                    "--inputs",
                    INPUTS,
                    "--targets",
                    TARGETS,
                    option,
                    p,
                    "--json",
                    s(&json),
                ],
                &json,
                &[option, "(0, 1)"],
            );
        }
    }
    // select has folds, not a training fraction: 7 folds of 200 rows leave 25 training rows.
    let o = fails_with(
        1,
        &on_columns("select", s(&data), &["--folds", "7", "--out", s(&json)]),
        &json,
        &["25 training rows", "--folds"],
    );
    assert!(!stderr(&o).contains("--train-fraction"), "{}", stderr(&o));
}

#[test]
fn huge_cells_and_wide_files_are_handled() {
    let f = Fixture::new();
    // A 2 MB cell is quoted by its first 60 characters.
    let cell = "7".repeat(2_000_000) + "x";
    let data = f.write("huge_cell.csv", &format!("x_tx,y_tx\n1,2\n{cell},3\n"));
    let out = f.path("model.json");
    let o = fails_with(
        1,
        &[
            "fit",
            "--data",
            s(&data),
            "--inputs",
            "x_tx",
            "--targets",
            "y_tx",
            "--degree",
            "1",
            "--out",
            s(&out),
        ],
        &out,
        &["line 3", "not a number", "2000001 bytes"],
    );
    assert!(
        stderr(&o).len() < 400,
        "{} bytes of stderr",
        stderr(&o).len()
    );
    // 100 000 columns: read in linear time (this takes seconds if the header check is
    // quadratic); only the named ones are parsed, and a missing name lists a few columns.
    let n = 100_000;
    let header: Vec<String> = (0..n).map(|i| format!("c{i}")).collect();
    let row = |k: usize| {
        (0..n)
            .map(|i| ((i + k) % 10).to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut text = header.join(",") + "\n";
    for k in 0..40 {
        text.push_str(&row(k));
        text.push('\n');
    }
    let wide = f.write("wide.csv", &text);
    ok(&sins(&[
        "fit",
        "--data",
        s(&wide),
        "--inputs",
        "c1,c99998",
        "--targets",
        "c5",
        "--degree",
        "1",
        "--out",
        s(&out),
    ]));
    std::fs::remove_file(&out).unwrap();
    let o = fails(
        &[
            "fit",
            "--data",
            s(&wide),
            "--inputs",
            "nope",
            "--targets",
            "c5",
            "--out",
            s(&out),
        ],
        &out,
        &["\"nope\"", "and 99980 more"],
    );
    assert!(stderr(&o).len() < 1000);
}

/// A column named both an input and a target is fitted (it is the user's choice) with a
/// warning that the model can copy it, and so is a residual pair of an angle and a length; an
/// empty cell names the usual reason for one.
#[test]
fn a_target_among_the_inputs_is_warned_of_and_an_empty_cell_explained() {
    let f = Fixture::new();
    let data = f.poses(200);
    let model = f.path("m.json");
    let o = sins(&[
        "fit",
        "--data",
        s(&data),
        "--inputs",
        "x_tx,y_tx",
        "--targets",
        "y_tx",
        "--out",
        s(&model),
    ]);
    ok(&o);
    assert!(
        stderr(&o).contains("the column y_tx is both an input and a target"),
        "{}",
        stderr(&o)
    );
    // The residual form pairing a length with an angle is warned of.
    let o = sins(&[
        "fit",
        "--data",
        s(&data),
        "--inputs",
        "x_tx,x_roll",
        "--targets",
        "y_tx",
        "--residual",
        "--pairs",
        "y_tx=x_roll",
        "--out",
        s(&model),
    ]);
    ok(&o);
    assert!(
        stderr(&o)
            .contains("pairs the target y_tx (not an angle) with the input x_roll (an angle)"),
        "{}",
        stderr(&o)
    );
    let empty = with_cell(&f, "empty.csv", 200, 9, "");
    fails_with(
        1,
        &fit_args(s(&empty), s(&model.with_extension("2.json"))),
        &model.with_extension("2.json"),
        &["line 10", "the cell is empty", "`missing` column"],
    );
}
