//! `--stable` on the CLI: solving from the accumulated R factor of `[Ψ | Y]` instead of the Gram
//! matrix gives the default's model where the Gram is well conditioned, and a more accurate one
//! where the Gram loses digits the default still trusts.

use std::path::Path;
mod common;
use common::{Fixture, fit_args, ok, s, sins};

use nalgebra::{DMatrix, DVector};
use sins::core::SparseModel;

fn fit(args: &[&str]) -> SparseModel {
    ok(&sins(args));
    let out = Path::new(args[args.iter().position(|a| *a == "--out").unwrap() + 1]);
    SparseModel::from_json(&std::fs::read_to_string(out).unwrap(), out).unwrap()
}

/// The largest |a − b| over the coefficients, relative to each target's largest |b|.
fn worst_difference(a: &SparseModel, b: &SparseModel) -> f64 {
    let (a, b) = (a.coefficients(), b.coefficients());
    assert_eq!(a.dim(), b.dim());
    (0..b.ncols())
        .map(|t| {
            let size = b.column(t).iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let diff = (&a.column(t) - &b.column(t)).mapv(f64::abs);
            diff.iter().fold(0.0_f64, |m, v| m.max(*v)) / size
        })
        .fold(0.0, f64::max)
}

#[test]
fn stable_gives_the_default_model_on_a_well_conditioned_problem() {
    let fx = Fixture::new();
    let data = fx.poses(3000);
    for solver in ["stlsq", "ols"] {
        let (plain, stable) = (fx.path("plain.json"), fx.path("stable.json"));
        let mut args = fit_args(s(&data), s(&plain));
        args.extend(["--solver", solver]);
        let a = fit(&args);
        let mut args = fit_args(s(&data), s(&stable));
        args.extend(["--solver", solver, "--stable"]);
        let b = fit(&args);
        assert_eq!(a.support(), b.support(), "{solver}");
        let worst = worst_difference(&b, &a);
        assert!(worst <= 1e-9, "{solver}: {worst:e}");
        // Neither run reports an ill-conditioned Gram: the paper's library passes the estimate.
        assert!(a.fit_report().diagnostics.is_empty());
        assert!(b.fit_report().diagnostics.is_empty());
    }
}

#[test]
fn stable_is_more_accurate_where_the_gram_loses_digits() {
    // Positions 500 ± 25 mm and the quadratic library (1, x, x²): the equilibrated Gram's
    // reciprocal condition is ~10⁻⁸, just inside what the default trusts to Cholesky, which
    // keeps about half the digits; QR on R keeps nearly all of them.
    let fx = Fixture::new();
    let m = 2000;
    let x: Vec<f64> = (0..m)
        .map(|i| 500.0 + 25.0 * (i as f64 / 37.0).sin())
        .collect();
    let y: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| 3.0 + 0.25 * v - 2e-4 * v * v + 1e-3 * ((i * 13) % 7) as f64)
        .collect();
    let mut csv = String::from("x,y\n");
    for (a, b) in x.iter().zip(&y) {
        csv.push_str(&format!("{a:.17e},{b:.17e}\n"));
    }
    let data = fx.write("offset.csv", &csv);
    let run = |name: &str, extra: &[&str]| {
        let out = fx.path(name);
        let mut args = vec![
            "fit",
            "--data",
            s(&data),
            "--inputs",
            "x",
            "--targets",
            "y",
            "--degree",
            "2",
            "--solver",
            "ols",
            "--out",
            s(&out),
        ];
        args.extend_from_slice(extra);
        let model = fit(&args);
        assert_eq!(model.term_names(), ["1", "x", "x^2"]);
        model.coefficients().column(0).to_vec()
    };
    let plain = run("plain.json", &[]);
    let stable = run("stable.json", &["--stable"]);
    // The reference: least squares on the materialised, equilibrated Ψ by nalgebra's SVD.
    let psi = DMatrix::from_fn(m, 3, |i, j| x[i].powi(j as i32));
    let norms: Vec<f64> = (0..3).map(|j| psi.column(j).norm()).collect();
    let scaled = DMatrix::from_fn(m, 3, |i, j| psi[(i, j)] / norms[j]);
    let svd = scaled.clone().svd(true, true);
    let rcond = (svd.singular_values.min() / svd.singular_values.max()).powi(2);
    assert!((1e-8..1e-7).contains(&rcond), "rcond {rcond:e}");
    let z = svd.solve(&DVector::from_vec(y.clone()), 0.0).unwrap();
    let reference: Vec<f64> = (0..3).map(|j| z[j] / norms[j]).collect();
    // Errors normwise in the equilibrated space (each coefficient times its column's norm).
    let error = |c: &[f64]| {
        let size = (0..3).fold(0.0_f64, |a, j| a.max((reference[j] * norms[j]).abs()));
        (0..3).fold(0.0_f64, |a, j| {
            a.max((c[j] - reference[j]).abs() * norms[j])
        }) / size
    };
    let (e_plain, e_stable) = (error(&plain), error(&stable));
    eprintln!("default (Cholesky) error {e_plain:e}, --stable (R) error {e_stable:e}");
    assert!(e_stable <= 1e-11, "--stable error {e_stable:e}");
    assert!(e_plain >= 100.0 * e_stable, "{e_plain:e} vs {e_stable:e}");
}

#[test]
fn stable_is_accepted_by_cv_path_and_select() {
    let fx = Fixture::new();
    let data = fx.poses(1500);
    for (command, extra) in [
        ("cv", &["--json", "cv.json"][..]),
        ("path", &["--json", "path.json", "--grid", "0.01,0.001"][..]),
        (
            "select",
            &[
                "--json",
                "select.json",
                "--grid",
                "0.01,0.001",
                "--out",
                "m.json",
            ][..],
        ),
    ] {
        let extra: Vec<String> = extra
            .iter()
            .map(|a| {
                if a.ends_with(".json") {
                    s(&fx.path(a)).to_owned()
                } else {
                    (*a).to_owned()
                }
            })
            .collect();
        let mut args = common::on_columns(command, s(&data), &["--stable"]);
        args.extend(extra.iter().map(String::as_str));
        ok(&sins(&args));
    }
}
