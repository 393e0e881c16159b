//! Time-series evaluation in the paper's way: for each training fraction p, fit on the first
//! ⌊p·m⌋ rows, validate on the rest, and compare with the baseline — the inputs taken as the
//! estimate of the targets (the camera's own pose against the tracker's).
//!
//! Errors on angle targets ([`Dataset::target_angles`]) are wrapped differences, in the
//! baseline too (target t is compared with input t, as an angle when target t is one).

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::angles::AngleDiagnostic;
use crate::dataset::Dataset;
use crate::error::{CoreError, Result};
use crate::form::{FitOptions, Pairing};
use crate::library::Library;
use crate::metrics::ErrorStats;
use crate::model::SparseModel;
use crate::solver::{Diagnostic, Solver};
use crate::split::{MIN_VALIDATION_ROWS, train_validation};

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
    /// What the angle columns of the training rows reported (crossing ±180°, gimbal lock).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub angle_diagnostics: Vec<AngleDiagnostic>,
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
    let pairing = baseline_pairing(data, options)?;
    let ranges = split_ranges(fractions, data.n_rows())?;
    let mut splits = Vec::with_capacity(fractions.len());
    for (&p, (train, validation)) in fractions.iter().zip(ranges) {
        let model = SparseModel::fit_with(&data.rows(train.clone())?, library, solver, options)?;
        splits.push(validate_model(
            data, &pairing, p, train, validation, &model,
        )?);
    }
    Ok(CvReport {
        inputs: data.input_names().to_vec(),
        targets: data.target_names().to_vec(),
        splits,
        residual: options.residual,
        pairs: pairing.names(data.input_names(), data.target_names()),
    })
}

/// The (training, validation) rows of every fraction of `m` rows, each checked before any
/// work starts.
///
/// # Errors
/// No fraction; a fraction outside (0, 1), or leaving no training rows or fewer than the two
/// validation rows the standard deviation of the error needs.
pub(crate) fn split_ranges(
    fractions: &[f64],
    m: usize,
) -> Result<Vec<(Range<usize>, Range<usize>)>> {
    if fractions.is_empty() {
        return Err(CoreError::invalid(
            "train_fractions",
            "(none)",
            "give at least one fraction, e.g. 0.3,0.5,0.7",
        ));
    }
    fractions
        .iter()
        .map(|&p| train_validation("train_fractions", p, m, MIN_VALIDATION_ROWS))
        .collect()
}

/// The pairing of every target with the input that estimates it (the uncorrected baseline),
/// as `options` asks: by position unless pairs are given.
///
/// # Errors
/// [`CoreError::Shape`] when the targets cannot be paired by position (fewer inputs than
/// targets); [`CoreError::BadPairs`] for pairs that do not fit the data.
pub fn baseline_pairing(data: &Dataset, options: &FitOptions) -> Result<Pairing> {
    baseline_pairing_of(data.input_names(), data.target_names(), options)
}

/// [`baseline_pairing`] for data with the columns `inputs` and `targets`.
///
/// # Errors
/// As [`baseline_pairing`].
pub fn baseline_pairing_of(
    inputs: &[String],
    targets: &[String],
    options: &FitOptions,
) -> Result<Pairing> {
    options
        .baseline_pairing_of(inputs, targets)?
        .ok_or_else(|| {
            CoreError::Shape(format!(
                "the baseline takes each target's paired input as its estimate, by position \
                 unless pairs are given: {} inputs cannot pair {} targets",
                inputs.len(),
                targets.len()
            ))
        })
}

/// Validates `model`, fitted on the rows `train` of `data` (fraction `train_fraction`), on the
/// rows `validation`, against the uncorrected estimate `baseline` pairs with the targets: the
/// one evaluation behind `sins cv` and every variant of `sins compare`, so their numbers agree.
/// Targets whose corrected error is worse than the uncorrected one get a
/// [`Diagnostic::WorseThanUncorrected`].
///
/// # Errors
/// A validation range outside the data; [`CoreError::NonFinitePrediction`] naming the data
/// row.
pub fn validate_model(
    data: &Dataset,
    baseline: &Pairing,
    train_fraction: f64,
    train: Range<usize>,
    validation: Range<usize>,
    model: &SparseModel,
) -> Result<SplitEvaluation> {
    // Errors on angle targets are wrapped (179° against −179° is 2°), the baseline's too.
    let angles = data.target_angles();
    let val = data.rows(validation.clone())?;
    let first = validation.start;
    let predicted = model.predict_located(val.inputs(), &|row| {
        format!("data row {} (a validation row)", first + row + 1)
    })?;
    let uncorrected = baseline.estimate(val.inputs())?;
    let baseline = ErrorStats::compute_with(val.targets(), uncorrected.view(), angles)?;
    let corrected = ErrorStats::compute_with(val.targets(), predicted.view(), angles)?;
    Ok(split_evaluation(
        train_fraction,
        train.len(),
        validation.len(),
        model,
        baseline,
        corrected,
    ))
}

/// The evaluation of `model`, trained on `n_train` rows (fraction `train_fraction`), whose
/// errors on `n_validation` rows are `corrected`, against the uncorrected `baseline`'s.
pub(crate) fn split_evaluation(
    train_fraction: f64,
    n_train: usize,
    n_validation: usize,
    model: &SparseModel,
    baseline: ErrorStats,
    corrected: ErrorStats,
) -> SplitEvaluation {
    let mut diagnostics = model.fit_report().diagnostics.clone();
    diagnostics.extend(worse_than_uncorrected(
        &corrected.mae,
        &baseline.mae,
        !model.form().is_direct(),
    ));
    SplitEvaluation {
        train_fraction,
        n_train,
        n_validation,
        baseline,
        corrected,
        nonzeros: model.fit_report().nonzeros.clone(),
        fit_seconds: model.fit_report().seconds,
        diagnostics,
        angle_diagnostics: model.fit_report().angle_diagnostics.clone(),
    }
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
