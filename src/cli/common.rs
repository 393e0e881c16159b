//! Options shared by the subcommands that read data and fit models.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use sins_core::{Dataset, Solver, Table};
use sins_library::Polynomial;
use sins_solvers::{LassoParams, OlsParams, StlsqParams};

use super::CliError;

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
}

fn trimmed(names: &[String]) -> Vec<String> {
    names.iter().map(|s| s.trim().to_owned()).collect()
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

/// The library and solver configuration; the defaults are the paper's.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Degree of the polynomial library (1–6); 2 gives the paper's 28 terms for 6 inputs.
    #[arg(long, default_value_t = 2)]
    pub degree: u32,
    /// STLSQ threshold λ: coefficients with |φ| < λ are eliminated.
    #[arg(long, default_value_t = 0.001, allow_negative_numbers = true)]
    pub threshold: f64,
    /// STLSQ iteration limit.
    #[arg(long, default_value_t = 10)]
    pub max_iter: usize,
    /// The solver.
    #[arg(long, value_enum, default_value_t = SolverKind::Stlsq)]
    pub solver: SolverKind,
    /// Regularisation weight: the L1 penalty for --solver lasso, the ridge penalty for
    /// --solver ridge, an optional ridge term for stlsq (default 0).
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: Option<f64>,
    /// Scale every library column to unit 2-norm before solving (thresholds then apply to the
    /// scaled coefficients); coefficients are reported in the data's units either way.
    #[arg(long)]
    pub normalize: bool,
}

impl ModelArgs {
    /// The polynomial library, validated.
    pub fn library(&self) -> Result<Polynomial, CliError> {
        Ok(Polynomial::new(self.degree)?)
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
        Ok(match self.solver {
            SolverKind::Stlsq => Box::new(
                StlsqParams::new(self.threshold)
                    .max_iter(self.max_iter)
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

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    Ok(sins_core::io::write_atomic(path, text.as_bytes())?)
}

/// Pretty JSON of any serialisable value, for output files.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Invalid(format!("cannot serialise the output: {e}")))
}

/// Prints the solver's diagnostics, one line each, to stderr.
pub fn print_diagnostics(diagnostics: &[sins_core::Diagnostic], targets: &[String]) {
    for d in diagnostics {
        eprintln!("warning: {}", d.describe(targets));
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
