//! Regularisation paths: one solver family swept over a grid of its sparsity parameter.
//!
//! A path solves the training problem (one pass over the training rows for its normal
//! equations) at every grid value — STLSQ's threshold λ, the LASSO's or ridge's α — and scores
//! each point on a time-ordered holdout: train on the first ⌊p·m⌋ rows, validate on the rest
//! (p = 0.7 by default), never shuffled. The LASSO path warm-starts each point from the
//! previous one, so a descending grid (the default) costs little more than one fit.
//!
//! Default grids, log-spaced and descending (sparse to dense):
//! - LASSO: from `α_max = max_t max_j |Ψ_jᵀ(y_t − ȳ_t)|/m` (every penalised coefficient zero)
//!   down to `1e-4 ×` the smallest per-target α_max, so every target sees scikit-learn's
//!   `eps = 1e-3`…`1e-4` range even when the targets are in different units;
//! - STLSQ: from just above the largest to the smallest nonzero |φ_OLS| of the training
//!   problem (in the normalised space when the solver normalises), the range over which the
//!   first thresholding step goes from eliminating every term to eliminating none;
//! - ridge (a shrinkage baseline, no sparsity): from the largest diagonal entry of the
//!   (equilibrated, with `normalize`) Gram matrix down to `1e-10 ×` it.
//!
//! So the first point of a default grid zeroes every term (STLSQ) or every penalised term (the
//! LASSO keeps its unpenalised intercept): in the residual form ([`FitOptions`]) that is the
//! uncorrected estimate, or the estimate with a constant offset.
//!
//! Every path also reports the **uncorrected** estimate's holdout MAE per target (the targets'
//! paired inputs taken as is), so each level can be read against applying no correction.

use std::ops::Range;

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};
use sins_core::angles::{AngleDiagnostic, unwrap_angles};
use sins_core::{
    CoreError, Dataset, Diagnostic, ErrorStats, Features, FitOptions, Library, LinearProblem,
    Pairing, Result, Solution, Solver, split,
};

use crate::lasso::{LassoMethod, LassoParams, Reduced};
use crate::linalg;
use crate::normalize::ScaledProblem;
use crate::ols::OlsParams;
use crate::stlsq::StlsqParams;
pub use crate::validation::{ValidationSums, validation_mae};

/// The solver family a path sweeps, with every setting but the swept parameter.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum PathFamily {
    /// STLSQ over its threshold λ (the configured threshold is replaced at each point).
    Stlsq(StlsqParams),
    /// LASSO / elastic net over α (the configured α is replaced at each point).
    Lasso(LassoParams),
    /// Ridge regression over its α (the configured α is replaced at each point): no sparsity,
    /// a shrinkage baseline for the sparse families.
    Ridge(OlsParams),
}

impl PathFamily {
    /// The name of the swept parameter in reports and JSON: `"lambda"` or `"alpha"`.
    pub fn parameter(&self) -> &'static str {
        match self {
            Self::Stlsq(_) => "lambda",
            Self::Lasso(_) | Self::Ridge(_) => "alpha",
        }
    }

    /// The solver at one grid value, validated.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when `value` is not a valid threshold or α.
    pub fn solver(&self, value: f64) -> Result<Box<dyn Solver>> {
        Ok(match self {
            Self::Stlsq(p) => Box::new(p.clone().threshold(value).check()?),
            Self::Lasso(p) => Box::new(p.clone().alpha(value).check()?),
            Self::Ridge(p) => Box::new(p.clone().alpha(value).check()?),
        })
    }
}

/// The grid of a path.
#[derive(Debug, Clone, PartialEq)]
pub enum Grid {
    /// These values, in this order.
    Given(Vec<f64>),
    /// `n_points` log-spaced values over the family's default range (see the module docs).
    LogSpaced {
        /// Number of points, 1 to [`MAX_GRID_POINTS`].
        n_points: usize,
    },
}

/// The most points a default grid may have: far more than a path resolves (50 is the usual
/// number), and few enough that the solutions of every point fit in memory.
pub const MAX_GRID_POINTS: usize = 10_000;

impl Grid {
    /// The grid values for `family` on the training problem `problem`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for an empty grid, zero points, or a value the family
    /// rejects (negative, NaN).
    pub fn values(&self, problem: &LinearProblem<'_>, family: &PathFamily) -> Result<Vec<f64>> {
        let values = match self {
            Self::Given(v) => {
                if v.is_empty() {
                    return Err(CoreError::invalid(
                        "grid",
                        "(empty)",
                        "give at least one value, e.g. `grid` = [0.1, 0.01, 0.001]",
                    ));
                }
                v.clone()
            }
            Self::LogSpaced { n_points } if !(1..=MAX_GRID_POINTS).contains(n_points) => {
                return Err(CoreError::invalid(
                    "n_points",
                    n_points,
                    format!("must be between 1 and {MAX_GRID_POINTS}"),
                ));
            }
            Self::LogSpaced { n_points } => {
                let (hi, lo) = default_range(problem, family)?;
                log_spaced(hi, lo, *n_points)
            }
        };
        for &v in &values {
            family.solver(v)?;
        }
        Ok(values)
    }
}

/// `n` values from `hi` down to `lo`, evenly spaced in log scale (`[hi]` for one point; all
/// equal to `hi` when the range is empty).
pub fn log_spaced(hi: f64, lo: f64, n: usize) -> Vec<f64> {
    if n <= 1 || !(lo > 0.0 && hi > lo) {
        return vec![hi; n.max(1)];
    }
    let ratio = (lo / hi).ln();
    (0..n)
        .map(|i| hi * (ratio * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// The default (largest, smallest) grid value of `family` on `problem`.
///
/// # Errors
/// [`CoreError::InvalidParameter`] when there is no such range: ridge (`l1_ratio = 0`) has no
/// α at which every coefficient is zero (scikit-learn refuses it too), and targets that are
/// constant on the training rows (or whose OLS coefficients are all zero) give an empty range.
fn default_range(problem: &LinearProblem<'_>, family: &PathFamily) -> Result<(f64, f64)> {
    let (hi, lo) = match family {
        PathFamily::Lasso(p) => {
            if p.l1_ratio == 0.0 {
                return Err(CoreError::invalid(
                    "l1_ratio",
                    0,
                    "has no default α grid: the grid starts at the α where every penalised \
                     coefficient is zero, which a pure ridge penalty never reaches; give the \
                     values as the `grid` (e.g. 100, 10, 1, 0.1), or an `l1_ratio` above 0",
                ));
            }
            let reduced = Reduced::of(problem, p)?;
            let maxima: Vec<f64> = (0..problem.n_targets())
                .map(|t| reduced.alpha_max(t, p.l1_ratio))
                .filter(|&a| a > 0.0 && a.is_finite())
                .collect();
            let hi = maxima.iter().copied().fold(0.0, f64::max);
            let lo = maxima.iter().copied().fold(f64::INFINITY, f64::min) * 1e-4;
            (hi, lo)
        }
        PathFamily::Ridge(p) => {
            // α against the (equilibrated) Gram diagonal: from as much shrinkage as the data's
            // largest column carries down to a 10⁻¹⁰ nudge, below which ridge is OLS to rounding.
            let working = ScaledProblem::new(problem, p.clone().check()?.normalize());
            let gram = working.gram();
            let hi = (0..gram.nrows()).map(|j| gram[(j, j)]).fold(0.0, f64::max);
            (hi, hi * 1e-10)
        }
        PathFamily::Stlsq(p) => {
            let stlsq = p.clone().check()?;
            let working = ScaledProblem::new(problem, stlsq.normalization());
            let all: Vec<usize> = (0..problem.n_terms()).collect();
            let (mut hi, mut lo) = (0.0_f64, f64::INFINITY);
            let mut kernel = linalg::LeastSquares::new(&working);
            for t in 0..problem.n_targets() {
                let fit = kernel.solve(t, &all, stlsq.ridge_alpha())?;
                for c in fit.coef.iter().map(|c| c.abs()).filter(|&c| c > 0.0) {
                    hi = hi.max(c);
                    lo = lo.min(c);
                }
            }
            // A term survives when |φ| ≥ λ: start a hair above the largest, so the first point
            // eliminates every term (in the residual form, no correction at all).
            (hi * (1.0 + 1e-9), lo)
        }
    };
    if !(hi > 0.0 && hi.is_finite()) {
        return Err(CoreError::invalid(
            "n_points",
            "(default grid)",
            format!(
                "there is no default {} grid on these data: every target is constant on the \
                 training rows (or no term relates to it); give the values as the `grid`",
                family.parameter()
            ),
        ));
    }
    Ok((hi, lo))
}

/// Solves `problem` at every value of `grid`, in order. The LASSO reuses one reduced problem
/// and warm-starts coordinate descent from the previous point.
///
/// # Errors
/// A grid value the family rejects; whatever the solver reports as an error.
pub fn solve_grid(
    problem: &LinearProblem<'_>,
    family: &PathFamily,
    grid: &[f64],
) -> Result<Vec<Solution>> {
    match family {
        PathFamily::Lasso(p) => {
            let reduced = Reduced::of(problem, p)?;
            let mut warm = reduced.cold_starts(problem.n_targets());
            grid.iter()
                .map(|&alpha| {
                    let params = p.clone().alpha(alpha).check()?;
                    reduced.solve_all(problem, params.params(), &mut warm)
                })
                .collect()
        }
        PathFamily::Stlsq(_) | PathFamily::Ridge(_) => grid
            .iter()
            .map(|&v| family.solver(v)?.solve(problem))
            .collect(),
    }
}

/// One point of a path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    /// The swept parameter (λ or α).
    pub value: f64,
    /// Active coefficients per target.
    pub nonzeros: Vec<usize>,
    /// Mean absolute error on the validation rows, per target.
    pub validation_mae: Vec<f64>,
    /// Whether each target's solve converged.
    pub converged: Vec<bool>,
    /// What the solver reported beside its result at this point.
    #[serde(default)]
    pub diagnostics: Vec<Diagnostic>,
}

/// A path on a time-ordered holdout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathReport {
    /// `"lambda"` or `"alpha"`.
    pub parameter: String,
    /// The solver family (`"stlsq"` or `"lasso"`).
    pub solver: String,
    /// The target names.
    pub targets: Vec<String>,
    /// Training rows (the first ones).
    pub train_rows: Range<usize>,
    /// Validation rows (the rest).
    pub validation_rows: Range<usize>,
    /// One entry per grid value, in grid order.
    pub points: Vec<PathPoint>,
    /// What the angle columns of the training rows reported (crossing ±180°, gimbal lock).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub angle_diagnostics: Vec<AngleDiagnostic>,
    /// Whether the path fits the residual form (each point's coefficients are a correction of
    /// the paired inputs; its validation MAE is that of the corrected estimate).
    #[serde(default)]
    pub residual: bool,
    /// The uncorrected estimate's validation MAE per target; `None` when the targets cannot be
    /// paired with inputs (fewer inputs than targets, by position).
    #[serde(default)]
    pub uncorrected_mae: Option<Vec<f64>>,
}

impl PathReport {
    /// Whether each target's validation MAE at `point` is worse than the uncorrected estimate's
    /// (all `false` when there is no baseline).
    pub fn worse_than_uncorrected(&self, point: &PathPoint) -> Vec<bool> {
        match &self.uncorrected_mae {
            Some(u) => point
                .validation_mae
                .iter()
                .zip(u)
                .map(|(m, u)| m > u)
                .collect(),
            None => vec![false; point.validation_mae.len()],
        }
    }

    /// The report as the CLI's JSON: `{"parameter", "solver", "targets", "n_train",
    /// "n_validation", "form", "uncorrected_mae", "points": [{"lambda"|"alpha", "nonzeros",
    /// "validation_mae", "worse_than_uncorrected", "converged", "diagnostics"}]}`; without a
    /// baseline, `"uncorrected_mae"` and `"worse_than_uncorrected"` are absent; with
    /// `"angle_diagnostics"` when there are any.
    pub fn to_json(&self) -> serde_json::Value {
        let points: Vec<serde_json::Value> = self
            .points
            .iter()
            .map(|p| {
                let mut o = serde_json::Map::new();
                o.insert(self.parameter.clone(), p.value.into());
                o.insert("nonzeros".into(), p.nonzeros.clone().into());
                o.insert("validation_mae".into(), p.validation_mae.clone().into());
                if self.uncorrected_mae.is_some() {
                    o.insert(
                        "worse_than_uncorrected".into(),
                        self.worse_than_uncorrected(p).into(),
                    );
                }
                o.insert("converged".into(), p.converged.clone().into());
                o.insert(
                    "diagnostics".into(),
                    serde_json::to_value(&p.diagnostics).unwrap_or_default(),
                );
                serde_json::Value::Object(o)
            })
            .collect();
        let mut out = serde_json::json!({
            "parameter": self.parameter,
            "solver": self.solver,
            "targets": self.targets,
            "n_train": self.train_rows.len(),
            "n_validation": self.validation_rows.len(),
            "form": form_name(self.residual),
            "points": points,
        });
        if let (Some(o), false) = (out.as_object_mut(), self.angle_diagnostics.is_empty()) {
            o.insert(
                "angle_diagnostics".into(),
                serde_json::to_value(&self.angle_diagnostics).unwrap_or_default(),
            );
        }
        if let (Some(u), Some(o)) = (&self.uncorrected_mae, out.as_object_mut()) {
            o.insert("uncorrected_mae".into(), u.clone().into());
        }
        out
    }
}

/// `"direct"` or `"residual"`, as reports name the form.
fn form_name(residual: bool) -> &'static str {
    if residual { "residual" } else { "direct" }
}

/// The uncorrected estimate's MAE per target on `range` of `data`: the paired inputs taken as
/// the estimate of the targets.
///
/// # Errors
/// [`CoreError::Shape`] or [`CoreError::Empty`] when the range or pairing does not fit the data.
pub fn uncorrected_mae(data: &Dataset, pairing: &Pairing, range: Range<usize>) -> Result<Vec<f64>> {
    if range.is_empty() || range.end > data.n_rows() {
        return Err(CoreError::Shape(format!(
            "rows {}..{} are empty or outside the {} rows of the data",
            range.start,
            range.end,
            data.n_rows()
        )));
    }
    let (x, y) = rows(data, range);
    Ok(ErrorStats::compute_with(y, pairing.estimate(x)?.view(), data.target_angles())?.mae)
}

/// The family's machine name.
pub(crate) fn family_name(family: &PathFamily) -> &'static str {
    match family {
        PathFamily::Stlsq(_) => "stlsq",
        PathFamily::Lasso(_) => "lasso",
        PathFamily::Ridge(_) => "ridge",
    }
}

/// Evaluates `family` over `grid` on `data`'s time-ordered split: trains on the first
/// ⌊`train_fraction`·m⌋ rows, validates on the rest (direct form, baseline paired by
/// position). Angle columns are unwrapped about the training rows' circular means, as
/// [`SparseModel::fit`](sins_core::SparseModel::fit) does, and their validation errors are
/// wrapped.
///
/// # Errors
/// An invalid fraction (or one leaving no validation rows), fewer training rows than terms, an
/// invalid grid, or whatever the library or solver reject — all before any output is made.
pub fn holdout_path(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    train_fraction: f64,
) -> Result<PathReport> {
    holdout_path_with(
        data,
        library,
        family,
        grid,
        train_fraction,
        &FitOptions::default(),
    )
}

/// [`holdout_path`] in the form `options` asks for: in the residual form every point fits the
/// correction `Y − X_paired`, and the default grid is that of the correction. The pairs also
/// give the report's uncorrected baseline.
///
/// # Errors
/// As [`holdout_path`], and [`CoreError::BadPairs`] for pairs that do not fit the data.
pub fn holdout_path_with(
    data: &Dataset,
    library: &dyn Library,
    family: &PathFamily,
    grid: &Grid,
    train_fraction: f64,
    options: &FitOptions,
) -> Result<PathReport> {
    let (train, validation) = split::train_validation(
        "train_fraction",
        train_fraction,
        data.n_rows(),
        split::MIN_VALIDATION_ROWS,
    )?;
    let uncorrected = options
        .baseline_pairing(data)?
        .map(|p| uncorrected_mae(data, &p, validation.clone()))
        .transpose()?;
    let data = &options.working_data(data)?;
    let features = Features::from_library(library, data.n_inputs())?;
    if train.len() < features.n_terms() {
        return Err(CoreError::TooFewRows {
            n_rows: train.len(),
            n_terms: features.n_terms(),
        });
    }
    let unwrapped = unwrap_angles(data, train.clone())?;
    let data = unwrapped.data.as_ref();
    let (train_x, train_y) = rows(data, train.clone());
    let problem = LinearProblem::new(&features, train_x, train_y)?.stable(options.stable);
    let values = grid.values(&problem, family)?;
    let solutions = solve_grid(&problem, family, &values)?;
    let mae = validation_mae(&features, data, validation.clone(), &solutions)?;
    Ok(PathReport {
        parameter: family.parameter().into(),
        solver: family_name(family).into(),
        targets: data.target_names().to_vec(),
        train_rows: train,
        validation_rows: validation,
        points: points(&values, &solutions, mae),
        angle_diagnostics: unwrapped.diagnostics,
        residual: options.residual,
        uncorrected_mae: uncorrected,
    })
}

/// The points of a path: the grid `values`, their `solutions` and validation `mae`
/// (`[point][target]`), in grid order.
pub(crate) fn points(values: &[f64], solutions: &[Solution], mae: Vec<Vec<f64>>) -> Vec<PathPoint> {
    values
        .iter()
        .zip(solutions)
        .zip(mae)
        .map(|((&value, s), validation_mae)| PathPoint {
            value,
            nonzeros: s.nonzeros(),
            validation_mae,
            converged: s.converged.clone(),
            diagnostics: s.diagnostics.clone(),
        })
        .collect()
}

/// Views of the inputs and targets of `range` (no copy).
pub(crate) fn rows(
    data: &Dataset,
    range: Range<usize>,
) -> (ArrayView2<'_, f64>, ArrayView2<'_, f64>) {
    use ndarray::s;
    (
        data.inputs().slice_move(s![range.clone(), ..]),
        data.targets().slice_move(s![range, ..]),
    )
}

/// The LASSO family as the paths use it by default: coordinate descent, whose warm starts make a
/// path nearly as cheap as one fit (Clarabel gives the same points, one interior-point solve
/// each).
pub fn lasso_family(params: LassoParams) -> PathFamily {
    PathFamily::Lasso(params.method(LassoMethod::CoordinateDescent))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use sins_library::Polynomial;

    fn data() -> Dataset {
        // y0 = 1 + 2·x0 − x2 (+ a deterministic wiggle), y1 = 3·x1.
        let m = 200;
        let x = Array2::from_shape_fn((m, 3), |(i, j)| {
            ((i * (j + 3) * 7919) % 101) as f64 / 50.0 - 1.0
        });
        let y = Array2::from_shape_fn((m, 2), |(i, t)| {
            let r = x.row(i);
            let wiggle = 0.01 * ((i * 31) % 7) as f64;
            if t == 0 {
                1.0 + 2.0 * r[0] - r[2] + wiggle
            } else {
                3.0 * r[1] + wiggle
            }
        });
        let names = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect();
        Dataset::new(x, y, names("x", 3), names("y", 2)).unwrap()
    }

    #[test]
    fn lasso_path_runs_from_empty_to_full() {
        let d = data();
        let lib = Polynomial::new(1).unwrap();
        let family = lasso_family(LassoParams::default());
        let r = holdout_path(&d, &lib, &family, &Grid::LogSpaced { n_points: 20 }, 0.7).unwrap();
        assert_eq!(r.points.len(), 20);
        assert_eq!(
            (r.train_rows.clone(), r.validation_rows.clone()),
            (0..140, 140..200)
        );
        // α_max: only the intercepts survive; at α_max·1e-4 the true terms are all in.
        assert_eq!(r.points[0].nonzeros, vec![1, 1]);
        let last = r.points.last().unwrap();
        assert!(last.nonzeros[0] >= 3 && last.nonzeros[1] >= 2);
        assert!(last.validation_mae[0] < 0.05 && last.validation_mae[1] < 0.05);
        assert!(r.points.windows(2).all(|w| w[0].value > w[1].value));
        let json = r.to_json();
        assert!(json["points"][0]["alpha"].is_f64() && json["points"][0]["nonzeros"].is_array());
    }

    #[test]
    fn stlsq_path_and_bad_grids() {
        let d = data();
        let lib = Polynomial::new(1).unwrap();
        let family = PathFamily::Stlsq(StlsqParams::default());
        let r = holdout_path(&d, &lib, &family, &Grid::Given(vec![0.0, 0.5, 10.0]), 0.7).unwrap();
        assert_eq!(r.points[0].nonzeros, vec![4, 4]);
        assert_eq!(r.points[1].nonzeros, vec![3, 1]);
        assert!(r.to_json()["points"][2]["lambda"].is_f64());
        let bad = holdout_path(&d, &lib, &family, &Grid::Given(vec![0.1, -1.0]), 0.7).unwrap_err();
        assert!(bad.to_string().contains("`threshold`"), "{bad}");
        assert!(holdout_path(&d, &lib, &family, &Grid::Given(vec![]), 0.7).is_err());
        assert!(holdout_path(&d, &lib, &family, &Grid::LogSpaced { n_points: 0 }, 0.7).is_err());
        assert!(holdout_path(&d, &lib, &family, &Grid::LogSpaced { n_points: 5 }, 1.0).is_err());
    }

    #[test]
    fn ridge_path_spans_the_gram_diagonal_and_equals_ridge_fits() {
        let d = data();
        let lib = Polynomial::new(1).unwrap();
        let family = PathFamily::Ridge(OlsParams::new().normalize(true));
        let r = holdout_path(&d, &lib, &family, &Grid::LogSpaced { n_points: 11 }, 0.7).unwrap();
        assert_eq!(r.parameter, "alpha");
        // Unit-norm columns: the diagonal is 1, so the grid runs from 1 to 1e-10.
        let alphas: Vec<f64> = r.points.iter().map(|p| p.value).collect();
        assert!((alphas[0] - 1.0).abs() < 1e-12 && (alphas[10] - 1e-10).abs() < 1e-22);
        // Ridge keeps every term at every level.
        assert!(r.points.iter().all(|p| p.nonzeros == vec![4, 4]));
        // Each point is the ridge fit at its α: same validation error.
        let train = d.rows(0..140).unwrap();
        let features = Features::from_library(&lib, 3).unwrap();
        for p in [&r.points[0], &r.points[10]] {
            let ridge = OlsParams::ridge(p.value).normalize(true).check().unwrap();
            let fit = LinearProblem::new(&features, train.inputs(), train.targets()).unwrap();
            let solution = ridge.solve(&fit).unwrap();
            let mae = validation_mae(&features, &d, 140..200, &[solution]).unwrap();
            assert_eq!(mae[0], p.validation_mae);
        }
    }

    #[test]
    fn log_spacing() {
        let g = log_spaced(100.0, 0.01, 5);
        let want = [100.0, 10.0, 1.0, 0.1, 0.01];
        assert!(g.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12 * b));
        assert_eq!(log_spaced(3.0, 0.0, 2), vec![3.0, 3.0]);
    }
}
