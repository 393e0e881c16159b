//! `sins select`: choose the sparsity level by rolling-origin cross-validation, refit on all
//! rows and save the model.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use sins_core::numbers::fixed;
use sins_core::stream::TrainRows;
use sins_solvers::select::{
    Choice, CvPath, Rule, cross_validate_with, refit_solver, refit_with, select,
};

use super::CliError;
use super::common::{
    DataArgs, FormArgs, IntArg, Outputs, check_paths, count, print_angle_diagnostics,
    print_diagnostic_summary, print_diagnostics, removes_every_term, say_beside, to_json,
    with_rows_advice,
};
use super::path::{NO_BASELINE, SweepArgs};
use super::stream::{Passes, Progress, warn_without_rows};

/// The selection rule.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum RuleArg {
    /// Least mean validation MAE.
    Min,
    /// Sparsest level within one standard error of the least mean MAE.
    #[value(name = "1se")]
    OneSe,
}

impl From<RuleArg> for Rule {
    fn from(rule: RuleArg) -> Self {
        match rule {
            RuleArg::Min => Rule::Min,
            RuleArg::OneSe => Rule::OneStandardError,
        }
    }
}

/// How a level is cross-validated: the folds and the rule (shared by `select` and `compare`).
#[derive(Args, Debug)]
pub struct FoldArgs {
    /// Number of rolling-origin folds (2 to 1000).
    #[arg(long, default_value_t = 5, allow_hyphen_values = true)]
    folds: IntArg,
    /// Rows left out between each fold's training rows and its validation block.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    gap: IntArg,
    /// How the level is chosen.
    #[arg(long, value_enum, default_value_t = RuleArg::Min)]
    rule: RuleArg,
}

impl FoldArgs {
    /// (folds, gap, rule), checked against their ranges.
    pub fn checked(&self) -> Result<(usize, usize, Rule), CliError> {
        Ok((
            count("--folds", self.folds, 2..=MAX_FOLDS)?,
            count("--gap", self.gap, 0..=u64::MAX)?,
            self.rule.into(),
        ))
    }
}

/// Choose λ or α per target by time-ordered cross-validation and save the refitted model.
#[derive(Args, Debug)]
#[command(after_help = "Example:
  sins select --data poses.csv --inputs x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw \\
      --targets y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw --solver lasso --folds 5 --gap 100 \\
      --rule 1se --out model.json

Folds are rolling-origin (expanding window, scikit-learn's TimeSeriesSplit): the last
folds·⌊m/(folds+1)⌋ rows form the validation blocks; each fold trains on all earlier rows
except the --gap rows just before its block. Never shuffled. Each target chooses its own
level; the model is then refitted on ALL rows at the chosen levels.

Every fold also scores the uncorrected estimate (each target's paired input, by position or
--pairs). With --residual it competes as the sparsest level: a target keeps it (a correction
with no terms) unless a level beats it by the rule's margin. Without --residual a chosen level
that cross-validates worse than it is reported on stderr and in the JSON
(choices[].worse_than_uncorrected, choices[].uncorrected_mae).")]
pub struct SelectArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    #[command(flatten)]
    form: FormArgs,
    #[command(flatten)]
    folds: FoldArgs,
    /// Where to write the model (JSON; `-` for standard output).
    #[arg(long, value_name = "model.json")]
    out: PathBuf,
    /// Also write the cross-validation results (grid, per-fold errors, choices) as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// Runs `sins select`.
///
/// # Errors
/// Invalid parameters (named, before the data are read), unreadable data, folds too small for
/// the library, or an output file that cannot be written; nothing is written on failure.
pub fn run(args: &SelectArgs) -> Result<(), CliError> {
    let (folds, gap, rule) = args.folds.checked()?;
    let library = args
        .sweep
        .library(&args.data.input_names(), &args.data.angle_columns()?)?;
    let (family, grid) = args.sweep.family_and_grid(&args.data.inputs)?;
    let options = args.form.options(true)?;
    check_paths(
        &args.data.inputs(),
        &[("--out", Some(&args.out)), ("--json", args.json.as_deref())],
    )?;
    let advice = with_rows_advice("fewer --folds or a smaller --gap");
    let (cv, choices, model, n_rows) = if args.data.streams() {
        let stream = args.data.open_stream()?;
        args.form.check_stream(&options, &stream, &args.data)?;
        let mut passes = Passes::default();
        let cv = sins_solvers::stream::cross_validate(
            &stream,
            library.as_ref(),
            &family,
            &grid,
            folds,
            gap,
            &options,
            &mut passes.callback(),
        )
        .map_err(&advice)?;
        drop(passes);
        let choices = select(&cv, rule);
        let solver = refit_solver(&family, &choices, &options)?;
        let mut progress = Progress::new("rows to refit", None);
        let fitted = sins_core::stream::fit(
            &stream,
            TrainRows::Fraction(1.0),
            library.as_ref(),
            &solver,
            &options,
            &mut [],
            &mut progress.callback(),
        )
        .map_err(&advice)?;
        drop(progress);
        warn_without_rows(&fitted.model);
        let n_rows = fitted.model.fit_report().n_rows;
        (cv, choices, fitted.model, n_rows)
    } else {
        let data = args.data.load()?;
        args.form.check(&options, &data)?;
        let cv = cross_validate_with(
            &data,
            library.as_ref(),
            &family,
            &grid,
            folds,
            gap,
            &options,
        )
        .map_err(&advice)?;
        let choices = select(&cv, rule);
        let model =
            refit_with(&data, library.as_ref(), &family, &choices, &options).map_err(&advice)?;
        (cv, choices, model, data.n_rows())
    };
    // Both outputs are encoded, then written together: a failure leaves neither.
    let mut files = Outputs::default();
    files.add(&args.out, model.to_json()?);
    if let Some(path) = &args.json {
        files.add(
            path,
            to_json(&serde_json::json!({ "cv": cv, "choices": choices }))?,
        );
    }
    files.write()?;
    let show = |text: &str| say_beside([args.out.as_path()], text);
    show(&describe(&cv, &choices))?;
    if cv.uncorrected_mae.is_none() {
        eprintln!("{NO_BASELINE}");
    }
    print_diagnostic_summary(
        &cv.diagnostics,
        cv.folds.len() * cv.grid.len(),
        "cross-validation fits",
        &cv.targets,
        true,
    );
    let worse: Vec<_> = choices
        .iter()
        .enumerate()
        .filter_map(|(t, c)| c.diagnostic(t, cv.residual))
        .collect();
    print_diagnostics(&worse, &cv.targets);
    if let Some(path) = &args.json {
        show(&format!(
            "cross-validation results written to {}\n",
            path.display()
        ))?;
    }
    show(&model.to_string())?;
    // The level was chosen: a target without terms is that choice (the table says so).
    let refit: Vec<_> = model
        .fit_report()
        .diagnostics
        .iter()
        .filter(|d| !removes_every_term(d))
        .cloned()
        .collect();
    print_diagnostics(&refit, model.targets());
    print_angle_diagnostics(&model.fit_report().angle_diagnostics);
    show(&format!(
        "refitted on all {} rows; model written to {}\n",
        n_rows,
        args.out.display()
    ))?;
    Ok(())
}

/// The most folds `select` runs: each is a path over the whole grid, and more than a few dozen
/// folds only shrink the validation blocks.
const MAX_FOLDS: u64 = 1000;

/// The choice per target, with its error, spread and the size of the Pareto front.
fn describe(cv: &CvPath, choices: &[Choice]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}{} over {} grid points, {} rolling-origin folds:",
        if cv.residual { "residual " } else { "" },
        cv.solver,
        cv.grid.len(),
        cv.folds.len()
    );
    for (t, c) in choices.iter().enumerate() {
        let front: Vec<String> = c
            .pareto
            .iter()
            .map(|&i| format!("{:.1}", cv.mean_nonzeros(i, t)))
            .collect();
        let _ = writeln!(
            out,
            "  {}: {} = {:.4e}  mean MAE {} ± {} (SE), {:.1} nonzeros; Pareto front nonzeros [{}]",
            c.target,
            cv.parameter,
            c.value,
            fixed(c.mean_mae, 5),
            fixed(c.standard_error, 5),
            c.mean_nonzeros,
            front.join(", ")
        );
        if let Some(u) = c.uncorrected_mae {
            let verdict = if c.keeps_uncorrected {
                "no level beats it: the model keeps the uncorrected estimate (no correction terms)"
            } else if c.worse_than_uncorrected {
                "the chosen level is WORSE"
            } else {
                "the chosen level is better"
            };
            let _ = writeln!(out, "    uncorrected mean MAE {}; {verdict}", fixed(u, 5));
        }
    }
    out
}
