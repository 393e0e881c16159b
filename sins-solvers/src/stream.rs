//! Paths and cross-validated paths of a data file read in chunks ([`DataStream`]), never
//! whole: the training sums of every fold from one pass ([`prefix_sums_of_each`]), the solves from
//! those sums, then the validation errors of every fold and point from one more pass. The
//! reports are those of [`holdout_path_with`](crate::path::holdout_path_with) and
//! [`cross_validate_with`](crate::select::cross_validate_with) on the same rows in memory (equal
//! to rounding; the solves have the normal equations, not the rows, see
//! [`sins_core::stream::fit`]). A [`FoldedPath`] takes a cross-validation in those steps, so
//! that several can share their passes (`sins compare`'s variants).

use std::ops::{ControlFlow, Range};

use ndarray::{CowArray, s};
use sins_core::angles::AngleTransform;
use sins_core::stream::{
    DataStream, Factor, Order, Prefixes, Rows, Stage, Sums, prefix_sums_of_each,
};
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
    let (train, validation) = split::train_validation(
        "train_fraction",
        train_fraction,
        m,
        split::MIN_VALIDATION_ROWS,
    )?;
    let setup = Setup::new(stream, library, options)?;
    setup.check_rows(train.len())?;
    let sums = setup.sums(&[train.end], progress)?.remove(0);
    let problem = sums.problem(&setup.features)?;
    let values = grid.values(&problem, family)?;
    let folds = [FoldSolutions {
        validation: validation.clone(),
        transform: sums.transform(),
        solutions: solve_grid(&problem, family, &values)?,
    }];
    let mut scoring = Scoring::new(&setup, &folds)?;
    score_each(stream, std::slice::from_mut(&mut scoring), progress)?;
    let Scores {
        mut mae,
        uncorrected,
    } = scoring.finish()?;
    Ok(PathReport {
        parameter: family.parameter().into(),
        solver: family_name(family).into(),
        targets: stream.target_names().to_vec(),
        train_rows: train,
        validation_rows: validation,
        points: points(&values, &folds[0].solutions, mae.remove(0)),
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
    let cv = FoldedPath::new(stream, library, family, grid, m, n_folds, gap, options)?;
    let sums = cv.setup.sums(&cv.ends, progress)?;
    let solved = cv.solve(&sums)?;
    let mut scoring = cv.scoring(&solved)?;
    score_each(stream, std::slice::from_mut(&mut scoring), progress)?;
    let scores = scoring.finish()?;
    Ok(cv.report(solved, scores))
}

/// A cross-validated path ([`cross_validate`]) on the first rows of a stream, in the steps
/// between its passes over the file, so that several paths (other libraries, families, forms)
/// can share those passes: the sums to take ([`FoldedPath::prefixes`], for
/// [`prefix_sums_of_each`]), the path solved on every fold from them ([`FoldedPath::solve`]),
/// the folds' validation blocks scored ([`FoldedPath::scoring`], fed by [`score_each`]), and
/// the report ([`FoldedPath::report`]), the one [`cross_validate`] gives.
pub struct FoldedPath<'a> {
    setup: Setup<'a>,
    family: &'a PathFamily,
    grid: &'a Grid,
    folds: Vec<(Range<usize>, Range<usize>)>,
    /// The folds' training rows' ends, then all rows' (the default grid's).
    ends: Vec<usize>,
}

/// The path solved on every fold of a [`FoldedPath`]: the grid, and each fold's solutions.
pub struct SolvedPath {
    values: Vec<f64>,
    folds: Vec<FoldSolutions>,
}

/// One fold's (or a holdout's) solutions and where they are scored.
struct FoldSolutions {
    /// The validation rows.
    validation: Range<usize>,
    /// The angle centres of the training rows, which the validation rows are unwrapped about.
    transform: AngleTransform,
    /// One per grid point.
    solutions: Vec<Solution>,
}

/// The validation MAE of every fold's solutions, `[fold][point][target]`, and the uncorrected
/// estimate's, `[fold][target]`, when the targets have one.
pub struct Scores {
    mae: Vec<Vec<Vec<f64>>>,
    uncorrected: Option<Vec<Vec<f64>>>,
}

impl<'a> FoldedPath<'a> {
    /// `family` over `grid` on `n_folds` rolling-origin folds of the first `rows` rows of
    /// `stream` (`gap` rows between each fold's training rows and its block), in the form
    /// `options` asks for.
    ///
    /// # Errors
    /// As [`cross_validate`] before any row is read: invalid folds, a fold with fewer training
    /// rows than the library has terms, pairs that do not fit the columns.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        stream: &'a DataStream,
        library: &dyn Library,
        family: &'a PathFamily,
        grid: &'a Grid,
        rows: usize,
        n_folds: usize,
        gap: usize,
        options: &FitOptions,
    ) -> Result<Self> {
        let folds = split::rolling_origin(rows, n_folds, gap)?;
        let setup = Setup::new(stream, library, options)?;
        if let Some((train, _)) = folds
            .iter()
            .find(|(train, _)| train.len() < setup.n_terms())
        {
            setup.check_rows(train.len())?;
        }
        let mut ends: Vec<usize> = folds.iter().map(|(train, _)| train.end).collect();
        ends.push(rows);
        Ok(Self {
            setup,
            family,
            grid,
            folds,
            ends,
        })
    }

    /// The sums the path needs: of every fold's training rows, then of all its rows; with
    /// `fallback` (and without the options' `stable`, which solves from R throughout), the R
    /// factor too, for the solves whose Gram cannot be trusted ([`Factor::Fallback`]).
    pub fn prefixes(&self, fallback: bool) -> Prefixes<'_> {
        let mut job = self.setup.prefixes(&self.ends);
        if fallback && job.factor == Factor::Without {
            job.factor = Factor::Fallback;
        }
        job
    }

    /// The path on every fold, from the sums of [`FoldedPath::prefixes`]: the grid from all
    /// rows' sums, then each fold solved at every point.
    ///
    /// # Errors
    /// An invalid grid, or whatever the solver reports as an error.
    pub fn solve(&self, sums: &[Sums]) -> Result<SolvedPath> {
        let features = &self.setup.features;
        let values = match sums.last() {
            Some(all) => self.grid.values(&all.problem(features)?, self.family)?,
            None => Vec::new(),
        };
        let folds = self
            .folds
            .iter()
            .zip(sums)
            .map(|((_, validation), s)| {
                Ok(FoldSolutions {
                    validation: validation.clone(),
                    transform: s.transform(),
                    solutions: solve_grid(&s.problem(features)?, self.family, &values)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(SolvedPath { values, folds })
    }

    /// The scoring of `solved`'s folds on their validation blocks, to feed with
    /// [`score_each`].
    ///
    /// # Errors
    /// [`CoreError::Shape`] when a solution does not fit the library.
    pub fn scoring<'s>(&'s self, solved: &'s SolvedPath) -> Result<Scoring<'s>> {
        Scoring::new(&self.setup, &solved.folds)
    }

    /// The report of the path solved and scored.
    pub fn report(&self, solved: SolvedPath, scores: Scores) -> CvPath {
        let solutions: Vec<Vec<Solution>> = solved.folds.into_iter().map(|f| f.solutions).collect();
        CvPath {
            parameter: self.family.parameter().into(),
            solver: family_name(self.family).into(),
            targets: self.setup.stream.target_names().to_vec(),
            grid: solved.values,
            folds: self.folds.clone(),
            mae: scores.mae,
            nonzeros: solutions
                .iter()
                .map(|s| s.iter().map(Solution::nonzeros).collect())
                .collect(),
            diagnostics: solutions
                .into_iter()
                .flatten()
                .flat_map(|s| s.diagnostics)
                .collect(),
            residual: self.setup.residual.is_some(),
            uncorrected_mae: scores.uncorrected,
        }
    }
}

/// The validation errors of solutions on their rows of a stream, summed a chunk at a time
/// ([`score_each`]).
pub struct Scoring<'a> {
    setup: &'a Setup<'a>,
    folds: &'a [FoldSolutions],
    /// Per fold: the solutions' MAE sums, and the uncorrected estimate's errors.
    sums: Vec<(ValidationSums<'a>, Option<ErrorSums>)>,
}

impl<'a> Scoring<'a> {
    fn new(setup: &'a Setup<'a>, folds: &'a [FoldSolutions]) -> Result<Self> {
        let stream = setup.stream;
        let (inputs, targets, angles) = (
            stream.input_names(),
            stream.target_names(),
            stream.target_angles(),
        );
        let sums = folds
            .iter()
            .map(|fold| {
                let mae =
                    ValidationSums::new(&setup.features, &fold.solutions, inputs, targets, angles)?;
                let uncorrected = setup
                    .baseline
                    .as_ref()
                    .map(|_| ErrorSums::new(angles.to_vec()));
                Ok((mae, uncorrected))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { setup, folds, sums })
    }

    /// The rows from the first fold's validation block to the last.
    fn span(&self) -> Range<usize> {
        let start = self.folds.iter().map(|f| f.validation.start).min();
        let end = self.folds.iter().map(|f| f.validation.end).max();
        start.unwrap_or(0)..end.unwrap_or(0)
    }

    /// Adds the chunk's rows that are validation rows of a fold, unwrapped about the fold's
    /// centres, in the form the solutions fit.
    fn push(&mut self, rows: &Rows) -> Result<()> {
        let setup = self.setup;
        let stream = setup.stream;
        let (inputs, targets, angles) = (
            stream.input_names(),
            stream.target_names(),
            stream.target_angles(),
        );
        let first = rows.first_row();
        for (fold, (mae, uncorrected)) in self.folds.iter().zip(&mut self.sums) {
            let (a, b) = (
                fold.validation.start.max(first),
                fold.validation.end.min(first + rows.len()),
            );
            if a >= b {
                continue;
            }
            let x = rows.inputs().slice_move(s![a - first..b - first, ..]);
            let y = rows.targets().slice_move(s![a - first..b - first, ..]);
            if let (Some(u), Some(p)) = (uncorrected.as_mut(), &setup.baseline) {
                u.push(y, p.estimate(x)?.view())?;
            }
            let y = match &setup.residual {
                Some(p) => CowArray::from(p.residual(x, y, angles)?),
                None => CowArray::from(y),
            };
            let ux = fold.transform.unwrap_inputs(x, inputs);
            let uy = fold.transform.unwrap_targets(y.view(), targets);
            mae.push(ux.view(), uy.view(), a)?;
        }
        Ok(())
    }

    /// The scores of every row pushed.
    ///
    /// # Errors
    /// [`CoreError::Empty`] for a fold whose uncorrected estimate saw no rows.
    pub fn finish(self) -> Result<Scores> {
        let mut mae = Vec::with_capacity(self.sums.len());
        let mut uncorrected = self.setup.baseline.as_ref().map(|_| Vec::new());
        for (fold, u) in self.sums {
            mae.push(fold.finish());
            if let (Some(all), Some(u)) = (uncorrected.as_mut(), u) {
                all.push(u.finish()?.mae);
            }
        }
        Ok(Scores { mae, uncorrected })
    }
}

/// Feeds every scoring of `scorings` their validation rows of `stream`, in one pass from the
/// first of their rows to the last. `progress` is told the rows read, as
/// [`Stage::Validation`].
///
/// # Errors
/// The file's errors (a bad cell, with its line and column), and a prediction that is not
/// finite (naming its row).
pub fn score_each(
    stream: &DataStream,
    scorings: &mut [Scoring<'_>],
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<()> {
    let spans: Vec<Range<usize>> = scorings.iter().map(Scoring::span).collect();
    let start = spans.iter().map(|s| s.start).min().unwrap_or(0);
    let end = spans.iter().map(|s| s.end).max().unwrap_or(0);
    let mut progress = |rows| progress(Stage::Validation, rows);
    stream.for_each(start..end, 0, &mut progress, &mut |rows: &Rows| {
        scorings.iter_mut().try_for_each(|s| s.push(rows))?;
        Ok(ControlFlow::Continue(()))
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
    fn prefixes<'e>(&'e self, ends: &'e [usize]) -> Prefixes<'e> {
        Prefixes {
            ends,
            features: &self.features,
            pairing: self.residual.as_ref(),
            order: Order::ResidualFirst,
            factor: Factor::stable_if(self.stable),
        }
    }

    /// [`Setup::prefixes`] taken, in one pass (more when angle columns must be unwrapped).
    fn sums(&self, ends: &[usize], progress: &mut dyn FnMut(Stage, usize)) -> Result<Vec<Sums>> {
        let mut each = prefix_sums_of_each(self.stream, &[self.prefixes(ends)], &mut |rows| {
            progress(Stage::Training, rows)
        })?;
        Ok(each.pop().unwrap_or_default())
    }
}
