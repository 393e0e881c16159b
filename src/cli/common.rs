//! Options shared by the subcommands that read data and fit models, and the helpers every
//! subcommand uses to check its numbers, write its files and print.

use std::collections::BTreeMap;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use sins_core::io::NamedPath;
use sins_core::{CoreError, Dataset, Diagnostic, FitOptions, Pairs, Solver, Table};
use sins_library::Polynomial;
use sins_solvers::{LassoParams, OlsParams, StlsqParams};

use super::CliError;

/// An integer as typed on the command line. Wide and signed, so that `-5` or
/// `18446744073709551616` reach [`count`] and get a message naming the option and its range,
/// instead of clap's "unexpected argument" or an allocation that aborts.
pub type IntArg = i128;

/// Checks an integer option against its stated range and converts it.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `option` and the range.
pub fn count(
    option: &'static str,
    value: IntArg,
    range: RangeInclusive<u64>,
) -> Result<usize, CliError> {
    let fits = u64::try_from(value).is_ok_and(|v| range.contains(&v));
    match usize::try_from(value) {
        Ok(v) if fits => Ok(v),
        _ => Err(CoreError::invalid(
            option,
            value,
            format!(
                "must be an integer from {} to {}",
                range.start(),
                range.end()
            ),
        )
        .into()),
    }
}

/// Where the data are and which columns play which part.
#[derive(Args, Debug, Clone)]
pub struct DataArgs {
    /// CSV file with a header row naming the columns.
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Input columns (the camera's estimate), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "a,b,…")]
    pub inputs: Vec<String>,
    /// Target columns (the ground truth), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "c,d,…")]
    pub targets: Vec<String>,
}

impl DataArgs {
    /// Reads the file and takes the named columns.
    pub fn load(&self) -> Result<Dataset, CliError> {
        let table = Table::read(&self.data)?;
        Ok(Dataset::from_table(
            &table,
            &trimmed(&self.inputs),
            &trimmed(&self.targets),
        )?)
    }

    /// The data file as an input that no output may overwrite.
    pub fn input(&self) -> NamedPath<'_> {
        NamedPath::new("--data", &self.data)
    }
}

fn trimmed(names: &[String]) -> Vec<String> {
    names.iter().map(|s| s.trim().to_owned()).collect()
}

/// The model's form: direct, or a correction of the inputs that estimate the targets.
#[derive(Args, Debug, Clone, Default)]
pub struct FormArgs {
    /// Fit the correction E = Y − X_paired of each target's paired input (the residual form):
    /// thresholds and penalties then shrink toward no correction, and predictions add the
    /// paired input back.
    #[arg(long)]
    pub residual: bool,
    /// Pair targets with inputs by name, e.g. `y_tx=x_tx,y_ty=x_ty` (one pair per target);
    /// without it target t pairs with input t. The pairs serve --residual and the uncorrected
    /// baseline.
    #[arg(long, value_delimiter = ',', value_name = "target=input,…")]
    pub pairs: Option<Vec<String>>,
}

impl FormArgs {
    /// The fit options, the `--pairs` syntax checked before any data are read; `baseline` says
    /// whether the command reports an uncorrected baseline (else `--pairs` only serves
    /// `--residual`).
    pub fn options(&self, baseline: bool) -> Result<FitOptions, CliError> {
        let pairs = match &self.pairs {
            None => Pairs::ByPosition,
            Some(_) if !(self.residual || baseline) => {
                return Err(CliError::Invalid(
                    "--pairs pairs targets with inputs for --residual; give --residual too, or \
                     leave --pairs out"
                        .into(),
                ));
            }
            Some(list) => Pairs::Given(
                list.iter()
                    .map(|pair| match pair.split_once('=') {
                        Some((t, i)) if !t.trim().is_empty() && !i.trim().is_empty() => {
                            Ok((t.trim().to_owned(), i.trim().to_owned()))
                        }
                        _ => Err(CliError::Invalid(format!(
                            "--pairs: \"{pair}\" is not target=input (e.g. --pairs \
                             y_tx=x_tx,y_ty=x_ty)"
                        ))),
                    })
                    .collect::<Result<_, _>>()?,
            ),
        };
        Ok(FitOptions {
            residual: self.residual,
            pairs,
        })
    }

    /// Resolves `options`' pairs against the data's columns (the residual form's and the
    /// baseline's), so a bad pair is reported under the option that made it before any work.
    pub fn check(&self, options: &FitOptions, data: &Dataset) -> Result<(), CliError> {
        options
            .residual_pairing(data)
            .and_then(|_| options.baseline_pairing(data))
            .map(|_| ())
            .map_err(|e| match e {
                CoreError::BadPairs { problem } if self.pairs.is_some() => {
                    CliError::Invalid(format!("--pairs: {problem}"))
                }
                CoreError::BadPairs { problem } => {
                    CliError::Invalid(format!("--residual: {problem} with --pairs"))
                }
                e => e.into(),
            })
    }
}

/// Which solver fits the model.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverKind {
    /// Sequentially thresholded least squares (the paper's).
    Stlsq,
    /// Ordinary least squares on all terms.
    Ols,
    /// Ridge regression (least squares with an ‖φ‖² penalty of weight --alpha).
    Ridge,
    /// LASSO, (1/2m)‖y − Ψφ‖² + α Σ|φ_j| with the constant unpenalised (weight --alpha).
    Lasso,
}

/// Largest STLSQ pass or coordinate-descent sweep limit: far beyond what converges (STLSQ
/// settles in a handful of passes), small enough that a typo cannot keep a fit running for
/// hours.
pub const MAX_ITER_LIMIT: u64 = 10_000_000;

/// The library and solver configuration; the defaults are the paper's.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Degree of the polynomial library (1–6); 2 gives the paper's 28 terms for 6 inputs.
    #[arg(long, default_value_t = 2, allow_hyphen_values = true)]
    pub degree: IntArg,
    /// STLSQ threshold λ: coefficients with |φ| < λ are eliminated.
    #[arg(long, default_value_t = 0.001, allow_hyphen_values = true)]
    pub threshold: f64,
    /// STLSQ iteration limit: thresholding passes (1 to 10 000 000).
    #[arg(long, default_value_t = 10, allow_hyphen_values = true)]
    pub max_iter: IntArg,
    /// The solver.
    #[arg(long, value_enum, default_value_t = SolverKind::Stlsq)]
    pub solver: SolverKind,
    /// Regularisation weight: the L1 penalty for --solver lasso, the ridge penalty for
    /// --solver ridge, an optional ridge term for stlsq (default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Scale every library column to unit 2-norm before solving (thresholds then apply to the
    /// scaled coefficients); coefficients are reported in the data's units either way.
    #[arg(long)]
    pub normalize: bool,
}

impl ModelArgs {
    /// The polynomial library, validated.
    pub fn library(&self) -> Result<Polynomial, CliError> {
        library_of_degree(self.degree)
    }

    /// The solver, validated before any data are read.
    pub fn solver(&self) -> Result<Box<dyn Solver>, CliError> {
        let needs_alpha = |what: &str| {
            self.alpha.ok_or_else(|| {
                CliError::Invalid(format!(
                    "--solver {what} needs --alpha (the penalty weight, e.g. --alpha 0.1)"
                ))
            })
        };
        let max_iter = count("--max-iter", self.max_iter, 1..=MAX_ITER_LIMIT)?;
        Ok(match self.solver {
            SolverKind::Stlsq => Box::new(
                StlsqParams::new(self.threshold)
                    .max_iter(max_iter)
                    .ridge_alpha(self.alpha.unwrap_or(0.0))
                    .normalize(self.normalize)
                    .check()?,
            ),
            SolverKind::Ols => Box::new(OlsParams::new().normalize(self.normalize).check()?),
            SolverKind::Ridge => Box::new(
                OlsParams::ridge(needs_alpha("ridge")?)
                    .normalize(self.normalize)
                    .check()?,
            ),
            SolverKind::Lasso => Box::new(
                LassoParams::new(needs_alpha("lasso")?)
                    .normalize(self.normalize)
                    .check()?,
            ),
        })
    }
}

/// The polynomial library of the `--degree` given, validated.
pub fn library_of_degree(degree: IntArg) -> Result<Polynomial, CliError> {
    let max = u64::from(sins_library::MAX_DEGREE);
    let degree = count("--degree", degree, 1..=max)?;
    // `count` bounded it by MAX_DEGREE, a u32.
    Ok(Polynomial::new(degree as u32)?)
}

/// The files a command writes, gathered so that nothing is written until everything is ready
/// and all of them are made visible together (see [`sins_core::io::write_outputs`]).
#[derive(Debug, Default)]
pub struct Outputs {
    files: Vec<(PathBuf, Vec<u8>)>,
}

impl Outputs {
    /// Adds a file to write.
    pub fn add(&mut self, path: &Path, bytes: impl Into<Vec<u8>>) {
        self.files.push((path.to_path_buf(), bytes.into()));
    }

    /// Writes every file: all are written and synced first, then renamed into place.
    ///
    /// # Errors
    /// The first file that cannot be written; then none is changed.
    pub fn write(self) -> Result<(), CliError> {
        let refs: Vec<(&Path, &[u8])> = self
            .files
            .iter()
            .map(|(p, b)| (p.as_path(), b.as_slice()))
            .collect();
        Ok(sins_core::io::write_outputs(&refs)?)
    }
}

/// Refuses outputs that coincide with each other or with an input, before any work (see
/// [`sins_core::io::check_distinct_paths`]). `outputs` pairs each option with its path, when
/// the option was given.
///
/// # Errors
/// [`CliError::Core`] naming both options.
pub fn check_paths(
    inputs: &[NamedPath<'_>],
    outputs: &[(&'static str, Option<&Path>)],
) -> Result<(), CliError> {
    let outputs: Vec<NamedPath<'_>> = outputs
        .iter()
        .filter_map(|&(option, path)| path.map(|p| NamedPath::new(option, p)))
        .collect();
    Ok(sins_core::io::check_distinct_paths(inputs, &outputs)?)
}

/// Pretty JSON of any serialisable value, for output files.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Invalid(format!("cannot serialise the output: {e}")))
}

/// Prints the diagnostics of one fit, one line each, to stderr.
pub fn print_diagnostics(diagnostics: &[Diagnostic], targets: &[String]) {
    for d in diagnostics {
        eprintln!("warning: {}", d.describe(targets));
    }
}

/// Prints the diagnostics of many fits of one kind (the points of a path, the folds of a
/// cross-validation, the splits of an evaluation) without repeating them: one line per target
/// and kind, the worst case described, with how many of the `n_fits` fits reported it.
///
/// A sweep (`sweep = true`) starts where every term is eliminated on purpose, and its table
/// shows the nonzeros: eliminated targets are not worth a warning there.
pub fn print_diagnostic_summary<'a>(
    diagnostics: impl IntoIterator<Item = &'a Diagnostic>,
    n_fits: usize,
    what: &str,
    targets: &[String],
    sweep: bool,
) {
    let mut worst: BTreeMap<(usize, &'static str), (usize, &Diagnostic)> = BTreeMap::new();
    let shown = diagnostics
        .into_iter()
        .filter(|d| !(sweep && matches!(d, Diagnostic::AllTermsEliminated { .. })));
    for d in shown {
        let entry = worst.entry((d.target(), kind(d))).or_insert((0, d));
        entry.0 += 1;
        if severity(d) > severity(entry.1) {
            entry.1 = d;
        }
    }
    for (count, d) in worst.values() {
        eprintln!(
            "warning: {} (in {count} of the {n_fits} {what})",
            d.describe(targets)
        );
    }
}

fn kind(d: &Diagnostic) -> &'static str {
    match d {
        Diagnostic::AllTermsEliminated { .. } => "eliminated",
        Diagnostic::IllConditioned { .. } => "ill-conditioned",
        Diagnostic::NotConverged { .. } => "not converged",
        Diagnostic::SolverStatus { .. } => "status",
        Diagnostic::WorseThanUncorrected { .. } => "worse than uncorrected",
    }
}

/// Which of two diagnostics of one kind to show: the worse conditioned one.
fn severity(d: &Diagnostic) -> f64 {
    match d {
        Diagnostic::IllConditioned {
            reciprocal_condition,
            ..
        } => -reciprocal_condition,
        Diagnostic::WorseThanUncorrected {
            mae,
            uncorrected_mae,
            ..
        } => mae / uncorrected_mae,
        _ => 0.0,
    }
}

/// Writes to stdout; a closed pipe (`sins … | head`) ends the output quietly instead of
/// panicking as `print!` would. Every subcommand prints through it.
pub fn say(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Invalid(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

/// Prints a summary of a command whose main output goes to `out`: to stdout, or to stderr when
/// that output is itself standard output (`--out -`, `/dev/stdout`), so the data stay clean for
/// the next program in the pipe.
pub fn say_beside(out: &Path, text: &str) -> Result<(), CliError> {
    if sins_core::io::is_stdout(out) {
        eprint!("{text}");
        Ok(())
    } else {
        say(text)
    }
}

/// Maps a fit's errors into the CLI's, adding to "fewer rows than terms" the command's own way
/// of getting more training rows (`"a larger --train-fraction"`, `"fewer --folds"`): the core's
/// message cannot know which options the command has.
pub fn with_rows_advice(advice: &'static str) -> impl Fn(CoreError) -> CliError {
    move |e| match e {
        CoreError::TooFewRows { .. } => CliError::Invalid(format!("{e} (here: {advice})")),
        e => e.into(),
    }
}
