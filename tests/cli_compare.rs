//! `sins compare` on real files: the baseline's row equals `sins cv` at the same split, the
//! JSON contract, the Pareto plot, and bad variants refused before any work.

mod common;
use common::{Fixture, fails, ok, on_columns, read_json, s, sins, stdout};

fn compare_args<'a>(data: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    on_columns("compare", data, extra)
}

#[test]
fn the_baseline_row_equals_cv_at_the_same_split_and_the_json_keeps_its_contract() {
    let f = Fixture::new();
    let data = f.poses(3000);
    let (cmp, cv) = (f.path("compare.json"), f.path("cv.json"));
    let out = sins(&compare_args(
        s(&data),
        &[
            "--train-fraction",
            "0.6",
            "--variant",
            "cubic=poly:3/stlsq:0.001",
            "--variant",
            "lasso=poly:2/lasso:cv/normalize",
            "--folds",
            "3",
            "--json",
            s(&cmp),
        ],
    ));
    ok(&out);
    ok(&sins(&on_columns(
        "cv",
        s(&data),
        &["--train-fractions", "0.6", "--json", s(&cv)],
    )));
    let (cmp, cv) = (read_json(&cmp), read_json(&cv));
    let split = &cv["splits"][0];
    assert_eq!(cmp["train_fraction"], 0.6);
    assert_eq!(cmp["n_train"], split["n_train"]);
    assert_eq!(cmp["n_validation"], split["n_validation"]);
    // Same rows, same fit, same evaluation: equal to the last bit.
    assert_eq!(cmp["uncorrected"]["mae"], split["baseline"]["mae"]);
    assert_eq!(cmp["uncorrected"]["std"], split["baseline"]["std"]);
    let variants = cmp["variants"].as_array().unwrap();
    let names: Vec<&str> = variants
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["paper", "cubic", "lasso"]);
    let baseline = &variants[0];
    assert_eq!(baseline["spec"], "poly:2/stlsq:0.001/iter=10");
    assert_eq!(baseline["corrected"]["mae"], split["corrected"]["mae"]);
    assert_eq!(baseline["corrected"]["std"], split["corrected"]["std"]);
    assert_eq!(baseline["nonzeros"], split["nonzeros"]);
    assert!(
        baseline["ratio_to_baseline"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r == 1.0)
    );
    for v in variants {
        assert!(v["fit_seconds"].as_f64().unwrap() > 0.0);
        let terms = v["terms"].as_array().unwrap().len();
        assert_eq!(v["coefficients"].as_array().unwrap().len(), terms);
        // Ratios are the variant's MAE over the baseline's, per target.
        for t in 0..6 {
            let ratio = v["ratio_to_baseline"][t].as_f64().unwrap();
            let mae = v["corrected"]["mae"][t].as_f64().unwrap();
            let base = baseline["corrected"]["mae"][t].as_f64().unwrap();
            assert!((ratio - mae / base).abs() <= 1e-12 * ratio.abs());
        }
    }
    assert_eq!(variants[1]["terms"].as_array().unwrap().len(), 84);
    assert_eq!(variants[2]["parameter"], "alpha");
    assert_eq!(variants[2]["levels"].as_array().unwrap().len(), 6);
    let text = stdout(&out);
    assert!(text.contains("uncorrected") && text.contains("MAE / baseline's"));
}

#[test]
fn the_default_variants_and_the_pareto_plot() {
    let f = Fixture::new();
    let data = f.poses(2000);
    let plots = f.path("plots");
    let json = f.path("c.json");
    ok(&sins(&compare_args(
        s(&data),
        &["--folds", "3", "--plot", s(&plots), "--json", s(&json)],
    )));
    let names: Vec<String> = read_json(&json)["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap().to_owned())
        .collect();
    assert_eq!(
        names,
        [
            "paper",
            "stlsq-cv",
            "poly3-stlsq-cv",
            "trig-stlsq-cv",
            "lasso-cv",
            "ridge-cv",
            "ols",
            "residual-stlsq-cv",
            "residual-lasso-cv"
        ]
    );
    let png = std::fs::read(plots.join("pareto.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(plots.join("pareto.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("y_roll"));
    // The legend names every variant, whether or not its points had room for a name.
    for name in names
        .iter()
        .map(String::as_str)
        .chain(["uncorrected estimate"])
    {
        assert!(
            svg.contains(&format!("\n{name}\n</text>")),
            "{name} is not in the plot"
        );
    }
}

#[test]
fn bad_variants_are_refused_before_any_work() {
    let f = Fixture::new();
    let data = f.poses(300);
    let json = f.path("out.json");
    let d = s(&data);
    let j = s(&json);
    fails(
        &compare_args(d, &["--variant", "x=poly:2/stlsk", "--json", j]),
        &json,
        &["--variant x", "not a solver", "column 8", "       ^"],
    );
    fails(
        &compare_args(d, &["--variant", "poly:2/ols", "--json", j]),
        &json,
        &["--variant", "NAME=SPEC"],
    );
    fails(
        &compare_args(d, &["--variant", "paper=poly:2/ols", "--json", j]),
        &json,
        &["two variants are named \"paper\""],
    );
    fails(
        &compare_args(d, &["--variant", "uncorrected=poly:1/ols", "--json", j]),
        &json,
        &["\"uncorrected\" is the name of the uncorrected estimate's row"],
    );
    fails(
        &compare_args(d, &["--variant", "a=poly:9/ols", "--json", j]),
        &json,
        &["degree", "1 to"],
    );
    fails(
        &compare_args(d, &["--train-fraction", "1", "--json", j]),
        &json,
        &["--train-fraction"],
    );
    fails(
        &compare_args(d, &["--folds", "1", "--json", j]),
        &json,
        &["--folds"],
    );
    fails(
        &compare_args(d, &["--json", d]),
        &json,
        &["--json", "--data"],
    );
    // A library too large for the training rows: named, nothing written.
    fails(
        &compare_args(
            d,
            &[
                "--variant",
                "big=poly:4/ols",
                "--train-fraction",
                "0.3",
                "--json",
                j,
            ],
        ),
        &json,
        &["rows"],
    );
}

/// Targets listed in another order than their inputs: paired by position, each is compared with
/// another quantity, and a warning says so; `--pairs` pairs them by name, and then the
/// uncorrected row and a residual variant equal those of the same columns listed in order.
#[test]
fn pairs_by_name_give_the_in_order_results_and_mismatched_positions_are_warned_of() {
    let f = Fixture::new();
    let data = f.poses(1500);
    let (ordered, paired) = (f.path("ordered.json"), f.path("paired.json"));
    let variant = ["--variant", "r=poly:1/ols/residual"];
    let inputs = "x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw";
    let base = |targets: &'static str| {
        vec![
            "compare",
            "--data",
            s(&data),
            "--inputs",
            inputs,
            "--targets",
            targets,
        ]
    };
    let mut args = base("y_tx,y_yaw");
    args.extend(variant);
    args.extend(["--pairs", "y_tx=x_tx,y_yaw=x_yaw", "--json", s(&ordered)]);
    ok(&sins(&args));
    let mut args = base("y_yaw,y_tx");
    args.extend(variant);
    let by_position = sins(&args);
    ok(&by_position);
    let warning = String::from_utf8_lossy(&by_position.stderr);
    assert!(
        warning.contains("the target y_yaw is paired by position with the input x_tx")
            && warning.contains("give --pairs"),
        "{warning}"
    );
    args.extend(["--pairs", "y_yaw=x_yaw,y_tx=x_tx", "--json", s(&paired)]);
    let by_name = sins(&args);
    ok(&by_name);
    assert!(!String::from_utf8_lossy(&by_name.stderr).contains("paired by position"));
    let (ordered, paired) = (read_json(&ordered), read_json(&paired));
    let close = |a: &serde_json::Value, b: &serde_json::Value| {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1e-12),
            "{a} against {b}"
        );
    };
    for (t, swapped) in [(0, 1), (1, 0)] {
        close(
            &ordered["uncorrected"]["mae"][t],
            &paired["uncorrected"]["mae"][swapped],
        );
        let residual = |c: &serde_json::Value| c["variants"][1]["corrected"]["mae"].clone();
        close(&residual(&ordered)[t], &residual(&paired)[swapped]);
    }
}
