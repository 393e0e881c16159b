//! Angle columns through the whole fit path (library, solver, model, evaluation, paths): a
//! planted model whose roll series crosses ±180° is fitted as well as the same model away
//! from it.

use ndarray::Array2;
use sins::prelude::*;
use sins_core::FitOptions;
use sins_core::angles::{AngleColumns, angle_difference, wrap};
use sins_solvers::path::{Grid, PathFamily, holdout_path};
use sins_solvers::select::{Rule, cross_validate, refit, select};

/// `m` rows of inputs x_tx (mm), x_roll (degrees, `centre` ± 4°, wrapped to (−180°, 180°]) and
/// targets y_tx = x_tx + 1, y_roll = x_roll + 0.5 + 0.01·x_tx (wrapped), angles by name.
fn planted(centre: f64, m: usize) -> Dataset {
    let x = Array2::from_shape_fn((m, 2), |(i, j)| {
        let t = i as f64;
        if j == 0 {
            50.0 * (0.013 * t).cos()
        } else {
            wrap(centre + 4.0 * (0.05 * t).sin() + 0.3 * (0.31 * t).cos())
        }
    });
    let y = Array2::from_shape_fn((m, 2), |(i, j)| {
        let (tx, roll) = (x[(i, 0)], x[(i, 1)]);
        if j == 0 {
            tx + 1.0
        } else {
            wrap(roll + 0.5 + 0.01 * tx)
        }
    });
    let names = |v: [&str; 2]| v.iter().map(|s| s.to_string()).collect();
    Dataset::new(x, y, names(["x_tx", "x_roll"]), names(["y_tx", "y_roll"]))
        .unwrap()
        .with_angles(&AngleColumns::ByName)
        .unwrap()
}

fn linear() -> Polynomial {
    Polynomial::new(1).unwrap()
}

/// Validation MAE of y_roll for a model fitted on the first 70 % of `data`.
fn holdout_mae(data: &Dataset) -> f64 {
    let n = data.n_rows() * 7 / 10;
    let model = SparseModel::fit(&data.rows(0..n).unwrap(), &linear(), &Ols::new()).unwrap();
    let val = data.rows(n..data.n_rows()).unwrap();
    let p = model.predict(val.inputs()).unwrap();
    let wrapped = p.column(1).iter().all(|v| *v > -180.0 && *v <= 180.0);
    assert!(
        wrapped || !val.has_angles(),
        "predictions of an angle are wrapped"
    );
    ErrorStats::compute_with(val.targets(), p.view(), val.target_angles())
        .unwrap()
        .mae[1]
}

#[test]
fn a_model_across_180_degrees_fits_as_well_as_one_away_from_it() {
    let (across, away) = (planted(179.0, 400), planted(0.0, 400));
    // The roll really crosses: both signs near ±180°.
    let roll = across.inputs().column(1).to_owned();
    assert!(roll.iter().any(|&r| r > 178.0) && roll.iter().any(|&r| r < -178.0));
    let (a, b) = (holdout_mae(&across), holdout_mae(&away));
    assert!(a < 1e-9 && b < 1e-9, "MAE across ±180°: {a}, away: {b}");
    assert!((a - b).abs() < 1e-9);

    // The coefficients are the planted ones: y_roll = 0.5 + 0.01 x_tx + x_roll.
    let model = SparseModel::fit(&across, &linear(), &Ols::new()).unwrap();
    let c = model.coefficients();
    for (j, want) in [0.5, 0.01, 1.0].into_iter().enumerate() {
        assert!((c[(j, 1)] - want).abs() < 1e-9, "{c}");
    }
    assert!((angle_difference(model.angles().inputs()[0].centre, 179.0)).abs() < 1.0);
    let diagnostics = &model.fit_report().angle_diagnostics;
    let columns: Vec<&str> = diagnostics.iter().map(|d| d.column()).collect();
    assert_eq!(columns, ["x_roll", "y_roll"]);
    assert!(diagnostics.iter().all(|d| d.kind() == "crosses_wrap"));
    assert!(
        SparseModel::fit(&away, &linear(), &Ols::new())
            .unwrap()
            .fit_report()
            .angle_diagnostics
            .is_empty()
    );

    // The same data as plain numbers: the jump of 360° ruins the fit.
    let plain = across.clone().with_angles(&AngleColumns::None).unwrap();
    assert!(holdout_mae(&plain) > 1.0);
}

#[test]
fn a_residual_model_across_180_degrees_fits_the_wrapped_correction() {
    for centre in [179.0, 0.0, -179.5] {
        let data = planted(centre, 400);
        let model =
            SparseModel::fit_with(&data, &linear(), &Ols::new(), &FitOptions::residual()).unwrap();
        // The correction of y_roll is the wrapped y_roll − x_roll = 0.5 + 0.01·x_tx, whichever
        // side of ±180° each column's values fall on.
        let c = model.coefficients();
        for (j, want) in [0.5, 0.01, 0.0].into_iter().enumerate() {
            assert!((c[(j, 1)] - want).abs() < 1e-9, "centre {centre}: {c}");
        }
        let p = model.predict(data.inputs()).unwrap();
        let mae = ErrorStats::compute_with(data.targets(), p.view(), data.target_angles())
            .unwrap()
            .mae[1];
        assert!(mae < 1e-9, "centre {centre}: MAE {mae}");
        assert!(p.column(1).iter().all(|v| *v > -180.0 && *v <= 180.0));
    }
}

#[test]
fn a_saved_model_predicts_the_same_after_loading() {
    let data = planted(179.0, 200);
    let model = SparseModel::fit(&data, &linear(), &Ols::new()).unwrap();
    let json = model.to_json().unwrap();
    assert!(json.contains("\"angles\"") && json.contains("\"angle_diagnostics\""));
    let back = SparseModel::from_json(&json, std::path::Path::new("m.json")).unwrap();
    assert_eq!(back, model);
    assert_eq!(
        back.predict(data.inputs()).unwrap(),
        model.predict(data.inputs()).unwrap()
    );
}

#[test]
fn evaluation_wraps_the_baseline_and_the_corrected_errors() {
    let report = |d: &Dataset| evaluate_splits(d, &[0.5, 0.7], &linear(), &Ols::new()).unwrap();
    let (across, away) = (report(&planted(179.0, 400)), report(&planted(0.0, 400)));
    for (a, b) in across.splits.iter().zip(&away.splits) {
        // |x_roll − y_roll| is |0.5 + 0.01 x_tx| on both sides of ±180°, wrapped.
        assert!((a.baseline.mae[1] - b.baseline.mae[1]).abs() < 1e-9);
        assert!(a.baseline.max[1] < 1.1, "{:?}", a.baseline);
        assert!(a.corrected.mae[1] < 1e-9 && b.corrected.mae[1] < 1e-9);
        assert!(!a.angle_diagnostics.is_empty() && b.angle_diagnostics.is_empty());
    }
}

#[test]
fn paths_and_selection_unwrap_each_training_set() {
    let family = PathFamily::Stlsq(sins_solvers::StlsqParams::default());
    let grid = Grid::Given(vec![1e-6, 1e-3]);
    for centre in [179.0, 0.0] {
        let data = planted(centre, 400);
        let path = holdout_path(&data, &linear(), &family, &grid, 0.7).unwrap();
        for p in &path.points {
            assert!(p.validation_mae[1] < 1e-8, "centre {centre}: {p:?}");
        }
        assert_eq!(path.angle_diagnostics.is_empty(), centre == 0.0);
        let cv = cross_validate(&data, &linear(), &family, &grid, 3, 0).unwrap();
        assert!(
            cv.mae.iter().flatten().all(|point| point[1] < 1e-8),
            "{cv:?}"
        );
        let model = refit(&data, &linear(), &family, &select(&cv, Rule::Min)).unwrap();
        assert_eq!(model.angles().targets()[0].column, "y_roll");
    }
}
