//! `sins fit`: fit a sparse model on the first part of a CSV file and save it.

use std::path::PathBuf;

use clap::Args;
use sins_core::numbers::fixed;
use sins_core::stream::{self, TrainRows};
use sins_core::{CoreError, FitOptions, Library, Solver, SparseModel, split};

use super::CliError;
use super::common::{
    DataArgs, FormArgs, ModelArgs, check_paths, print_angle_diagnostics, print_diagnostics,
    say_beside, with_rows_advice,
};
use super::stream::{Progress, warn_without_rows};

/// Fit the sparse static model Y = Ψ(X)·Φ and save it as JSON.
#[derive(Args, Debug)]
#[command(
    after_help = "Example (the paper's configuration, trained on the first 70 % of the rows):
  sins fit --data poses.csv \\
      --inputs x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw \\
      --targets y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw \\
      --train-fraction 0.7 --degree 2 --threshold 0.001 --max-iter 10 --out model.json"
)]
pub struct FitArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Fit on the first ⌊P·m⌋ rows (time order); P in (0, 1].
    #[arg(
        long,
        default_value_t = 1.0,
        allow_hyphen_values = true,
        value_name = "P"
    )]
    train_fraction: f64,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    form: FormArgs,
    /// Where to write the model (JSON; `-` for standard output).
    #[arg(long, value_name = "model.json")]
    out: PathBuf,
}

/// Runs `sins fit`.
pub fn run(args: &FitArgs) -> Result<(), CliError> {
    // Every parameter and path is checked before the data are read.
    split::check_train_fraction(args.train_fraction)?;
    let library = args
        .model
        .library(&args.data.input_names(), &args.data.angle_columns()?)?;
    let solver = args
        .model
        .solver(Some((&args.data.inputs, &args.data.targets)))?;
    let options = args.form.options(false)?;
    check_paths(&args.data.inputs(), &[("--out", Some(&args.out))])?;
    let (model, n, m) = if args.data.streams() {
        streamed(args, library.as_ref(), solver.as_ref(), &options)?
    } else {
        let data = args.data.load()?;
        args.form.check(&options, &data)?;
        let n = split::n_train(args.train_fraction, data.n_rows())?;
        if n == 0 {
            return Err(no_training_rows(args.train_fraction, data.n_rows()));
        }
        let train = data.rows(0..n)?;
        let model = SparseModel::fit_with(&train, library.as_ref(), solver.as_ref(), &options)
            .map_err(with_rows_advice("a larger --train-fraction"))?;
        (model, n, data.n_rows())
    };
    model.save(&args.out)?;
    let show = |text: &str| say_beside([args.out.as_path()], text);
    show(&model.to_string())?;
    let report = model.fit_report();
    print_diagnostics(&report.diagnostics, model.targets());
    print_angle_diagnostics(&report.angle_diagnostics);
    show(&format!(
        "fitted {}{} on {} of {} rows in {} ms: {} terms, nonzeros per target {:?}, {} iterations\n",
        solver.name(),
        if options.residual {
            " (residual form: a correction of the paired inputs)"
        } else {
            ""
        },
        n,
        m,
        fixed(report.seconds * 1e3, 3),
        model.terms().len(),
        report.nonzeros,
        report.iterations
    ))?;
    show(&format!("model written to {}\n", args.out.display()))?;
    Ok(())
}

/// The error for a --train-fraction that leaves no training rows of `m`.
fn no_training_rows(p: f64, m: usize) -> CliError {
    CoreError::invalid(
        "--train-fraction",
        p,
        format!("⌊P·m⌋ = 0 of the {m} rows; use a larger fraction"),
    )
    .into()
}

/// The fit of the first rows of a file read in chunks: the model, its training rows and the
/// file's rows.
fn streamed(
    args: &FitArgs,
    library: &dyn Library,
    solver: &dyn Solver,
    options: &FitOptions,
) -> Result<(SparseModel, usize, usize), CliError> {
    let stream = args.data.open_stream()?;
    args.form.check_stream(options, &stream, &args.data)?;
    let mut progress = Progress::new("training rows", None);
    let fitted = stream::fit(
        &stream,
        TrainRows::Fraction(args.train_fraction),
        library,
        solver,
        options,
        &mut [],
        &mut progress.callback(),
    )
    .map_err(|e| match e {
        CoreError::TooFewRows { n_rows: 0, .. } => CliError::Invalid(format!(
            "--train-fraction {}: ⌊P·m⌋ = 0 rows; use a larger fraction",
            args.train_fraction
        )),
        e => with_rows_advice("a larger --train-fraction")(e),
    })?;
    drop(progress);
    warn_without_rows(&fitted.model);
    let n = fitted.model.fit_report().n_rows;
    Ok((fitted.model, n, fitted.file_rows.unwrap_or(n)))
}
