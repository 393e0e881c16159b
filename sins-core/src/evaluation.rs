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
}

/// Fits and validates one model per training fraction.
///
/// # Errors
/// [`CoreError::Shape`] when the inputs cannot serve as the baseline (their count differs from
/// the targets'); an invalid fraction or one leaving no validation rows; too few training rows
/// for the library; whatever the fit rejects.
pub fn evaluate_splits(
    data: &Dataset,
    fractions: &[f64],
    library: &dyn Library,
    solver: &dyn Solver,
) -> Result<CvReport> {
    check_baseline(data)?;
    if fractions.is_empty() {
        return Err(CoreError::invalid(
            "train_fractions",
            "(none)",
            "give at least one fraction, e.g. 0.3,0.5,0.7",
        ));
    }
    // Validate every fraction before any work starts; the standard deviation of the error
    // needs two validation rows.
    let ranges = fractions
        .iter()
        .map(|&p| train_validation("train_fractions", p, data.n_rows(), 2))
        .collect::<Result<Vec<_>>>()?;
    let mut splits = Vec::with_capacity(fractions.len());
    for (&p, (train, validation)) in fractions.iter().zip(ranges) {
        let model = SparseModel::fit(&data.rows(train.clone())?, library, solver)?;
        splits.push(validate_model(data, p, train, validation, &model)?);
    }
    Ok(CvReport {
        inputs: data.input_names().to_vec(),
        targets: data.target_names().to_vec(),
        splits,
    })
}

/// Checks that the inputs can serve as the baseline estimate of the targets.
///
/// # Errors
/// [`CoreError::Shape`] when their counts differ.
pub fn check_baseline(data: &Dataset) -> Result<()> {
    if data.n_inputs() == data.n_targets() {
        return Ok(());
    }
    Err(CoreError::Shape(format!(
        "the baseline takes the inputs as the estimate of the targets, so their counts must \
         match: {} inputs, {} targets",
        data.n_inputs(),
        data.n_targets()
    )))
}

/// Validates `model`, fitted on the rows `train` of `data` (fraction `train_fraction`), on the
/// rows `validation`, against the baseline: the one evaluation behind `sins cv` and every
/// variant of `sins compare`, so their numbers agree.
///
/// # Errors
/// [`CoreError::Shape`] when the inputs cannot serve as the baseline; a validation range
/// outside the data; [`CoreError::NonFinitePrediction`] naming the data row.
pub fn validate_model(
    data: &Dataset,
    train_fraction: f64,
    train: Range<usize>,
    validation: Range<usize>,
    model: &SparseModel,
) -> Result<SplitEvaluation> {
    check_baseline(data)?;
    // Errors on angle targets are wrapped (179° against −179° is 2°), the baseline's too.
    let angles = data.target_angles();
    let val = data.rows(validation.clone())?;
    let first = validation.start;
    let predicted = model.predict_located(val.inputs(), &|row| {
        format!("data row {} (a validation row)", first + row + 1)
    })?;
    Ok(SplitEvaluation {
        train_fraction,
        n_train: train.len(),
        n_validation: validation.len(),
        baseline: ErrorStats::compute_with(val.targets(), val.inputs(), angles)?,
        corrected: ErrorStats::compute_with(val.targets(), predicted.view(), angles)?,
        nonzeros: model.fit_report().nonzeros.clone(),
        fit_seconds: model.fit_report().seconds,
        diagnostics: model.fit_report().diagnostics.clone(),
        angle_diagnostics: model.fit_report().angle_diagnostics.clone(),
    })
}
