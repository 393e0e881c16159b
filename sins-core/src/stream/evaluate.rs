//! The time-series evaluation ([`evaluate_splits_with`](crate::evaluate_splits_with)) of a
//! stream: every split's training sums from one pass, its model, then its validation errors
//! from a second pass over the rows after the first split's training rows.

use std::ops::{ControlFlow, Range};

use ndarray::s;

use super::fit::{check_rows, model_from_sums};
use super::pass::Order;
use super::prefix::prefix_sums;
use super::source::{DataStream, Rows};
use crate::error::Result;
use crate::evaluation::{
    CvReport, SplitEvaluation, baseline_pairing_of, split_evaluation, split_ranges,
};
use crate::form::{FitOptions, Pairing};
use crate::library::{Features, Library};
use crate::metrics::ErrorSums;
use crate::model::SparseModel;
use crate::solver::Solver;

/// The passes over a stream, as progress reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Counting the rows (a CSV file's records).
    Counting,
    /// Summing the training rows.
    Training,
    /// Scoring the validation rows.
    Validation,
}

/// [`evaluate_splits_with`](crate::evaluate_splits_with) on the rows of `stream`, read in
/// chunks: the same report (coefficients and errors equal to rounding; the fits solve from the
/// sums alone, see [`super::fit`]). Three passes: the rows are counted, the training rows of
/// every split summed in one pass (each split's sums a copy of the one accumulator where its
/// rows end), and the validation rows of every split scored in one more. `progress` is told
/// the stage and the rows read in it.
///
/// # Errors
/// As [`evaluate_splits_with`](crate::evaluate_splits_with), and the file's errors (a bad cell,
/// with its line and column).
pub fn evaluate_splits(
    stream: &DataStream,
    fractions: &[f64],
    library: &dyn Library,
    solver: &dyn Solver,
    options: &FitOptions,
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<CvReport> {
    let (inputs, targets) = (stream.input_names(), stream.target_names());
    let baseline = baseline_pairing_of(inputs, targets, options)?;
    // The fractions are checked before the rows are counted (any count would do).
    split_ranges(fractions, usize::MAX)?;
    progress(Stage::Counting, 0);
    let ranges = split_ranges(fractions, stream.count_rows()?)?;
    let features = Features::from_library(library, inputs.len())?;
    let pairing = options.residual_pairing_of(inputs, targets)?;
    let ends: Vec<usize> = ranges.iter().map(|(train, _)| train.end).collect();
    // The first split too short for the library, in the order given, as in memory.
    for &end in &ends {
        check_rows(&features, end)?;
    }
    let sums = prefix_sums(
        stream,
        &ends,
        &features,
        pairing.as_ref(),
        Order::UnwrapFirst,
        options.stable,
        &mut |rows| progress(Stage::Training, rows),
    )?;
    let models = sums
        .iter()
        .map(|s| model_from_sums(stream, &features, s, pairing.clone(), library, solver))
        .collect::<Result<Vec<_>>>()?;
    let validations: Vec<Range<usize>> = ranges.iter().map(|(_, v)| v.clone()).collect();
    let errors = validate(stream, &baseline, &validations, &models, &mut |rows| {
        progress(Stage::Validation, rows)
    })?;
    let splits = fractions
        .iter()
        .zip(&ranges)
        .zip(models.iter().zip(errors))
        .map(|((&p, (train, validation)), (model, (base, corrected)))| {
            Ok(split_evaluation(
                p,
                train.len(),
                validation.len(),
                model,
                base.finish()?,
                corrected.finish()?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(CvReport {
        inputs: inputs.to_vec(),
        targets: targets.to_vec(),
        splits,
        residual: options.residual,
        pairs: baseline.names(inputs, targets),
    })
}

/// [`validate_model`](crate::validate_model) of every model of `models`, each fitted on the
/// rows `train` of `stream` (fraction `train_fraction`), on the same rows `validation`, read
/// in chunks: one pass scores every model (`sins compare`'s variants). The evaluations equal
/// the in-memory ones on the same rows (the mean, RMS and largest errors bit for bit, the
/// spread to rounding, see [`ErrorSums`]). `progress` is called with the rows read.
///
/// # Errors
/// As [`validate_model`](crate::validate_model), and the file's errors (a bad cell, with its
/// line and column).
pub fn validate_models(
    stream: &DataStream,
    baseline: &Pairing,
    train_fraction: f64,
    train: Range<usize>,
    validation: Range<usize>,
    models: &[SparseModel],
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<SplitEvaluation>> {
    let validations = vec![validation.clone(); models.len()];
    let errors = validate(stream, baseline, &validations, models, progress)?;
    models
        .iter()
        .zip(errors)
        .map(|(model, (base, corrected))| {
            Ok(split_evaluation(
                train_fraction,
                train.len(),
                validation.len(),
                model,
                base.finish()?,
                corrected.finish()?,
            ))
        })
        .collect()
}

/// The errors, (uncorrected, corrected), of every model on its validation rows, in one pass
/// from the first of them to the last.
fn validate(
    stream: &DataStream,
    baseline: &Pairing,
    validations: &[Range<usize>],
    models: &[SparseModel],
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<(ErrorSums, ErrorSums)>> {
    let angles = stream.target_angles();
    let mut sums: Vec<(ErrorSums, ErrorSums)> = validations
        .iter()
        .map(|_| {
            (
                ErrorSums::new(angles.to_vec()),
                ErrorSums::new(angles.to_vec()),
            )
        })
        .collect();
    let start = validations.iter().map(|v| v.start).min().unwrap_or(0);
    let end = validations.iter().map(|v| v.end).max().unwrap_or(0);
    stream.for_each(start..end, 0, progress, &mut |rows: &Rows| {
        let first = rows.first_row();
        let chunk = first..first + rows.len();
        for ((validation, model), (base, corrected)) in
            validations.iter().zip(models).zip(&mut sums)
        {
            let (a, b) = (
                validation.start.max(chunk.start),
                validation.end.min(chunk.end),
            );
            if a >= b {
                continue;
            }
            let (x, y) = (
                rows.inputs().slice_move(s![a - first..b - first, ..]),
                rows.targets().slice_move(s![a - first..b - first, ..]),
            );
            let predicted = model.predict_located(x, &|row| {
                format!("data row {} (a validation row)", a + row + 1)
            })?;
            base.push(y, baseline.estimate(x)?.view())?;
            corrected.push(y, predicted.view())?;
        }
        Ok(ControlFlow::Continue(()))
    })?;
    Ok(sums)
}
