//! Paths and cross-validated paths of a data file read in chunks ([`DataStream`]), never
//! whole: the training sums of every fold from one pass ([`prefix_sums`]), the solves from
//! those sums, then the validation errors of every fold and point from one more pass. The
//! reports are those of [`holdout_path_with`](crate::path::holdout_path_with) and
//! [`cross_validate_with`](crate::select::cross_validate_with) on the same rows in memory (equal
//! to rounding; the solves have the normal equations, not the rows, see
//! [`sins_core::stream::fit`]).

use std::ops::{ControlFlow, Range};

use ndarray::{CowArray, s};
use sins_core::angles::AngleTransform;
use sins_core::stream::{DataStream, Order, Rows, Stage, Sums, prefix_sums};
use sins_core::{
    CoreError, ErrorSums, Features, FitOptions, Library, Pairing, Result, Solution, split,
};

use crate::path::{Grid, PathFamily, PathReport, family_name, points, solve_grid};
use crate::select::CvPath;
use crate::validation::ValidationSums;

/// [`holdout_path_with`](crate::path::holdout_path_with) on the rows of `stream`: the rows are
/// counted, the training rows summed, and the validation rows scored, a pass each. `progress`
/// is told the stage and the rows read in it.
///
/// # Errors
/// As [`holdout_path_with`](crate::path::holdout_path_with), and the file's errors (a bad
/// cell, with its line and column).
pub fn holdout_path(
    stream: &DataStream,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    train_fraction: f64,
    options: &FitOptions,
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<PathReport> {
    split::check_holdout_fraction("train_fraction", train_fraction)?;
    progress(Stage::Counting, 0);
    let m = stream.count_rows()?;
    let (train, validation) = split::train_validation("train_fraction", train_fraction, m, 1)?;
    let setup = Setup::new(stream, library, options)?;
    setup.check_rows(train.len())?;
    let sums = setup.sums(&[train.end], progress)?.remove(0);
    let problem = sums.problem(&setup.features)?;
    let values = grid.values(&problem, family)?;
    let solutions = solve_grid(&problem, family, &values)?;
    let folds = [(validation.clone(), sums.transform(), solutions.as_slice())];
    let (mut mae, uncorrected) = setup.score(&folds, progress)?;
    Ok(PathReport {
        parameter: family.parameter().into(),
        solver: family_name(family).into(),
        targets: stream.target_names().to_vec(),
        train_rows: train,
        validation_rows: validation,
        points: points(&values, &solutions, mae.remove(0)),
        angle_diagnostics: sums.angle_diagnostics(),
        residual: options.residual,
        uncorrected_mae: uncorrected.map(|mut u| u.remove(0)),
    })
}

/// [`cross_validate_with`](crate::select::cross_validate_with) on the rows of `stream`: the
/// rows are counted, the training rows of every fold and all rows (for the default grid)
/// summed in one pass, and the validation blocks of every fold scored in one more. `progress`
/// is told the stage and the rows read in it.
///
/// # Errors
/// As [`cross_validate_with`](crate::select::cross_validate_with), and the file's errors (a
/// bad cell, with its line and column).
#[allow(clippy::too_many_arguments)]
pub fn cross_validate(
    stream: &DataStream,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    n_folds: usize,
    gap: usize,
    options: &FitOptions,
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<CvPath> {
    progress(Stage::Counting, 0);
    let m = stream.count_rows()?;
    let folds = split::rolling_origin(m, n_folds, gap)?;
    let setup = Setup::new(stream, library, options)?;
    if let Some((train, _)) = folds
        .iter()
        .find(|(train, _)| train.len() < setup.n_terms())
    {
        setup.check_rows(train.len())?;
    }
    // The folds' training rows, then all rows (the grid's).
    let mut ends: Vec<usize> = folds.iter().map(|(train, _)| train.end).collect();
    ends.push(m);
    let sums = setup.sums(&ends, progress)?;
    let values = match sums.last() {
        Some(all) => grid.values(&all.problem(&setup.features)?, family)?,
        None => Vec::new(),
    };
    let solutions = folds
        .iter()
        .zip(&sums)
        .map(|(_, s)| solve_grid(&s.problem(&setup.features)?, family, &values))
        .collect::<Result<Vec<_>>>()?;
    let scored: Vec<(Range<usize>, AngleTransform, &[Solution])> = folds
        .iter()
        .zip(&sums)
        .zip(&solutions)
        .map(|(((_, v), s), sol)| (v.clone(), s.transform(), sol.as_slice()))
        .collect();
    let (mae, uncorrected) = setup.score(&scored, progress)?;
    Ok(CvPath {
        parameter: family.parameter().into(),
        solver: family_name(family).into(),
        targets: stream.target_names().to_vec(),
        grid: values,
        folds,
        mae,
        nonzeros: solutions
            .iter()
            .map(|s| s.iter().map(Solution::nonzeros).collect())
            .collect(),
        diagnostics: solutions
            .into_iter()
            .flatten()
            .flat_map(|s| s.diagnostics)
            .collect(),
        residual: options.residual,
        uncorrected_mae: uncorrected,
    })
}

/// What every streamed path needs of the stream and the options.
struct Setup<'a> {
    stream: &'a DataStream,
    features: Features,
    /// The residual form's pairing.
    residual: Option<Pairing>,
    /// The uncorrected estimate's pairing, when the targets have one.
    baseline: Option<Pairing>,
    stable: bool,
}

impl<'a> Setup<'a> {
    fn new(stream: &'a DataStream, library: &dyn Library, options: &FitOptions) -> Result<Self> {
        let (inputs, targets) = (stream.input_names(), stream.target_names());
        Ok(Self {
            stream,
            baseline: options.baseline_pairing_of(inputs, targets)?,
            residual: options.residual_pairing_of(inputs, targets)?,
            features: Features::from_library(library, inputs.len())?,
            stable: options.stable,
        })
    }

    fn n_terms(&self) -> usize {
        self.features.n_terms()
    }

    /// [`CoreError::TooFewRows`] for a training range of `n` rows too short for the library.
    fn check_rows(&self, n: usize) -> Result<()> {
        if n < self.n_terms() {
            return Err(CoreError::TooFewRows {
                n_rows: n,
                n_terms: self.n_terms(),
            });
        }
        Ok(())
    }

    /// The sums of the rows `0..end` for every end, in the paths' form (the residual of the
    /// raw rows, then unwrapped).
    fn sums(&self, ends: &[usize], progress: &mut dyn FnMut(Stage, usize)) -> Result<Vec<Sums>> {
        prefix_sums(
            self.stream,
            ends,
            &self.features,
            self.residual.as_ref(),
            Order::ResidualFirst,
            self.stable,
            &mut |rows| progress(Stage::Training, rows),
        )
    }

    /// The validation MAE `[fold][point][target]` of every fold's solutions on its validation
    /// rows (unwrapped about its centres), and the uncorrected estimate's `[fold][target]`
    /// when there is one, from one pass over the rows from the first fold's block to the last.
    #[allow(clippy::type_complexity)]
    fn score(
        &self,
        folds: &[(Range<usize>, AngleTransform, &[Solution])],
        progress: &mut dyn FnMut(Stage, usize),
    ) -> Result<(Vec<Vec<Vec<f64>>>, Option<Vec<Vec<f64>>>)> {
        let stream = self.stream;
        let (inputs, targets, angles) = (
            stream.input_names(),
            stream.target_names(),
            stream.target_angles(),
        );
        let mut sums = folds
            .iter()
            .map(|(_, _, solutions)| {
                let mae = ValidationSums::new(&self.features, solutions, inputs, targets, angles)?;
                let uncorrected = self
                    .baseline
                    .as_ref()
                    .map(|_| ErrorSums::new(angles.to_vec()));
                Ok((mae, uncorrected))
            })
            .collect::<Result<Vec<_>>>()?;
        let start = folds.iter().map(|f| f.0.start).min().unwrap_or(0);
        let end = folds.iter().map(|f| f.0.end).max().unwrap_or(0);
        let mut progress = |rows| progress(Stage::Validation, rows);
        stream.for_each(start..end, 0, &mut progress, &mut |rows: &Rows| {
            let first = rows.first_row();
            for ((validation, transform, _), (mae, uncorrected)) in folds.iter().zip(&mut sums) {
                let (a, b) = (
                    validation.start.max(first),
                    validation.end.min(first + rows.len()),
                );
                if a >= b {
                    continue;
                }
                let x = rows.inputs().slice_move(s![a - first..b - first, ..]);
                let y = rows.targets().slice_move(s![a - first..b - first, ..]);
                if let (Some(u), Some(p)) = (uncorrected.as_mut(), &self.baseline) {
                    u.push(y, p.estimate(x)?.view())?;
                }
                let y = match &self.residual {
                    Some(p) => CowArray::from(p.residual(x, y, angles)?),
                    None => CowArray::from(y),
                };
                let ux = transform.unwrap_inputs(x, inputs);
                let uy = transform.unwrap_targets(y.view(), targets);
                mae.push(ux.view(), uy.view(), a)?;
            }
            Ok(ControlFlow::Continue(()))
        })?;
        let mut maes = Vec::with_capacity(sums.len());
        let mut uncorrected = self.baseline.as_ref().map(|_| Vec::new());
        for (mae, u) in sums {
            maes.push(mae.finish());
            if let (Some(all), Some(u)) = (uncorrected.as_mut(), u) {
                all.push(u.finish()?.mae);
            }
        }
        Ok((maes, uncorrected))
    }
}
