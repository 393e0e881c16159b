//! Time-series evaluation in the paper's way: for each training fraction p, fit on the first
//! ⌊p·m⌋ rows, validate on the rest, and compare with the baseline — the inputs taken as the
//! estimate of the targets (the camera's own pose against the tracker's).

use serde::{Deserialize, Serialize};

use crate::dataset::Dataset;
use crate::error::{CoreError, Result};
use crate::form::FitOptions;
use crate::library::Library;
use crate::metrics::ErrorStats;
use crate::model::SparseModel;
use crate::solver::{Diagnostic, Solver};
use crate::split::train_validation;

/// The outcome of one split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitEvaluation {
    /// p.
    pub train_fraction: f64,
    /// ⌊p·m⌋.
    pub n_train: usize,
    /// m − ⌊p·m⌋.
    pub n_validation: usize,
    /// Errors of the inputs as the estimate of the targets, on the validation rows.
    pub baseline: ErrorStats,
    /// Errors of the model's prediction, on the validation rows.
    pub corrected: ErrorStats,
    /// Active coefficients per target.
    pub nonzeros: Vec<usize>,
    /// Seconds spent fitting (normal equations and solve).
    pub fit_seconds: f64,
    /// What the solver reported beside its result (ill-conditioning, eliminated targets…).
    #[serde(default)]
    pub diagnostics: Vec<Diagnostic>,
}

/// The evaluation of every requested split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// The input columns (the baseline estimate of the targets, in order).
    pub inputs: Vec<String>,
    /// The target columns.
    pub targets: Vec<String>,
    /// One entry per training fraction, in the order given.
    pub splits: Vec<SplitEvaluation>,
    /// Whether the models are in the residual form (a correction of the paired inputs).
    #[serde(default)]
    pub residual: bool,
    /// The `(target, input)` pairs of the baseline (and of the residual form), in the targets'
    /// order.
    #[serde(default)]
    pub pairs: Vec<(String, String)>,
}

/// Fits and validates one model per training fraction (direct form, targets paired with inputs
/// by position for the baseline).
///
/// # Errors
/// As [`evaluate_splits_with`].
pub fn evaluate_splits(
    data: &Dataset,
    fractions: &[f64],
    library: &dyn Library,
    solver: &dyn Solver,
) -> Result<CvReport> {
    evaluate_splits_with(data, fractions, library, solver, &FitOptions::default())
}

/// [`evaluate_splits`] in the form `options` asks for; its pairs also pair the baseline. Where
/// a split's corrected validation MAE for a target is worse than the baseline's, the split
/// carries a [`Diagnostic::WorseThanUncorrected`].
///
/// # Errors
/// [`CoreError::Shape`] when the inputs cannot serve as the baseline (fewer inputs than targets
/// paired by position); [`CoreError::BadPairs`] for pairs that do not fit the data; an invalid
/// fraction or one leaving no validation rows; too few training rows for the library; whatever
/// the fit rejects.
pub fn evaluate_splits_with(
    data: &Dataset,
    fractions: &[f64],
    library: &dyn Library,
    solver: &dyn Solver,
    options: &FitOptions,
) -> Result<CvReport> {
    let Some(pairing) = options.baseline_pairing(data)? else {
        return Err(CoreError::Shape(format!(
            "the baseline takes each target's paired input as its estimate, by position unless \
             pairs are given: {} inputs cannot pair {} targets",
            data.n_inputs(),
            data.n_targets()
        )));
    };
    if fractions.is_empty() {
        return Err(CoreError::invalid(
            "--train-fractions",
            "(none)",
            "give at least one fraction, e.g. 0.3,0.5,0.7",
        ));
    }
    // Validate every fraction before any work starts; the standard deviation of the error
    // needs two validation rows.
    let ranges = fractions
        .iter()
        .map(|&p| train_validation("--train-fractions", p, data.n_rows(), 2))
        .collect::<Result<Vec<_>>>()?;
    let mut splits = Vec::with_capacity(fractions.len());
    for (&p, (train, validation)) in fractions.iter().zip(ranges) {
        let train_data = data.rows(train.clone())?;
        let model = SparseModel::fit_with(&train_data, library, solver, options)?;
        let val = data.rows(validation.clone())?;
        let first = validation.start;
        let predicted = model.predict_located(val.inputs(), &|row| {
            format!("data row {} (a validation row)", first + row + 1)
        })?;
        let baseline = ErrorStats::compute(val.targets(), pairing.estimate(val.inputs())?.view())?;
        let corrected = ErrorStats::compute(val.targets(), predicted.view())?;
        let mut diagnostics = model.fit_report().diagnostics.clone();
        diagnostics.extend(worse_than_uncorrected(
            &corrected.mae,
            &baseline.mae,
            options.residual,
        ));
        splits.push(SplitEvaluation {
            train_fraction: p,
            n_train: train.len(),
            n_validation: validation.len(),
            baseline,
            corrected,
            nonzeros: model.fit_report().nonzeros.clone(),
            fit_seconds: model.fit_report().seconds,
            diagnostics,
        });
    }
    Ok(CvReport {
        inputs: data.input_names().to_vec(),
        targets: data.target_names().to_vec(),
        splits,
        residual: options.residual,
        pairs: pairing.names(data.input_names(), data.target_names()),
    })
}

/// A [`Diagnostic::WorseThanUncorrected`] for every target whose held-out `mae` exceeds the
/// uncorrected estimate's on the same rows (both per target, in the targets' order).
pub fn worse_than_uncorrected(mae: &[f64], uncorrected: &[f64], residual: bool) -> Vec<Diagnostic> {
    mae.iter()
        .zip(uncorrected)
        .enumerate()
        .filter(|(_, (m, u))| m > u)
        .map(
            |(target, (&mae, &uncorrected_mae))| Diagnostic::WorseThanUncorrected {
                target,
                mae,
                uncorrected_mae,
                residual,
            },
        )
        .collect()
}
