//! Options shared by the subcommands that read data and fit models, and the helpers every
//! subcommand uses to check its numbers, write its files and print.

use std::collections::BTreeMap;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use sins_core::angles::{AngleColumns, AngleDiagnostic};
use sins_core::io::NamedPath;
use sins_core::{
    CoreError, CustomRegistry, Dataset, Diagnostic, Features, FitOptions, Library, Pairs, Solver,
};
use sins_library::Polynomial;
use sins_solvers::{LassoParams, Normalization, OlsParams, StlsqParams};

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

/// `--decimate N` of `sins detect` and `sins pose`.
#[derive(Args, Debug, Clone)]
pub struct DecimateArg {
    /// Threshold and trace contours on the image shrunk by this factor (1 to 8; 1 is OpenCV's
    /// detector), reading bits and corners at full resolution.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    pub decimate: IntArg,
}

impl DecimateArg {
    /// The factor, checked.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `--decimate` outside 1 to 8.
    pub fn factor(&self) -> Result<usize, CliError> {
        count("--decimate", self.decimate, 1..=8)
    }
}

/// Where the data are and which columns play which part.
#[derive(Args, Debug, Clone)]
pub struct DataArgs {
    /// The data: a CSV file with a header row naming the columns; a NumPy `.npz` archive of
    /// one array per column, named by its key; or a `.npy` matrix whose columns are the
    /// --inputs then the --targets, in order (or the inputs alone, with --targets-data).
    #[arg(long, value_name = "FILE.csv|.npz|.npy")]
    pub data: PathBuf,
    /// With a `.npy` --data of the inputs: a second `.npy` matrix of the targets, one column
    /// per --targets name, in order, row for row with the inputs.
    #[arg(long, value_name = "Y.npy")]
    pub targets_data: Option<PathBuf>,
    /// Input columns (the camera's estimate), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "a,b,…")]
    pub inputs: Vec<String>,
    /// Target columns (the ground truth), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "c,d,…")]
    pub targets: Vec<String>,
    /// Angle columns (degrees) among the inputs and targets, comma-separated, or `none`.
    /// Default: every column with a name part roll, pitch, yaw, rx, ry or rz (parts split at
    /// non-alphanumerics: x_roll, y_rz). Angles are unwrapped about the training rows'
    /// circular mean, predictions wrapped to (−180°, 180°], errors wrapped; pitch columns (by
    /// name: pitch, ry) are checked for gimbal lock.
    #[arg(long, value_delimiter = ',', value_name = "COLS|none")]
    pub angles: Option<Vec<String>>,
    /// Read the data in chunks of rows instead of whole, in memory bounded by the chunk size
    /// (64 Ki rows) whatever the file's size; the results are the same. fit, predict, cv,
    /// path, select and compare stream data files of 256 MiB and more without being told (cv,
    /// path, select and compare make a pass to count the rows, one for the training sums and
    /// one for the validation errors; select one more to refit, compare one more to score its
    /// cross-validated variants' folds). A `.npz` archive streams too, each column's member
    /// read (stored) or decompressed (deflated) a chunk at a time.
    #[arg(long)]
    pub stream: bool,
    /// Read the data whole even from 256 MiB on (memory for every row: several times the
    /// file's size), e.g. so that a fit on an ill-conditioned library can fall back on a QR of
    /// Ψ, which needs the rows.
    #[arg(long, conflicts_with = "stream")]
    pub no_stream: bool,
}

impl DataArgs {
    /// Reads the file, takes the named columns and marks the angle columns.
    ///
    /// # Errors
    /// The data's own errors.
    pub fn load(&self) -> Result<Dataset, CliError> {
        let angles = self.angle_columns()?;
        let data = Dataset::read(
            &self.data,
            self.targets_data.as_deref(),
            &trimmed(&self.inputs),
            &trimmed(&self.targets),
        )
        .map_err(data_error)?;
        data.with_angles(&angles).map_err(data_error)
    }

    /// Whether to read the data in chunks: `--stream`, or data files of
    /// [`sins_core::stream::AUTO_STREAM_BYTES`] and more.
    pub fn streams(&self) -> bool {
        self.stream
            || (!self.no_stream
                && super::stream::is_large(&self.data, self.targets_data.as_deref()))
    }

    /// Opens the file for reading in chunks, its columns checked (as [`DataArgs::load`] checks
    /// them).
    pub fn open_stream(&self) -> Result<sins_core::stream::DataStream, CliError> {
        sins_core::stream::DataStream::open(
            &self.data,
            self.targets_data.as_deref(),
            &trimmed(&self.inputs),
            &trimmed(&self.targets),
            &self.angle_columns()?,
        )
        .map_err(data_error)
    }

    /// The `--angles` declaration: by name when absent.
    ///
    /// # Errors
    /// `none` listed with columns, or an empty column name.
    pub fn angle_columns(&self) -> Result<AngleColumns, CliError> {
        let Some(names) = &self.angles else {
            return Ok(AngleColumns::ByName);
        };
        let names = trimmed(names);
        match names.as_slice() {
            [none] if none == "none" => Ok(AngleColumns::None),
            _ if names.iter().any(|n| n == "none") => Err(CliError::Invalid(
                "--angles none means no angle columns and cannot be listed with columns".into(),
            )),
            _ if names.iter().any(String::is_empty) => Err(CliError::Invalid(
                "--angles has an empty column name; give column names separated by commas, \
                 or none"
                    .into(),
            )),
            _ => Ok(AngleColumns::Named(names)),
        }
    }

    /// The input names as given, trimmed.
    pub fn input_names(&self) -> Vec<String> {
        trimmed(&self.inputs)
    }

    /// The data file as an input that no output may overwrite.
    fn input(&self) -> NamedPath<'_> {
        NamedPath::new("--data", &self.data)
    }

    /// Every data file (--data, and --targets-data when given) as inputs that no output may
    /// overwrite.
    pub fn inputs(&self) -> Vec<NamedPath<'_>> {
        let mut files = vec![self.input()];
        files.extend(
            self.targets_data
                .as_deref()
                .map(|t| NamedPath::new("--targets-data", t)),
        );
        files
    }
}

/// A data file's error in the CLI's words: the options named as flags.
fn data_error(e: CoreError) -> CliError {
    match e {
        CoreError::InvalidParameter {
            name: "targets_file",
            expected,
            ..
        } => CliError::Invalid(format!("--targets-data: {expected}")),
        CoreError::UnknownAngleColumn { column, available } => CliError::Invalid(format!(
            "--angles {column}: not one of the --inputs or --targets ({available})"
        )),
        e => e.into(),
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
    /// Solve every support from the triangular factor R of [Ψ | Y] (accumulated block by block,
    /// TSQR) instead of the Gram matrix, whose condition number is the square of Ψ's: for
    /// ill-conditioned libraries (high degree on offset inputs). Without it the solvers still
    /// switch to R where the Gram's condition estimate says it cannot be trusted.
    #[arg(long)]
    pub stable: bool,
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
            stable: self.stable,
        })
    }

    /// Resolves `options`' pairs against the data's columns (the residual form's and the
    /// baseline's), so a bad pair is reported under the option that made it before any work.
    pub fn check(&self, options: &FitOptions, data: &Dataset) -> Result<(), CliError> {
        self.check_columns(options, data.input_names(), data.target_names())
    }

    /// [`FormArgs::check`] against the data's column names (a streamed file's, before its rows
    /// are read).
    pub fn check_columns(
        &self,
        options: &FitOptions,
        inputs: &[String],
        targets: &[String],
    ) -> Result<(), CliError> {
        options
            .residual_pairing_of(inputs, targets)
            .and_then(|_| options.baseline_pairing_of(inputs, targets))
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

/// The long help of `--library`: the spec grammar (see `sins_library::spec`).
pub const LIBRARY_HELP: &str = "The candidate library as a spec, instead of --degree: \
poly:D (degree D with the constant and cross terms), trig:K (sin(k*x) and cos(k*x), k = 1..K; \
inputs named roll, pitch, yaw, rx, ry or rz are taken in degrees, others in radians), A+B \
(concatenation, each term once), A*B (tensor product; binds tighter than +), (...) to group, \
and LIB@a,b (LIB on the inputs a and b only; binds tightest), \
e.g. poly:2+trig:1@x_roll,x_pitch,x_yaw. --degree D is shorthand for poly:D.";

/// The library and solver configuration; the defaults are the paper's.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Degree of the polynomial library (1–6); 2 gives the paper's 28 terms for 6 inputs.
    /// Shorthand for --library poly:D; give one or the other.
    #[arg(long, default_value_t = 2, allow_hyphen_values = true)]
    pub degree: IntArg,
    /// The candidate library as a spec, instead of --degree (e.g. poly:2+trig:1@x_roll).
    #[arg(long, value_name = "SPEC", conflicts_with = "degree", long_help = LIBRARY_HELP)]
    pub library: Option<String>,
    /// STLSQ threshold λ: coefficients with |φ| < λ are eliminated. One value for every
    /// target, or one per target in the order of --targets (e.g. 0.001,0.001,0.002,…).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.001",
        allow_hyphen_values = true,
        value_name = "λ[,λ…]"
    )]
    pub threshold: Vec<f64>,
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
    #[command(flatten)]
    pub columns: ColumnArgs,
    /// Refit the final support without the penalty: STLSQ's ridge term (PySINDy's `unbias`,
    /// its default; here off, so that --alpha alone keeps the ridge fixed point) or the
    /// LASSO's shrinkage.
    #[arg(long)]
    pub unbias: bool,
}

/// Column scaling and always-kept terms: shared by every fitting command.
#[derive(Args, Debug, Clone)]
pub struct ColumnArgs {
    /// Scale every library column before solving (thresholds and penalties then apply to the
    /// scaled coefficients); coefficients are reported in the data's units either way.
    /// `--normalize` alone (or `=l2`) scales to unit 2-norm, as PySINDy; `--normalize rms` to
    /// unit root mean square, which does not change with the number of rows (λ_rms = λ_l2/√m).
    #[arg(
        long,
        value_enum,
        num_args = 0..=1,
        default_missing_value = "l2",
        value_name = "l2|rms"
    )]
    pub normalize: Option<NormalizeArg>,
    /// Terms never thresholded (STLSQ) or penalised (LASSO), by name, e.g. x_tx,x_ty: the
    /// identity terms of a correction model.
    #[arg(long, value_delimiter = ',', value_name = "term,…")]
    pub keep: Vec<String>,
}

/// How `--normalize` scales the columns.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalizeArg {
    /// Unit 2-norm (PySINDy's `normalize_columns`).
    L2,
    /// Unit root mean square (independent of the number of rows).
    Rms,
}

impl ColumnArgs {
    /// The normalisation chosen.
    pub fn normalization(&self) -> Normalization {
        match self.normalize {
            None => Normalization::None,
            Some(NormalizeArg::L2) => Normalization::L2,
            Some(NormalizeArg::Rms) => Normalization::Rms,
        }
    }

    /// The indices of the `--keep` terms in `library` over the inputs `inputs` (term names do
    /// not depend on which inputs are angles, so any angle declaration builds the same names).
    ///
    /// # Errors
    /// A name that is not a term of the library, with the nearest names.
    pub fn kept(&self, library: &dyn Library, inputs: &[String]) -> Result<Vec<usize>, CliError> {
        if self.keep.is_empty() {
            return Ok(Vec::new());
        }
        let features = Features::from_library(library, inputs.len())?;
        Ok(features.indices_of("keep", &trimmed(&self.keep), &trimmed(inputs))?)
    }
}

/// The names of the data's columns, when a command knows them before reading the data.
pub type Columns<'a> = Option<(&'a [String], &'a [String])>;

impl ModelArgs {
    /// The library of `--library` or `--degree` for the inputs `input_names`, validated.
    pub fn library(
        &self,
        input_names: &[String],
        angles: &AngleColumns,
    ) -> Result<Box<dyn Library>, CliError> {
        library_of(self.library.as_deref(), self.degree, input_names, angles)
    }

    /// The solver, validated; `columns` (the input and target names) checks the number of
    /// `--threshold` values and resolves `--keep` (without them those two are left for the fit
    /// to check, as when a command learns its columns from the data).
    pub fn solver(&self, columns: Columns<'_>) -> Result<Box<dyn Solver>, CliError> {
        let needs_alpha = |what: &str| {
            self.alpha.ok_or_else(|| {
                CliError::Invalid(format!(
                    "--solver {what} needs --alpha (the penalty weight, e.g. --alpha 0.1)"
                ))
            })
        };
        let max_iter = count("--max-iter", self.max_iter, 1..=MAX_ITER_LIMIT)?;
        let normalization = self.columns.normalization();
        let keep = match columns {
            Some((inputs, _)) => self.columns.kept(
                self.library(inputs, &AngleColumns::ByName)?.as_ref(),
                inputs,
            )?,
            None => Vec::new(),
        };
        let no_keep = |what: &str| {
            if self.columns.keep.is_empty() {
                Ok(())
            } else {
                Err(CliError::Invalid(format!(
                    "--keep applies to --solver stlsq and lasso; --solver {what} keeps every term"
                )))
            }
        };
        Ok(match self.solver {
            SolverKind::Stlsq => {
                let params = match (self.threshold.as_slice(), columns) {
                    ([one], _) => StlsqParams::new(*one),
                    (many, Some((_, targets))) if many.len() != targets.len() => {
                        return Err(threshold_count(many.len(), targets.len()));
                    }
                    (many, _) => StlsqParams::new(0.0).per_target_thresholds(many.to_vec()),
                };
                Box::new(
                    params
                        .max_iter(max_iter)
                        .ridge_alpha(self.alpha.unwrap_or(0.0))
                        .normalization(normalization)
                        .keep(keep)
                        .unbias(self.unbias)
                        .check()?,
                )
            }
            SolverKind::Ols => {
                no_keep("ols")?;
                Box::new(OlsParams::new().normalization(normalization).check()?)
            }
            SolverKind::Ridge => {
                no_keep("ridge")?;
                Box::new(
                    OlsParams::ridge(needs_alpha("ridge")?)
                        .normalization(normalization)
                        .check()?,
                )
            }
            SolverKind::Lasso => Box::new(
                LassoParams::new(needs_alpha("lasso")?)
                    .normalization(normalization)
                    .keep(keep)
                    .unbias(self.unbias)
                    .check()?,
            ),
        })
    }
}

/// The error for a `--threshold` list whose length is neither 1 nor the number of targets.
fn threshold_count(given: usize, targets: usize) -> CliError {
    CliError::Invalid(format!(
        "--threshold has {given} values, but there are {targets} targets (--targets): give one \
         value for every target or one per target, in the order of --targets"
    ))
}

/// The library of the `--library` spec when given, else the polynomial of `--degree`, for the
/// inputs `input_names`, validated before any term is built.
///
/// # Errors
/// A spec error pointing at its character, or as [`library_of_degree`]. `trig:K` takes the
/// inputs that `angles` declares in degrees.
pub fn library_of(
    spec: Option<&str>,
    degree: IntArg,
    input_names: &[String],
    angles: &AngleColumns,
) -> Result<Box<dyn Library>, CliError> {
    match spec {
        None => Ok(Box::new(library_of_degree(degree)?)),
        Some(spec) => {
            let config =
                sins_library::spec::parse_with_angles(spec, input_names, &|n| angles.is_angle(n))
                    .map_err(|e| CliError::Invalid(format!("--library: {e}")))?;
            Ok(config.build(&CustomRegistry::new())?)
        }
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
        eprintln!("warning: {}", cli_words(&d.describe(targets)));
    }
}

/// Prints what the angle columns of one fit's data reported, one line each, to stderr.
pub fn print_angle_diagnostics(diagnostics: &[AngleDiagnostic]) {
    print_angle_summary(diagnostics, 1, "");
}

/// Prints what the angle columns of many fits' data reported (the splits of an evaluation)
/// without repeating them: one line per column and kind, the first fit's described, with how
/// many of the `n_fits` fits (`what`) reported it when there are several.
pub fn print_angle_summary<'a>(
    diagnostics: impl IntoIterator<Item = &'a AngleDiagnostic>,
    n_fits: usize,
    what: &str,
) {
    let mut first: BTreeMap<(&str, &str), (usize, &AngleDiagnostic)> = BTreeMap::new();
    for d in diagnostics {
        first.entry((d.column(), d.kind())).or_insert((0, d)).0 += 1;
    }
    for (count, d) in first.values() {
        if n_fits > 1 {
            eprintln!(
                "warning: {} (in {count} of the {n_fits} {what})",
                d.describe()
            );
        } else {
            eprintln!("warning: {}", d.describe());
        }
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
            cli_words(&d.describe(targets))
        );
    }
}

fn kind(d: &Diagnostic) -> &'static str {
    match d {
        Diagnostic::AllTermsEliminated { .. } => "eliminated",
        Diagnostic::IllConditioned { .. } => "ill-conditioned",
        Diagnostic::NotConverged { .. } => "not converged",
        Diagnostic::SolverStatus { .. } => "status",
        Diagnostic::ScaleDependentPenalty { .. } => "scale",
        Diagnostic::WorseThanUncorrected { .. } => "worse than uncorrected",
        _ => "other",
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
        CoreError::TooFewRows { .. } => {
            CliError::Invalid(format!("{} (here: {advice})", cli_words(&e.to_string())))
        }
        e => e.into(),
    }
}

/// A vision error whose parameter (by the library's field name) is one of `flags`' fields,
/// named by that field's option instead; other parameters are named as fields, other errors
/// pass through.
pub fn vision_flags(e: pose_vision::VisionError, flags: &[(&str, &'static str)]) -> CliError {
    match e {
        pose_vision::VisionError::InvalidParameter {
            name,
            value,
            expected,
        } => match flags.iter().find(|(field, _)| *field == name) {
            Some((_, option)) => CoreError::invalid(option, value, expected).into(),
            None => CliError::Invalid(format!("{name} = {value}: {expected}")),
        },
        e => e.into(),
    }
}

/// The flag of each parameter the library crates name in their messages (in backticks, by
/// field name: `` `n_points` ``), where it is not simply `--` and the name with dashes.
const FLAG_OF_FIELD: &[(&str, &str)] = &[("ridge_alpha", "--alpha")];

/// The parameters that are flags of this CLI (by field name).
const FIELDS_WITH_FLAGS: &[&str] = &[
    "alpha",
    "degree",
    "folds",
    "gap",
    "grid",
    "inputs",
    "keep",
    "l1_ratio",
    "max_iter",
    "n_points",
    "normalize",
    "ridge_alpha",
    "targets",
    "threshold",
    "train_fraction",
    "train_fractions",
    "unbias",
];

/// A library message in the CLI's words: every backticked parameter (`` `n_points` ``) becomes
/// its flag (`--n-points`); backticked flags lose their backticks; anything else in backticks
/// is left as it is.
pub fn cli_words(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find('`') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find('`') else {
            out.push_str(&rest[open..]);
            return out;
        };
        let word = &after[..close];
        if word.starts_with("--") {
            out.push_str(word);
        } else if FIELDS_WITH_FLAGS.contains(&word) {
            match FLAG_OF_FIELD.iter().find(|(f, _)| *f == word) {
                Some((_, flag)) => out.push_str(flag),
                None => {
                    out.push_str("--");
                    out.push_str(&word.replace('_', "-"));
                }
            }
        } else {
            out.push('`');
            out.push_str(word);
            out.push('`');
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::cli_words;

    #[test]
    fn library_words_become_flags() {
        assert_eq!(
            cli_words("invalid parameter `n_points` = 0; lower `threshold`"),
            "invalid parameter --n-points = 0; lower --threshold"
        );
        assert_eq!(
            cli_words("`ridge_alpha` and `--folds`"),
            "--alpha and --folds"
        );
        assert_eq!(cli_words("status `AlmostSolved`"), "status `AlmostSolved`");
        assert_eq!(cli_words("an odd ` backtick"), "an odd ` backtick");
    }
}
