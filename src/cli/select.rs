//! `sins select`: choose the sparsity level by rolling-origin cross-validation, refit on all
//! rows and save the model.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use sins_solvers::select::{Choice, CvPath, Rule, cross_validate, refit, select};

use super::CliError;
use super::common::{DataArgs, print_diagnostics, say, write_text};
use super::path::SweepArgs;

/// The selection rule.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum RuleArg {
    /// Least mean validation MAE.
    Min,
    /// Sparsest level within one standard error of the least mean MAE.
    #[value(name = "1se")]
    OneSe,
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
level; the model is then refitted on ALL rows at the chosen levels.")]
pub struct SelectArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// Number of rolling-origin folds (≥ 2).
    #[arg(long, default_value_t = 5)]
    folds: usize,
    /// Rows left out between each fold's training rows and its validation block.
    #[arg(long, default_value_t = 0)]
    gap: usize,
    /// How the level is chosen.
    #[arg(long, value_enum, default_value_t = RuleArg::Min)]
    rule: RuleArg,
    /// Where to write the model (JSON).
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
    if args.folds < 2 {
        return Err(
            sins_core::CoreError::invalid("--folds", args.folds, "must be at least 2").into(),
        );
    }
    let library = args.sweep.library()?;
    let (family, grid) = args.sweep.family_and_grid()?;
    let rule = match args.rule {
        RuleArg::Min => Rule::Min,
        RuleArg::OneSe => Rule::OneStandardError,
    };
    let data = args.data.load()?;
    let cv = cross_validate(&data, &library, &family, &grid, args.folds, args.gap)?;
    let choices = select(&cv, rule);
    let model = refit(&data, &library, &family, &choices)?;
    // Both outputs are encoded before either is written, so a failure leaves neither.
    let cv_json = match &args.json {
        Some(_) => Some(
            serde_json::to_string_pretty(&serde_json::json!({ "cv": cv, "choices": choices }))
                .map_err(|e| CliError::Invalid(format!("cannot encode the selection: {e}")))?,
        ),
        None => None,
    };
    say(&describe(&cv, &choices))?;
    model.save(&args.out)?;
    if let (Some(path), Some(text)) = (&args.json, cv_json) {
        write_text(path, &text)?;
        say(&format!(
            "cross-validation results written to {}\n",
            path.display()
        ))?;
    }
    say(&model.to_string())?;
    print_diagnostics(&model.fit_report().diagnostics, model.targets());
    say(&format!(
        "refitted on all {} rows; model written to {}\n",
        data.n_rows(),
        args.out.display()
    ))?;
    Ok(())
}

/// The choice per target, with its error, spread and the size of the Pareto front.
fn describe(cv: &CvPath, choices: &[Choice]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} over {} grid points, {} rolling-origin folds:",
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
            "  {}: {} = {:.4e}  mean MAE {:.5} ± {:.5} (SE), {:.1} nonzeros; Pareto front nonzeros [{}]",
            c.target,
            cv.parameter,
            c.value,
            c.mean_mae,
            c.standard_error,
            c.mean_nonzeros,
            front.join(", ")
        );
    }
    out
}
