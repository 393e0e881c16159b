//! Model variants against the paper's 28 × 6 baseline, on one time-ordered split.
//!
//! Every variant is fitted on the same first ⌊p·m⌋ rows and validated on the rest, by the
//! evaluation behind `sins cv` ([`sins_core::validate_model`]), so the baseline's row equals
//! `sins cv` at the same fraction. A variant whose level is cross-validated chooses it per
//! target on rolling-origin folds **of the training rows only** — the validation rows stay
//! unseen until the comparison — and is then refitted on all training rows.
//!
//! ```no_run
//! use sins::compare::{CompareOptions, Variant, compare, default_variants};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let data = sins::experiment::paper_dataset(63_551, 1)?;
//! let angles = data.angle_columns();
//! let variants = default_variants(data.input_names(), &angles)
//!     .into_iter()
//!     .map(|(name, spec)| Variant::parse(&name, &spec, data.input_names(), &angles))
//!     .collect::<Result<Vec<_>, _>>()?;
//! let comparison = compare(&data, &variants, &CompareOptions::default())?;
//! print!("{}", comparison.render());
//! # Ok(())
//! # }
//! ```

mod labels;
mod plot;
mod render;
mod stream;
mod variant;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

use serde::Serialize;
use sins_core::angles::AngleColumns;
use sins_core::split::{MIN_VALIDATION_ROWS, train_validation};
use sins_core::{
    CoreError, Dataset, Diagnostic, ErrorStats, FitOptions, Pairs, SparseModel, SplitEvaluation,
    baseline_pairing,
};
use sins_solvers::path::Grid;
use sins_solvers::select::{Choice, CvPath, Rule, cross_validate_with, refit_with, select};

pub use plot::pareto_figure;
pub use stream::compare_streamed;
pub use variant::{DEFAULT_THRESHOLD, SolverChoice, Variant, VariantError, library_spec};

/// The paper's configuration, always the first variant: 28-term quadratic library, STLSQ with
/// λ = 0.001 on raw units, 10 passes.
pub const BASELINE: (&str, &str) = ("paper", "poly:2/stlsq:0.001/iter=10");

/// The variants compared by default, the baseline first: the paper's STLSQ with λ chosen by
/// cross-validation on normalised columns, the same on the cubic library and on the quadratic
/// one with first harmonics of the angle inputs (when `angles` declares some inputs), the
/// LASSO and ridge with α chosen the same way, OLS on all 28 terms, and the residual forms of
/// the cross-validated STLSQ and LASSO (corrections that shrink toward none).
pub fn default_variants(inputs: &[String], angles: &AngleColumns) -> Vec<(String, String)> {
    let angles: Vec<&str> = inputs
        .iter()
        .map(String::as_str)
        .filter(|n| angles.is_angle(n))
        .collect();
    let trig = (!angles.is_empty()).then(|| {
        (
            "trig-stlsq-cv".to_owned(),
            format!("poly:2+trig:1@{}/stlsq:cv/normalize", angles.join(",")),
        )
    });
    let fixed = |n: &str, s: &str| (n.to_owned(), s.to_owned());
    [
        Some(fixed(BASELINE.0, BASELINE.1)),
        Some(fixed("stlsq-cv", "poly:2/stlsq:cv/normalize")),
        Some(fixed("poly3-stlsq-cv", "poly:3/stlsq:cv/normalize")),
        trig,
        Some(fixed("lasso-cv", "poly:2/lasso:cv/normalize")),
        Some(fixed("ridge-cv", "poly:2/ridge:cv/normalize")),
        Some(fixed("ols", "poly:2/ols")),
        Some(fixed(
            "residual-stlsq-cv",
            "poly:2/stlsq:cv/normalize,residual",
        )),
        Some(fixed(
            "residual-lasso-cv",
            "poly:2/lasso:cv/normalize,residual",
        )),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// The name of the tables' row of the uncorrected estimate, which no variant may take.
pub const UNCORRECTED_ROW: &str = "uncorrected";

/// How the comparison splits the rows and chooses cross-validated levels.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareOptions {
    /// Fraction of the rows (the first ones) to train on, in (0, 1).
    pub train_fraction: f64,
    /// Rolling-origin folds of the training rows for a cross-validated level.
    pub folds: usize,
    /// Rows left out between each fold's training and validation rows.
    pub gap: usize,
    /// How a cross-validated level is chosen.
    pub rule: Rule,
    /// Points of a cross-validated variant's default grid.
    pub n_points: usize,
    /// How targets pair with the inputs that estimate them: for the uncorrected baseline and
    /// every residual variant (by position unless given).
    pub pairs: Pairs,
}

impl CompareOptions {
    /// `variant`'s form, paired as these options pair.
    pub fn form_of(&self, variant: &Variant) -> FitOptions {
        FitOptions {
            pairs: self.pairs.clone(),
            ..variant.form.clone()
        }
    }

    /// The uncorrected baseline's form: the direct form, paired as these options pair.
    pub fn baseline_form(&self) -> FitOptions {
        FitOptions {
            pairs: self.pairs.clone(),
            ..FitOptions::default()
        }
    }
}

impl Default for CompareOptions {
    /// 70 % training, 5 folds without a gap, the least mean error, 20 grid points.
    fn default() -> Self {
        Self {
            train_fraction: 0.7,
            folds: 5,
            gap: 0,
            rule: Rule::Min,
            n_points: 20,
            pairs: Pairs::ByPosition,
        }
    }
}

/// One variant's outcome on the validation rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantResult {
    /// The variant's name.
    pub name: String,
    /// Its spec.
    pub spec: String,
    /// Active coefficients per target.
    pub nonzeros: Vec<usize>,
    /// Seconds from the training rows to the model: the cross-validation that chose the
    /// levels, when there is one, and the fit (normal equations and solve).
    pub fit_seconds: f64,
    /// Validation errors of the corrected estimate.
    pub corrected: ErrorStats,
    /// The variant's validation MAE over the baseline variant's, per target (below 1: better
    /// than the paper's configuration).
    pub ratio_to_baseline: Vec<f64>,
    /// The swept parameter (`lambda`, `alpha`) when the level was cross-validated.
    pub parameter: Option<String>,
    /// The level each target chose, when cross-validated; `None` for a target whose
    /// cross-validation kept the uncorrected estimate (residual form, no level beat it).
    pub levels: Option<Vec<Option<f64>>>,
    /// The library's term names, one per row of `coefficients`.
    pub terms: Vec<String>,
    /// The coefficients, one row per term, one column per target.
    pub coefficients: Vec<Vec<f64>>,
    /// What the solver reported (ill-conditioning, non-convergence…).
    pub diagnostics: Vec<Diagnostic>,
}

/// The comparison of every variant on one split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// p.
    pub train_fraction: f64,
    /// ⌊p·m⌋.
    pub n_train: usize,
    /// m − ⌊p·m⌋.
    pub n_validation: usize,
    /// The target columns.
    pub targets: Vec<String>,
    /// Validation errors of the uncorrected estimate (the inputs as the estimate of the targets).
    pub uncorrected: ErrorStats,
    /// One entry per variant, the baseline first.
    pub variants: Vec<VariantResult>,
}

/// Fits every variant on the training rows and validates it on the rest.
///
/// # Errors
/// An invalid `train_fraction` or one leaving fewer than two validation rows; inputs that cannot
/// serve as the baseline (their count differs from the targets'); no variants; whatever a
/// variant's fit or cross-validation rejects (too few rows for its library, invalid folds).
pub fn compare(
    data: &Dataset,
    variants: &[Variant],
    options: &CompareOptions,
) -> Result<Comparison, CoreError> {
    // The uncorrected estimate pairs targets with inputs by position, as `sins cv` does.
    let pairing = baseline_pairing(data, &options.baseline_form())?;
    check_variants(variants)?;
    let (train, validation) = train_validation(
        "train_fraction",
        options.train_fraction,
        data.n_rows(),
        MIN_VALIDATION_ROWS,
    )?;
    let train_data = data.rows(train.clone())?;
    let unseen = data.rows(validation.clone())?;
    let uncorrected = ErrorStats::compute_with(
        unseen.targets(),
        pairing.estimate(unseen.inputs())?.view(),
        data.target_angles(),
    )?;
    let cost = |v: &Variant| estimated_cost(v, data.n_inputs(), options.folds);
    let fitted = fit_all(variants, cost, |variant| {
        let start = Instant::now();
        let (model, chosen) = fit_variant(&train_data, variant, options)?;
        let fit_seconds = start.elapsed().as_secs_f64();
        let evaluation = sins_core::validate_model(
            data,
            &pairing,
            options.train_fraction,
            train.clone(),
            validation.clone(),
            &model,
        )?;
        Ok(Fitted {
            model,
            chosen,
            fit_seconds,
            evaluation,
        })
    })?;
    Ok(Comparison {
        train_fraction: options.train_fraction,
        n_train: train.len(),
        n_validation: validation.len(),
        targets: data.target_names().to_vec(),
        uncorrected,
        variants: results(variants, fitted),
    })
}

/// [`CoreError::InvalidParameter`] for no variants.
fn check_variants(variants: &[Variant]) -> Result<(), CoreError> {
    if variants.is_empty() {
        return Err(CoreError::invalid(
            "variants",
            "(none)",
            "give at least one variant to compare",
        ));
    }
    Ok(())
}

/// One variant fitted and validated, in memory or streamed.
struct Fitted {
    model: SparseModel,
    chosen: Chosen,
    fit_seconds: f64,
    evaluation: SplitEvaluation,
}

/// Every variant's result, its MAE against the first variant's (the baseline's).
fn results(variants: &[Variant], fitted: Vec<Fitted>) -> Vec<VariantResult> {
    let mut results: Vec<VariantResult> = Vec::with_capacity(variants.len());
    for (variant, fitted) in variants.iter().zip(fitted) {
        let Fitted {
            model,
            chosen,
            fit_seconds,
            evaluation,
        } = fitted;
        let baseline_mae = results
            .first()
            .map_or(&evaluation.corrected.mae, |b| &b.corrected.mae);
        let ratio_to_baseline = evaluation
            .corrected
            .mae
            .iter()
            .zip(baseline_mae)
            .map(|(v, b)| v / b)
            .collect();
        let coefficients = model
            .coefficients()
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect();
        results.push(VariantResult {
            name: variant.name.clone(),
            spec: variant.spec.clone(),
            nonzeros: evaluation.nonzeros,
            fit_seconds,
            corrected: evaluation.corrected,
            ratio_to_baseline,
            parameter: chosen.as_ref().map(|(p, _)| p.clone()),
            levels: chosen.map(|(_, l)| l),
            terms: model.term_names(),
            coefficients,
            diagnostics: evaluation.diagnostics,
        });
    }
    results
}

/// The swept parameter's name and the level each target chose (`None`: no correction).
type Chosen = Option<(String, Vec<Option<f64>>)>;

/// What a cross-validation of `cv` chose under `rule`: the choices, and the levels to report.
fn choose(cv: &CvPath, rule: Rule) -> (Vec<Choice>, Chosen) {
    let choices = select(cv, rule);
    let levels = choices
        .iter()
        .map(|c| (!c.keeps_uncorrected).then_some(c.value))
        .collect();
    (choices, Some((cv.parameter.clone(), levels)))
}

/// `work` on every variant, on the threads of the current rayon pool, the results in the
/// variants' order. Each thread takes the next variant from a queue ordered by `cost`,
/// heaviest first (a longest-processing-time schedule: the cubic and trigonometric
/// cross-validations would otherwise end up on one core); the variants share nothing, so the
/// results are the same on any number of threads. The first error in the variants' order wins.
fn fit_all<T: Send>(
    variants: &[Variant],
    cost: impl Fn(&Variant) -> usize,
    work: impl Fn(&Variant) -> Result<T, CoreError> + Sync,
) -> Result<Vec<T>, CoreError> {
    let mut order: Vec<usize> = (0..variants.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&variants[i])));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<T, CoreError>>>> =
        variants.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, variants.len().max(1));
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let result = work(&variants[i]);
                    *slots[i].lock().unwrap_or_else(PoisonError::into_inner) = Some(result);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|slot| {
            slot.into_inner()
                .unwrap_or_else(PoisonError::into_inner)
                .expect("every variant is taken from the queue")
        })
        .collect()
}

/// A variant's cost in Gram-pass units: terms² per pass over the training rows, one pass for a
/// fixed level, the folds, the grid's pass and the refit for a cross-validated one. A library that cannot be built counts as free: its error comes out of `work` at once.
fn estimated_cost(variant: &Variant, n_inputs: usize, folds: usize) -> usize {
    let terms = variant.library.terms(n_inputs).map_or(0, |t| t.len());
    let passes = match variant.solver {
        SolverChoice::Fixed(_) => 1,
        SolverChoice::CrossValidated(_) => folds + 2,
    };
    terms * terms * passes
}

fn fit_variant(
    train: &Dataset,
    variant: &Variant,
    options: &CompareOptions,
) -> Result<(SparseModel, Chosen), CoreError> {
    let (library, form) = (variant.library.as_ref(), &options.form_of(variant));
    match &variant.solver {
        SolverChoice::Fixed(solver) => Ok((
            SparseModel::fit_with(train, library, solver.as_ref(), form)?,
            None,
        )),
        SolverChoice::CrossValidated(family) => {
            let grid = Grid::LogSpaced {
                n_points: options.n_points,
            };
            let (folds, gap) = (options.folds, options.gap);
            let cv = cross_validate_with(train, library, family, &grid, folds, gap, form)?;
            let (choices, chosen) = choose(&cv, options.rule);
            let model = refit_with(train, library, family, &choices, form)?;
            Ok((model, chosen))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trigonometric_default_follows_the_angle_declaration() {
        let inputs: Vec<String> = ["x_tx", "x_roll", "x_yaw"].map(String::from).to_vec();
        let spec_of = |angles: &AngleColumns| {
            default_variants(&inputs, angles)
                .into_iter()
                .find(|(name, _)| name == "trig-stlsq-cv")
                .map(|(_, spec)| spec)
        };
        assert_eq!(
            spec_of(&AngleColumns::ByName).as_deref(),
            Some("poly:2+trig:1@x_roll,x_yaw/stlsq:cv/normalize")
        );
        assert_eq!(
            spec_of(&AngleColumns::Named(vec!["x_yaw".into()])).as_deref(),
            Some("poly:2+trig:1@x_yaw/stlsq:cv/normalize")
        );
        assert_eq!(spec_of(&AngleColumns::None), None);
        let all = default_variants(&inputs, &AngleColumns::ByName);
        assert_eq!(all[0], (BASELINE.0.to_owned(), BASELINE.1.to_owned()));
    }
}
