//! [`compare`](super::compare) on a data file read in chunks, never whole: every variant's
//! sums from the same passes over the file, so the reading is paid once for all of them.
//!
//! Four passes whatever the number of variants: the rows are counted; one pass over the
//! training rows sums, for every variant, the normal equations of its fit and, for a
//! cross-validated one, those of every fold's training rows ([`prefix_sums_of_each`]: an
//! accumulator per variant and form, copied where each fold ends); one pass over the folds'
//! validation blocks scores every cross-validated variant's path ([`score_each`]); and one
//! pass over the validation rows scores every model ([`validate_models`]). A variant whose
//! Gram matrix the solvers cannot trust (a least-squares fit on all its terms says so) is
//! summed again in one more training pass with the R factor of `[Ψ | Y]` (a TSQR), so its
//! solves fall back on R where a fit in memory falls back on a QR of Ψ. Memory holds a few
//! chunks and the sums, not the rows. The comparison equals the in-memory one on the same rows
//! (coefficients and errors to rounding; the solves have the normal equations, not the rows).

use std::time::Instant;

use sins_core::split::{MIN_VALIDATION_ROWS, train_validation};
use sins_core::stream::{
    DataStream, Factor, Order, Prefixes, Stage, Sums, model_from_sums, prefix_sums_of_each,
    validate_models,
};
use sins_core::{
    CoreError, Diagnostic, Features, Pairing, Solver, SparseModel, baseline_pairing_of,
};
use sins_solvers::OlsParams;
use sins_solvers::path::{Grid, PathFamily};
use sins_solvers::select::{Rule, refit_solver};
use sins_solvers::stream::{FoldedPath, Scores, SolvedPath, score_each};

use super::{
    Chosen, CompareOptions, Comparison, Fitted, SolverChoice, Variant, check_variants, choose,
    results,
};

/// [`compare`](super::compare) on the rows of `stream`, read in chunks: the same comparison
/// (to rounding), in four passes over the file. `fit_seconds` counts each variant's own sums
/// and solves; the reading and the scoring of the folds, shared by every variant, are not in
/// it. `progress` is told the stage and the rows read in it.
///
/// # Errors
/// As [`compare`](super::compare), and the file's errors (a bad cell, with its line and column).
pub fn compare_streamed(
    stream: &DataStream,
    variants: &[Variant],
    options: &CompareOptions,
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<Comparison, CoreError> {
    let (inputs, targets) = (stream.input_names(), stream.target_names());
    let baseline = baseline_pairing_of(inputs, targets, &options.baseline_form())?;
    check_variants(variants)?;
    // The fraction is checked before the rows are counted (any count would do).
    train_validation(
        "train_fraction",
        options.train_fraction,
        usize::MAX,
        MIN_VALIDATION_ROWS,
    )?;
    progress(Stage::Counting, 0);
    let m = stream.count_rows()?;
    let (train, validation) = train_validation(
        "train_fraction",
        options.train_fraction,
        m,
        MIN_VALIDATION_ROWS,
    )?;
    let grid = Grid::LogSpaced {
        n_points: options.n_points,
    };
    let plans = variants
        .iter()
        .map(|v| Plan::new(stream, v, &grid, train.len(), options))
        .collect::<Result<Vec<_>, _>>()?;
    // One pass: every variant's fit sums, and every cross-validated one's fold sums; then one
    // more for the variants whose Gram cannot be trusted, with the R factor of the fallback a
    // fit in memory takes (a QR of Ψ).
    let fit_end = [train.end];
    let all: Vec<&Plan<'_>> = plans.iter().collect();
    let mut sums = train_sums(stream, &all, &fit_end, false, progress)?;
    let untrusted = plans
        .iter()
        .zip(&sums)
        .map(|(plan, sums)| plan.untrusted(sums))
        .collect::<Result<Vec<_>, _>>()?;
    if untrusted.contains(&true) {
        let again: Vec<&Plan<'_>> = all
            .iter()
            .zip(&untrusted)
            .filter_map(|(&plan, &u)| u.then_some(plan))
            .collect();
        let refreshed = train_sums(stream, &again, &fit_end, true, progress)?;
        let slots = sums.iter_mut().zip(&untrusted).filter(|(_, u)| **u);
        for ((slot, _), fresh) in slots.zip(refreshed) {
            *slot = fresh;
        }
    }
    drop(all);
    let steps = plans
        .into_iter()
        .zip(sums)
        .map(|(plan, sums)| plan.train(stream, sums))
        .collect::<Result<Vec<_>, _>>()?;
    // One pass over the folds' blocks: every cross-validated variant's path scored.
    let mut scores = score_folds(stream, &steps, progress)?.into_iter();
    let mut models = Vec::with_capacity(steps.len());
    let mut fitted = Vec::with_capacity(steps.len());
    for step in steps {
        let (model, chosen, seconds) = match step {
            Step::Fitted(model) => {
                let seconds = model.fit_report().seconds;
                (*model, None, seconds)
            }
            Step::Solved(solved) => {
                let scores = scores
                    .next()
                    .ok_or_else(|| missing("the scores of its folds"))?;
                solved.refit(stream, scores, options.rule)?
            }
        };
        fitted.push((chosen, seconds));
        models.push(model);
    }
    // One pass over the validation rows: every model scored.
    let evaluations = validate_models(
        stream,
        &baseline,
        options.train_fraction,
        train.clone(),
        validation.clone(),
        &models,
        &mut |rows| progress(Stage::Validation, rows),
    )?;
    let uncorrected = evaluations
        .first()
        .map(|e| e.baseline.clone())
        .ok_or_else(|| missing("a variant"))?;
    let fitted = models
        .into_iter()
        .zip(fitted)
        .zip(evaluations)
        .map(|((model, (chosen, fit_seconds)), evaluation)| Fitted {
            model,
            chosen,
            fit_seconds,
            evaluation,
        })
        .collect();
    Ok(Comparison {
        train_fraction: options.train_fraction,
        n_train: train.len(),
        n_validation: validation.len(),
        targets: targets.to_vec(),
        uncorrected,
        variants: results(variants, fitted),
    })
}

/// The sums of every job of `plans` ([`Plan::jobs`], with the R factor of the fallback when
/// `fallback`), from one pass over the training rows: per plan, per job, per end.
fn train_sums(
    stream: &DataStream,
    plans: &[&Plan<'_>],
    fit_end: &[usize],
    fallback: bool,
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<Vec<Vec<Vec<Sums>>>, CoreError> {
    let per_plan: Vec<Vec<Prefixes<'_>>> =
        plans.iter().map(|p| p.jobs(fit_end, fallback)).collect();
    let jobs: Vec<Prefixes<'_>> = per_plan.iter().flatten().copied().collect();
    let mut sums = prefix_sums_of_each(stream, &jobs, &mut |rows| progress(Stage::Training, rows))?
        .into_iter();
    Ok(per_plan
        .iter()
        .map(|jobs| sums.by_ref().take(jobs.len()).collect())
        .collect())
}

/// Whether the solvers would find the Gram matrix of `sums` too ill-conditioned to trust: a
/// least-squares fit on every term says so (a support of fewer terms is no worse conditioned).
fn gram_untrusted(sums: &Sums, features: &Features) -> Result<bool, CoreError> {
    let solution = OlsParams::new().check()?.solve(&sums.problem(features)?)?;
    Ok(solution
        .diagnostics
        .iter()
        .any(|d| matches!(d, Diagnostic::IllConditioned { .. })))
}

/// The error for a step's input that the steps before should have made (never seen: each pass
/// gives one result per job it was given).
fn missing(what: &str) -> CoreError {
    CoreError::Empty(format!("{what} (a streamed comparison lost track of it)"))
}

/// The scores of every cross-validated variant's folds, in the variants' order, from one pass
/// over the folds' validation blocks (none without such a variant).
fn score_folds(
    stream: &DataStream,
    steps: &[Step<'_>],
    progress: &mut dyn FnMut(Stage, usize),
) -> Result<Vec<Scores>, CoreError> {
    let mut scorings = steps
        .iter()
        .filter_map(|step| match step {
            Step::Solved(s) => Some(s.cv.scoring(&s.path)),
            Step::Fitted(_) => None,
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !scorings.is_empty() {
        score_each(stream, &mut scorings, progress)?;
    }
    scorings.into_iter().map(|s| s.finish()).collect()
}

/// A variant's fit: the library's features and the form's pairing.
struct Fit<'a> {
    variant: &'a Variant,
    features: Features,
    /// The residual form's pairing; `None` for the direct form.
    pairing: Option<Pairing>,
}

impl Fit<'_> {
    /// The model `solver` fits to the training rows' sums.
    fn model(
        &self,
        stream: &DataStream,
        sums: &Sums,
        solver: &dyn Solver,
    ) -> Result<SparseModel, CoreError> {
        let library = self.variant.library.as_ref();
        let pairing = self.pairing.clone();
        model_from_sums(stream, &self.features, sums, pairing, library, solver)
    }
}

/// How a variant's solver is set.
enum How<'a> {
    /// At a fixed level.
    Fixed(&'a dyn Solver),
    /// At the levels the cross-validation on the training rows chooses (boxed: the folds'
    /// library and sums are hundreds of bytes beside a reference).
    CrossValidated(&'a PathFamily, Box<FoldedPath<'a>>),
}

/// What a variant needs of the passes.
struct Plan<'a> {
    fit: Fit<'a>,
    how: How<'a>,
}

/// A variant after the training pass (boxed: a model and a solved path differ in size by
/// hundreds of bytes).
enum Step<'a> {
    /// A fixed level's model.
    Fitted(Box<SparseModel>),
    /// A cross-validated variant's path, solved on every fold, to score.
    Solved(Box<Solved<'a>>),
}

/// A cross-validated variant's path solved on every fold, and the sums to refit it on.
struct Solved<'a> {
    fit: Fit<'a>,
    family: &'a PathFamily,
    cv: FoldedPath<'a>,
    path: SolvedPath,
    /// The training rows' sums, in the model's form.
    sums: Sums,
    /// Seconds in the folds' sums and solves.
    seconds: f64,
}

impl<'a> Plan<'a> {
    /// The plan of `variant` on the first `n_train` rows of `stream`, checked before any row is
    /// read (as the in-memory fit checks it: pairs, folds, rows enough for the library).
    fn new(
        stream: &'a DataStream,
        variant: &'a Variant,
        grid: &'a Grid,
        n_train: usize,
        options: &CompareOptions,
    ) -> Result<Self, CoreError> {
        let (inputs, targets) = (stream.input_names(), stream.target_names());
        let (library, form) = (variant.library.as_ref(), &options.form_of(variant));
        let pairing = form.residual_pairing_of(inputs, targets)?;
        let how = match &variant.solver {
            SolverChoice::Fixed(solver) => How::Fixed(solver.as_ref()),
            SolverChoice::CrossValidated(family) => How::CrossValidated(
                family,
                Box::new(FoldedPath::new(
                    stream,
                    library,
                    family,
                    grid,
                    n_train,
                    options.folds,
                    options.gap,
                    form,
                )?),
            ),
        };
        let features = Features::from_library(library, inputs.len())?;
        if n_train < features.n_terms() {
            return Err(CoreError::TooFewRows {
                n_rows: n_train,
                n_terms: features.n_terms(),
            });
        }
        let fit = Fit {
            variant,
            features,
            pairing,
        };
        Ok(Self { fit, how })
    }

    /// The sums the variant needs: its fit's, of the rows before `fit_end` in the model's form,
    /// then the cross-validation's, when it has one; with `fallback`, the R factor too, for
    /// the solves whose Gram cannot be trusted.
    fn jobs<'s>(&'s self, fit_end: &'s [usize], fallback: bool) -> Vec<Prefixes<'s>> {
        let factor = match Factor::stable_if(self.fit.variant.form.stable) {
            Factor::Without if fallback => Factor::Fallback,
            factor => factor,
        };
        let fit = Prefixes {
            ends: fit_end,
            features: &self.fit.features,
            pairing: self.fit.pairing.as_ref(),
            order: Order::UnwrapFirst,
            factor,
        };
        let cv = match &self.how {
            How::Fixed(_) => None,
            How::CrossValidated(_, cv) => Some(cv.prefixes(fallback)),
        };
        std::iter::once(fit).chain(cv).collect()
    }

    /// Whether any of the variant's `sums` (of its [`Plan::jobs`]) has a Gram matrix the
    /// solvers cannot trust, so that its solves need the R factor (not asked for when the
    /// variant solves from R throughout anyway).
    fn untrusted(&self, sums: &[Vec<Sums>]) -> Result<bool, CoreError> {
        if self.fit.variant.form.stable {
            return Ok(false);
        }
        for s in sums.iter().flatten() {
            if gram_untrusted(s, &self.fit.features)? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The variant after the training pass, from the sums of its [`Plan::jobs`]: a fixed
    /// level's model fitted, a cross-validated path solved on every fold.
    fn train(self, stream: &DataStream, sums: Vec<Vec<Sums>>) -> Result<Step<'a>, CoreError> {
        let mut sums = sums.into_iter();
        let mut next = || sums.next().ok_or_else(|| missing("the sums of a variant"));
        let fit_sums = next()?
            .pop()
            .ok_or_else(|| missing("the sums of a variant's training rows"))?;
        Ok(match self.how {
            How::Fixed(solver) => {
                Step::Fitted(Box::new(self.fit.model(stream, &fit_sums, solver)?))
            }
            How::CrossValidated(family, cv) => {
                let fold_sums = next()?;
                let start = Instant::now();
                let path = cv.solve(&fold_sums)?;
                let summing = fold_sums.last().map_or(0.0, Sums::seconds);
                Step::Solved(Box::new(Solved {
                    fit: self.fit,
                    family,
                    cv: *cv,
                    path,
                    sums: fit_sums,
                    seconds: summing + start.elapsed().as_secs_f64(),
                }))
            }
        })
    }
}

impl Solved<'_> {
    /// The levels the folds' `scores` choose under `rule`, the model refitted at them, and the
    /// seconds of the variant's sums and solves.
    fn refit(
        self,
        stream: &DataStream,
        scores: Scores,
        rule: Rule,
    ) -> Result<(SparseModel, Chosen, f64), CoreError> {
        let (choices, chosen) = choose(&self.cv.report(self.path, scores), rule);
        let solver = refit_solver(self.family, &choices, &self.fit.variant.form)?;
        let model = self.fit.model(stream, &self.sums, &solver)?;
        let seconds = self.seconds + model.fit_report().seconds;
        Ok((model, chosen, seconds))
    }
}
