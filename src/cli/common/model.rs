//! The model's options: its form (direct or residual), the library and the solver.

use clap::{Args, ValueEnum};
use sins_core::angles::AngleColumns;
use sins_core::{CoreError, CustomRegistry, Dataset, Features, FitOptions, Library, Pairs, Solver};
use sins_library::Polynomial;
use sins_solvers::{LassoParams, Normalization, OlsParams, StlsqParams};

use super::data::trimmed;
use super::{CliError, IntArg, count};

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
            Some(list) => parse_pairs(list)?,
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
        let angles = data.angle_columns();
        self.check_columns(options, data.input_names(), data.target_names(), &angles)
    }

    /// [`FormArgs::check_columns`] on the columns of a streamed file (before its rows are
    /// read), its angle columns as `data` declares them.
    pub fn check_stream(
        &self,
        options: &FitOptions,
        stream: &sins_core::stream::DataStream,
        data: &super::DataArgs,
    ) -> Result<(), CliError> {
        self.check_columns(
            options,
            stream.input_names(),
            stream.target_names(),
            &data.angle_columns()?,
        )
    }

    /// [`FormArgs::check`] against the data's column names (a streamed file's, before its rows
    /// are read).
    pub fn check_columns(
        &self,
        options: &FitOptions,
        inputs: &[String],
        targets: &[String],
        angles: &AngleColumns,
    ) -> Result<(), CliError> {
        if self.pairs.is_none()
            && let Ok(Some(pairing)) = options.baseline_pairing_of(inputs, targets)
        {
            warn_of_unlike_pairs(inputs, targets, pairing.inputs(), "give --pairs");
        }
        let residual = options.residual_pairing_of(inputs, targets);
        // The residual form adds its correction to the paired input: an angle and a length
        // (or the reverse) are not one quantity.
        if let Ok(Some(pairing)) = &residual {
            for (t, &i) in pairing.inputs().iter().enumerate() {
                let (target, input) = (&targets[t], &inputs[i]);
                if angles.is_angle(target) != angles.is_angle(input) {
                    let kind = |name: &String| {
                        if angles.is_angle(name) {
                            "an angle"
                        } else {
                            "not an angle"
                        }
                    };
                    eprintln!(
                        "warning: the residual form pairs the target {target} ({}) with the \
                         input {input} ({}): its correction is added to that input, so the two \
                         should be the same quantity",
                        kind(target),
                        kind(input)
                    );
                }
            }
        }
        residual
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

/// The pairs of `--pairs target=input,…` (syntax only: the columns are checked against the
/// data later).
///
/// # Errors
/// A pair that is not `target=input` with both names non-empty.
pub fn parse_pairs(list: &[String]) -> Result<Pairs, CliError> {
    list.iter()
        .map(|pair| match pair.split_once('=') {
            Some((t, i)) if !t.trim().is_empty() && !i.trim().is_empty() => {
                Ok((t.trim().to_owned(), i.trim().to_owned()))
            }
            _ => Err(CliError::Invalid(format!(
                "--pairs: \"{pair}\" is not target=input (e.g. --pairs y_tx=x_tx,y_ty=x_ty)"
            ))),
        })
        .collect::<Result<_, _>>()
        .map(Pairs::Given)
}

/// Warns of targets paired by position (`input_of[t]` for target t) with an input whose name
/// marks another pose value (`y_yaw` with `x_tx`): the uncorrected baseline, and the residual
/// form's corrections, would then compare or add unlike quantities. `remedy` says how to pair
/// them otherwise (`give --pairs`).
pub fn warn_of_unlike_pairs(
    inputs: &[String],
    targets: &[String],
    input_of: &[usize],
    remedy: &str,
) {
    use sins_core::angles::{POSE_VALUES, pose_component};
    for (target, &i) in targets.iter().zip(input_of) {
        let input = &inputs[i];
        if let (Some(a), Some(b)) = (pose_component(target), pose_component(input))
            && a != b
        {
            eprintln!(
                "warning: the target {target} is paired by position with the input {input}, but \
                 their names mark different pose values ({} and {}): its uncorrected baseline \
                 (and a residual correction) would mix them; list --inputs in the targets' \
                 order, or {remedy}",
                POSE_VALUES[a], POSE_VALUES[b]
            );
        }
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
const LIBRARY_HELP: &str = "The candidate library as a spec, instead of --degree: \
poly:D (degree D with the constant and cross terms), trig:K (sin(k*x) and cos(k*x), k = 1..K; \
inputs named roll, pitch, yaw, rx, ry or rz are taken in degrees, others in radians), A+B \
(concatenation, each term once), A*B (tensor product; binds tighter than +), (...) to group, \
and LIB@a,b (LIB on the inputs a and b only; binds tightest), \
e.g. poly:2+trig:1@x_roll,x_pitch,x_yaw. --degree D is shorthand for poly:D.";

/// The library and solver configuration; the defaults are the paper's.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    #[command(flatten)]
    pub library: LibraryArgs,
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
        self.library.build(input_names, angles)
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

/// `--degree` or `--library`: the candidate library, shared by the commands that fit.
#[derive(Args, Debug, Clone)]
pub struct LibraryArgs {
    /// Degree of the polynomial library (1–6); 2 gives the paper's 28 terms for 6 inputs.
    /// Shorthand for --library poly:D; give one or the other.
    #[arg(long, default_value_t = 2, allow_hyphen_values = true)]
    pub degree: IntArg,
    /// The candidate library as a spec, instead of --degree (e.g. poly:2+trig:1@x_roll).
    #[arg(long, value_name = "SPEC", conflicts_with = "degree", long_help = LIBRARY_HELP)]
    pub library: Option<String>,
}

impl LibraryArgs {
    /// The library of the `--library` spec when given, else the polynomial of `--degree`, for
    /// the inputs `input_names`, validated before any term is built.
    ///
    /// # Errors
    /// A spec error pointing at its character, or as [`library_of_degree`]. `trig:K` takes the
    /// inputs that `angles` declares in degrees.
    pub fn build(
        &self,
        input_names: &[String],
        angles: &AngleColumns,
    ) -> Result<Box<dyn Library>, CliError> {
        match self.library.as_deref() {
            None => Ok(Box::new(library_of_degree(self.degree)?)),
            Some(spec) => {
                let config = sins_library::spec::parse_with_angles(spec, input_names, &|n| {
                    angles.is_angle(n)
                })
                .map_err(|e| CliError::Invalid(format!("--library: {e}")))?;
                Ok(config.build(&CustomRegistry::new())?)
            }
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
