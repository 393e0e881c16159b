//! Model selection by time-ordered cross-validation.
//!
//! The data are a time series, so folds are rolling-origin (expanding-window) splits
//! ([`sins_core::split::rolling_origin`]): each fold trains on the rows before its validation
//! block (minus an optional gap) — never shuffled. Every fold runs the same path (the grid is
//! fixed once, from all rows, so the folds' errors are comparable point by point); each target
//! then chooses its own level, since targets in different units (mm, degrees) need not share one:
//! - [`Rule::Min`]: the grid point of least mean validation MAE over the folds;
//! - [`Rule::OneStandardError`]: the sparsest point (fewest mean nonzeros, ties to the lower
//!   error) whose mean MAE is within one standard error (the sample standard deviation over the
//!   folds / √folds) of the minimum — Breiman's and glmnet's rule.
//!
//! [`pareto_front`] lists the points no other point beats in both sparsity and error.
//! [`refit`] fits the chosen levels on all rows and returns the model.
//!
//! Every fold also scores the **uncorrected** estimate (each target's paired input taken as
//! is). In the residual form that estimate is a model too — the correction with no terms — and
//! it competes under the same rule as one more, sparsest, level: a target keeps it
//! ([`Choice::keeps_uncorrected`]) when no level beats it by the rule's margin, so a residual
//! selection never writes a correction that cross-validates worse than none. In the direct form
//! it cannot be written, so a chosen level that is worse is flagged
//! ([`Choice::worse_than_uncorrected`]).

use std::borrow::Cow;
use std::ops::Range;
use std::sync::{Arc, Mutex};

use ndarray::{ArrayView2, s};
use serde::{Deserialize, Serialize};
use sins_core::angles::{Unwrapped, unwrap_angles};
use sins_core::{
    Dataset, Diagnostic, Features, FitOptions, GramAccumulator, Library, LinearProblem,
    QrAccumulator, Result, Solution, Solver, SparseModel, TargetSolution, split,
};

use crate::path::{
    Grid, PathFamily, family_name, rows, solve_grid, uncorrected_mae, validation_mae,
};

/// How a level is chosen from the cross-validated path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Rule {
    /// Least mean validation error.
    Min,
    /// Sparsest point within one standard error of the least mean error.
    OneStandardError,
}

/// A path evaluated on every rolling-origin fold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvPath {
    /// `"lambda"` or `"alpha"`.
    pub parameter: String,
    /// `"stlsq"` or `"lasso"`.
    pub solver: String,
    /// Target names.
    pub targets: Vec<String>,
    /// The grid, in order.
    pub grid: Vec<f64>,
    /// (training rows, validation rows) of each fold.
    pub folds: Vec<(Range<usize>, Range<usize>)>,
    /// Validation MAE, `[fold][point][target]`.
    pub mae: Vec<Vec<Vec<f64>>>,
    /// Active coefficients, `[fold][point][target]`.
    pub nonzeros: Vec<Vec<Vec<usize>>>,
    /// What the solver reported beside its results, over every fold and point.
    #[serde(default)]
    pub diagnostics: Vec<Diagnostic>,
    /// Whether the path fits the residual form.
    #[serde(default)]
    pub residual: bool,
    /// The uncorrected estimate's validation MAE, `[fold][target]`; `None` when the targets
    /// cannot be paired with inputs (fewer inputs than targets, by position).
    #[serde(default)]
    pub uncorrected_mae: Option<Vec<Vec<f64>>>,
}

impl CvPath {
    /// Mean validation MAE over the folds.
    pub fn mean_mae(&self, point: usize, target: usize) -> f64 {
        mean(self.mae.iter().map(|f| f[point][target]))
    }

    /// Standard error of the mean MAE: sample standard deviation over the folds / √folds.
    pub fn standard_error(&self, point: usize, target: usize) -> f64 {
        let f = self.mae.len() as f64;
        let mu = self.mean_mae(point, target);
        let ss: f64 = self
            .mae
            .iter()
            .map(|fold| (fold[point][target] - mu).powi(2))
            .sum();
        (ss / (f - 1.0).max(1.0)).sqrt() / f.sqrt()
    }

    /// Mean number of active coefficients over the folds.
    pub fn mean_nonzeros(&self, point: usize, target: usize) -> f64 {
        mean(self.nonzeros.iter().map(|f| f[point][target] as f64))
    }

    /// The uncorrected estimate's mean validation MAE over the folds, when there is a baseline.
    pub fn uncorrected_mean_mae(&self, target: usize) -> Option<f64> {
        let folds = self.uncorrected_mae.as_ref()?;
        Some(mean(folds.iter().map(|f| f[target])))
    }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v;
        n += 1;
    }
    sum / n.max(1) as f64
}

/// Runs `family` over `grid` on `n_folds` rolling-origin folds of `data` with `gap` rows between
/// each fold's training and validation rows (direct form, baseline paired by position). Angle
/// columns are unwrapped about each fold's training rows, and their validation errors are
/// wrapped.
///
/// # Errors
/// Invalid fold count or gap, a fold with fewer training rows than library terms, an invalid
/// grid, or whatever the library or solver reject.
pub fn cross_validate(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    n_folds: usize,
    gap: usize,
) -> Result<CvPath> {
    cross_validate_with(
        data,
        library,
        family,
        grid,
        n_folds,
        gap,
        &FitOptions::default(),
    )
}

/// [`cross_validate`] in the form `options` asks for (in the residual form every fold fits the
/// correction, and the default grid is the correction's); the pairs also give the folds'
/// uncorrected baseline.
///
/// # Errors
/// As [`cross_validate`], and [`sins_core::CoreError::BadPairs`] for pairs that do not fit the
/// data.
pub fn cross_validate_with(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    n_folds: usize,
    gap: usize,
    options: &FitOptions,
) -> Result<CvPath> {
    let folds = split::rolling_origin(data.n_rows(), n_folds, gap)?;
    let uncorrected = options
        .baseline_pairing(data)?
        .map(|p| {
            folds
                .iter()
                .map(|(_, validation)| uncorrected_mae(data, &p, validation.clone()))
                .collect::<Result<Vec<_>>>()
        })
        .transpose()?;
    let data = &options.working_data(data)?;
    let features = Features::from_library(library, data.n_inputs())?;
    let n_terms = features.n_terms();
    if let Some((train, _)) = folds.iter().find(|(train, _)| train.len() < n_terms) {
        return Err(sins_core::CoreError::TooFewRows {
            n_rows: train.len(),
            n_terms,
        });
    }
    // Each fold unwraps its angle columns about its own training rows' means, as its fit
    // would; what they report is the refit's to say (all rows, see `refit`).
    let unwrapped = folds
        .iter()
        .map(|(train, _)| unwrap_angles(data, train.clone()))
        .collect::<Result<Vec<_>>>()?;
    let all = unwrap_angles(data, 0..data.n_rows())?;
    // The folds' problems first, in their order (their training rows grow), then all rows'.
    let fold_rows = folds.iter().map(|(train, _)| train.end).max().unwrap_or(0);
    let mut normals =
        ExpandingSums::new(&features, data, &unwrapped, &all, fold_rows, options.stable)?;
    let problems = folds
        .iter()
        .zip(&unwrapped)
        .map(|((train, _), u)| {
            let (x, y) = rows(u.data.as_ref(), train.clone());
            normals.problem(&features, x, y)
        })
        .collect::<Result<Vec<_>>>()?;
    let values = {
        let (x, y) = (all.data.inputs(), all.data.targets());
        grid.values(&normals.problem(&features, x, y)?, family)?
    };
    let mut mae = Vec::with_capacity(folds.len());
    let mut nonzeros = Vec::with_capacity(folds.len());
    let mut diagnostics = Vec::new();
    for (((_, validation), unwrapped), problem) in folds.iter().zip(&unwrapped).zip(&problems) {
        let data = unwrapped.data.as_ref();
        let solutions = solve_grid(problem, family, &values)?;
        mae.push(validation_mae(
            &features,
            data,
            validation.clone(),
            &solutions,
        )?);
        nonzeros.push(solutions.iter().map(Solution::nonzeros).collect());
        diagnostics.extend(solutions.into_iter().flat_map(|s| s.diagnostics));
    }
    Ok(CvPath {
        parameter: family.parameter().into(),
        solver: family_name(family).into(),
        targets: data.target_names().to_vec(),
        grid: values,
        folds,
        mae,
        nonzeros,
        diagnostics,
        residual: options.residual,
        uncorrected_mae: uncorrected,
    })
}

/// The normal equations of the folds' training rows, which grow from row 0: when no fold's
/// angle unwrap moves a value (so every fold sees the same rows), one [`GramAccumulator`] is
/// extended from each fold's end to the next instead of summing every fold from row 0 — the
/// five default folds and the grid's pass over all rows cost one pass instead of 3.5. Otherwise
/// each problem is summed on its own. The folds also share one [`QrAccumulator`]
/// ([`LinearProblem::with_shared_qr`]): a fold whose solves need the R factor (`--stable`, or
/// the fallback of an ill-conditioned Gram) extends the last one computed, so the folds' R
/// factors cost one TSQR pass in all, not one from row 0 each. The grid's problem on all rows
/// (solved before the folds) computes its own, so the shared one only grows.
struct ExpandingSums {
    shared: Option<(GramAccumulator, Arc<Mutex<QrAccumulator>>)>,
    /// Rows of the longest fold: longer problems do not share the R factor.
    fold_rows: usize,
    stable: bool,
}

impl ExpandingSums {
    fn new(
        features: &Features,
        data: &Dataset,
        folds: &[Unwrapped<'_>],
        all: &Unwrapped<'_>,
        fold_rows: usize,
        stable: bool,
    ) -> Result<Self> {
        let unmoved = |u: &Unwrapped<'_>| matches!(u.data, Cow::Borrowed(_));
        let k = data.n_targets();
        let shared = (folds.iter().all(unmoved) && unmoved(all))
            .then(|| {
                let qr = Arc::new(Mutex::new(QrAccumulator::for_features(features, k)));
                GramAccumulator::for_features(features, k).map(|gram| (gram, qr))
            })
            .transpose()?;
        Ok(Self {
            shared,
            fold_rows,
            stable,
        })
    }

    /// The problem on `x` and `y`, the first rows of the data: the shared sums extended to
    /// them, or summed afresh. Calls must come in order of growing row counts to share.
    fn problem<'a>(
        &mut self,
        features: &'a Features,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    ) -> Result<LinearProblem<'a>> {
        let problem = match &mut self.shared {
            Some((sums, qr)) if sums.n_rows() <= x.nrows() => {
                // The accumulator's sums depend only on the rows, so these folds' sums are
                // those of a streamed pass (`sins_solvers::stream`), bit for bit.
                let from = sums.n_rows();
                sums.push(features, x.slice(s![from.., ..]), y.slice(s![from.., ..]))?;
                let problem = LinearProblem::with_normal(features, x, y, sums.finish()?)?;
                if x.nrows() <= self.fold_rows {
                    problem.with_shared_qr(Arc::clone(qr))
                } else {
                    problem
                }
            }
            _ => LinearProblem::new(features, x, y)?,
        };
        Ok(problem.stable(self.stable))
    }
}

/// The level chosen for one target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// Target name.
    pub target: String,
    /// Index into the grid.
    pub index: usize,
    /// The chosen λ or α.
    pub value: f64,
    /// Its mean validation MAE over the folds.
    pub mean_mae: f64,
    /// The standard error of that mean.
    pub standard_error: f64,
    /// Its mean number of active coefficients over the folds.
    pub mean_nonzeros: f64,
    /// Grid indices on the Pareto front of (mean nonzeros, mean MAE), sparsest first.
    pub pareto: Vec<usize>,
    /// The uncorrected estimate's mean validation MAE over the folds; `None` without a
    /// baseline.
    #[serde(default)]
    pub uncorrected_mae: Option<f64>,
    /// Residual form only: no grid level beat the uncorrected estimate by the rule's margin, so
    /// the model keeps it — the target's correction has no terms. The fields above still
    /// describe the grid level the rule chose among the levels.
    #[serde(default)]
    pub keeps_uncorrected: bool,
    /// The written model's cross-validated MAE for this target is worse than the uncorrected
    /// estimate's (only possible in the direct form, which cannot keep it).
    #[serde(default)]
    pub worse_than_uncorrected: bool,
}

impl Choice {
    /// The cross-validated MAE of what the model writes for this target: the uncorrected
    /// estimate's when it is kept, else the chosen level's.
    pub fn written_mae(&self) -> f64 {
        match self.uncorrected_mae {
            Some(u) if self.keeps_uncorrected => u,
            _ => self.mean_mae,
        }
    }

    /// The [`Diagnostic::WorseThanUncorrected`] of this choice (target index `target`), when
    /// the written model cross-validates worse than the uncorrected estimate.
    pub fn diagnostic(&self, target: usize, residual: bool) -> Option<Diagnostic> {
        let uncorrected_mae = self.uncorrected_mae?;
        self.worse_than_uncorrected
            .then_some(Diagnostic::WorseThanUncorrected {
                target,
                mae: self.mean_mae,
                uncorrected_mae,
                residual,
            })
    }
}

/// Chooses one grid point per target by `rule` (see the [module documentation](self)).
///
/// # Panics
/// Never for a [`CvPath`] made by [`cross_validate`]; an empty grid or fold list built by hand
/// is a programming error.
pub fn select(cv: &CvPath, rule: Rule) -> Vec<Choice> {
    let points = cv.grid.len();
    (0..cv.targets.len())
        .map(|t| {
            let err: Vec<f64> = (0..points).map(|i| cv.mean_mae(i, t)).collect();
            let nnz: Vec<f64> = (0..points).map(|i| cv.mean_nonzeros(i, t)).collect();
            // Lexicographic (error, nonzeros): among equal errors the sparser point wins.
            let by_error = |a: &usize, b: &usize| {
                err[*a]
                    .total_cmp(&err[*b])
                    .then(nnz[*a].total_cmp(&nnz[*b]))
            };
            let best = (0..points).min_by(by_error).unwrap_or(0);
            // The margin by which a level must beat a sparser one.
            let margin = match rule {
                Rule::Min => 0.0,
                Rule::OneStandardError => cv.standard_error(best, t),
            };
            let uncorrected_mae = cv.uncorrected_mean_mae(t);
            // The uncorrected estimate is the sparsest candidate of all (no terms).
            let keeps_uncorrected =
                cv.residual && uncorrected_mae.is_some_and(|u| u <= err[best] + margin);
            let index = match rule {
                Rule::Min => best,
                Rule::OneStandardError => {
                    let limit = err[best] + margin;
                    (0..points)
                        .filter(|&i| err[i] <= limit)
                        .min_by(|a, b| {
                            nnz[*a]
                                .total_cmp(&nnz[*b])
                                .then(err[*a].total_cmp(&err[*b]))
                        })
                        .unwrap_or(best)
                }
            };
            Choice {
                target: cv.targets[t].clone(),
                index,
                value: cv.grid[index],
                mean_mae: err[index],
                standard_error: cv.standard_error(index, t),
                mean_nonzeros: nnz[index],
                pareto: pareto_front(&nnz, &err),
                uncorrected_mae,
                keeps_uncorrected,
                worse_than_uncorrected: !keeps_uncorrected
                    && uncorrected_mae.is_some_and(|u| err[index] > u),
            }
        })
        .collect()
}

/// Indices of the points not dominated in (nonzeros, error): no other point has at most as many
/// nonzeros and a strictly lower error, or fewer nonzeros and an error at most as low. Sorted by
/// nonzeros, sparsest first; of exact duplicates the first is kept.
pub fn pareto_front(nonzeros: &[f64], errors: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..nonzeros.len().min(errors.len())).collect();
    order.sort_by(|&a, &b| {
        nonzeros[a]
            .total_cmp(&nonzeros[b])
            .then(errors[a].total_cmp(&errors[b]))
            .then(a.cmp(&b))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if errors[i] < best {
            best = errors[i];
            front.push(i);
        }
    }
    front
}

/// A solver that solves each target with its own configuration (the per-target levels a
/// selection chose), so the refitted model is one [`SparseModel`] with one fit report.
#[derive(Debug)]
pub struct PerTarget {
    name: &'static str,
    solvers: Vec<Box<dyn Solver>>,
}

impl PerTarget {
    /// One solver per target, in the targets' order; `name` is the family's (`"lasso"`).
    pub fn new(name: &'static str, solvers: Vec<Box<dyn Solver>>) -> Self {
        Self { name, solvers }
    }
}

impl Solver for PerTarget {
    fn name(&self) -> &'static str {
        self.name
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({
            "per_target": self.solvers.iter().map(|s| s.config()).collect::<Vec<_>>()
        })
    }

    /// Each target by its own solver's [`Solver::solve_target`]: one solve per target.
    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let k = problem.n_targets();
        if self.solvers.len() != k {
            return Err(sins_core::CoreError::Shape(format!(
                "{} per-target solvers for {k} targets",
                self.solvers.len()
            )));
        }
        let targets = (0..k)
            .map(|t| self.solvers[t].solve_target(problem, t))
            .collect::<Result<Vec<_>>>()?;
        Solution::from_targets(problem.n_terms(), targets)
    }

    fn solve_target(&self, problem: &LinearProblem<'_>, target: usize) -> Result<TargetSolution> {
        sins_core::check_target(problem, target)?;
        match self.solvers.get(target) {
            Some(s) if self.solvers.len() == problem.n_targets() => s.solve_target(problem, target),
            _ => Err(sins_core::CoreError::Shape(format!(
                "{} per-target solvers for {} targets",
                self.solvers.len(),
                problem.n_targets()
            ))),
        }
    }
}

/// Fits each target at its chosen level on **all** rows of `data` (cross-validation chose the
/// level; the final model uses every observation, as `LassoCV` does); direct form.
///
/// # Errors
/// As [`SparseModel::fit`], or a chosen value the family rejects.
pub fn refit(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    choices: &[Choice],
) -> Result<SparseModel> {
    refit_with(data, library, family, choices, &FitOptions::default())
}

/// [`refit`] in the form `options` asks for (the one the choices were cross-validated in). A
/// target that [keeps the uncorrected estimate](Choice::keeps_uncorrected) gets a correction
/// with no terms.
///
/// # Errors
/// As [`SparseModel::fit_with`], or a chosen value the family rejects.
pub fn refit_with(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    choices: &[Choice],
    options: &FitOptions,
) -> Result<SparseModel> {
    let solver = refit_solver(family, choices, options)?;
    SparseModel::fit_with(data, library, &solver, options)
}

/// The solver of [`refit_with`]: each target at its chosen level, or with no correction where
/// a residual target keeps the uncorrected estimate (for a refit that streams its rows,
/// [`sins_core::stream::fit`]).
///
/// # Errors
/// A chosen value the family rejects.
pub fn refit_solver(
    family: &PathFamily,
    choices: &[Choice],
    options: &FitOptions,
) -> Result<PerTarget> {
    let solvers = choices
        .iter()
        .map(|c| {
            if c.keeps_uncorrected && options.residual {
                Ok(Box::new(NoCorrection) as Box<dyn Solver>)
            } else {
                family.solver(c.value)
            }
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(PerTarget::new(family_name(family), solvers))
}

/// The solver of a residual target that keeps the uncorrected estimate: every coefficient of
/// its correction is zero and none is active.
#[derive(Debug, Clone, Copy)]
struct NoCorrection;

impl Solver for NoCorrection {
    fn name(&self) -> &'static str {
        "none"
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({ "keeps_uncorrected": true })
    }

    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let (n, k) = (problem.n_terms(), problem.n_targets());
        Ok(Solution {
            coefficients: ndarray::Array2::zeros((n, k)),
            support: ndarray::Array2::from_elem((n, k), false),
            iterations: vec![0; k],
            converged: vec![true; k],
            diagnostics: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests;
