//! `sins path`: sweep STLSQ's threshold λ or the LASSO's α over a grid and score every point on
//! a time-ordered holdout.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use sins_library::Polynomial;
use sins_solvers::path::{Grid, PathFamily, PathReport, holdout_path};
use sins_solvers::{LassoMethod, LassoParams, StlsqParams};

use super::CliError;
use super::common::{DataArgs, say, write_text};

/// The solver family a sweep runs.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepSolver {
    /// STLSQ over its threshold λ.
    Stlsq,
    /// LASSO (or elastic net with --l1-ratio) over α.
    Lasso,
}

/// The LASSO's inner algorithm.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodArg {
    /// Coordinate descent, warm-started along the grid (fastest for paths).
    Cd,
    /// Clarabel's interior point, one solve per point (same results).
    Clarabel,
}

/// The library, the solver family and its grid: shared by `sins path` and `sins select`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Solver family to sweep.
    #[arg(long, value_enum, default_value_t = SweepSolver::Stlsq)]
    pub solver: SweepSolver,
    /// Degree of the polynomial library (2: the paper's 28 terms for 6 inputs).
    #[arg(long, default_value_t = 2)]
    pub degree: u32,
    /// Grid values, comma-separated (λ for stlsq, α for lasso), used in the order given.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        conflicts_with = "n_points",
        value_name = "a,b,…"
    )]
    pub grid: Option<Vec<f64>>,
    /// Number of log-spaced points of the default grid (α_max … α_max·1e-4 for lasso; the
    /// range of the OLS coefficient magnitudes for stlsq).
    #[arg(long, default_value_t = 50)]
    pub n_points: usize,
    /// Iteration limit: STLSQ passes (default 10) or coordinate-descent sweeps (default 100000).
    #[arg(long)]
    pub max_iter: Option<usize>,
    /// Scale library columns to unit norm before thresholding / penalising.
    #[arg(long)]
    pub normalize: bool,
    /// Elastic-net L1 share in [0, 1] (lasso only; 1 = LASSO).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub l1_ratio: f64,
    /// The LASSO's algorithm.
    #[arg(long, value_enum, default_value_t = MethodArg::Cd)]
    pub lasso_method: MethodArg,
    /// Refit each LASSO support by least squares (removes the shrinkage).
    #[arg(long)]
    pub unbias: bool,
}

impl SweepArgs {
    /// The library, validated.
    pub fn library(&self) -> Result<Polynomial, CliError> {
        Ok(Polynomial::new(self.degree)?)
    }

    /// The family and grid, every parameter validated before any data are read.
    pub fn family_and_grid(&self) -> Result<(PathFamily, Grid), CliError> {
        let family = match self.solver {
            SweepSolver::Stlsq => {
                let mut p = StlsqParams::default().normalize(self.normalize);
                if let Some(n) = self.max_iter {
                    p = p.max_iter(n);
                }
                PathFamily::Stlsq(p)
            }
            SweepSolver::Lasso => {
                let mut p = LassoParams::default()
                    .l1_ratio(self.l1_ratio)
                    .normalize(self.normalize)
                    .unbias(self.unbias)
                    .method(match self.lasso_method {
                        MethodArg::Cd => LassoMethod::CoordinateDescent,
                        MethodArg::Clarabel => LassoMethod::Clarabel,
                    });
                if let Some(n) = self.max_iter {
                    p = p.max_iter(n);
                }
                PathFamily::Lasso(p)
            }
        };
        let grid = match &self.grid {
            Some(values) => {
                for &v in values {
                    family.solver(v)?;
                }
                if values.is_empty() {
                    return Err(CliError::Invalid("--grid needs at least one value".into()));
                }
                Grid::Given(values.clone())
            }
            None if self.n_points == 0 => {
                return Err(CliError::Invalid("--n-points must be at least 1".into()));
            }
            None => {
                // Validates the other parameters (the swept one is replaced at each point).
                family.solver(1.0)?;
                Grid::LogSpaced {
                    n_points: self.n_points,
                }
            }
        };
        Ok((family, grid))
    }
}

/// Sweep a sparsity parameter and report nonzeros and validation error per point.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  sins path --data poses.csv --inputs x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw \\
      --targets y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw --solver lasso --n-points 50 --json path.json
  sins path --data poses.csv --inputs … --targets … --solver stlsq --grid 0.1,0.01,0.001,0.0001

Trains on the first ⌊P·m⌋ rows, validates on the rest (never shuffled).
JSON: {\"parameter\", \"solver\", \"targets\", \"n_train\", \"n_validation\",
       \"points\": [{\"lambda\"|\"alpha\", \"nonzeros\": [...], \"validation_mae\": [...], \"converged\": [...]}]}")]
pub struct PathArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    /// Train on the first ⌊P·m⌋ rows, validate on the rest; P in (0, 1).
    #[arg(
        long,
        default_value_t = 0.7,
        allow_negative_numbers = true,
        value_name = "P"
    )]
    train_fraction: f64,
    /// Write the path as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// Runs `sins path`.
///
/// # Errors
/// Invalid parameters (named, before the data are read), unreadable data, too few rows, or an
/// output file that cannot be written; nothing is written on failure.
pub fn run(args: &PathArgs) -> Result<(), CliError> {
    sins_core::split::check_train_fraction(args.train_fraction)?;
    let library = args.sweep.library()?;
    let (family, grid) = args.sweep.family_and_grid()?;
    let data = args.data.load()?;
    let report = holdout_path(&data, &library, &family, &grid, args.train_fraction)?;
    say(&table(&report))?;
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report.to_json())
            .map_err(|e| CliError::Invalid(format!("cannot encode the path: {e}")))?;
        write_text(path, &text)?;
        say(&format!("path written to {}\n", path.display()))?;
    }
    Ok(())
}

/// One row per point: the parameter, then `nonzeros / validation MAE` per target.
fn table(report: &PathReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} path: trained on rows {}..{}, validated on rows {}..{}; cells are nonzeros / validation MAE",
        report.solver,
        report.train_rows.start,
        report.train_rows.end,
        report.validation_rows.start,
        report.validation_rows.end
    );
    let _ = write!(out, "{:>12}", report.parameter);
    for t in &report.targets {
        let _ = write!(out, " {t:>18}");
    }
    out.push('\n');
    for p in &report.points {
        let _ = write!(out, "{:>12.4e}", p.value);
        for (n, e) in p.nonzeros.iter().zip(&p.validation_mae) {
            let _ = write!(out, " {:>18}", format!("{n} / {e:.5}"));
        }
        if p.converged.iter().any(|c| !c) {
            out.push_str("  (not converged)");
        }
        out.push('\n');
    }
    out
}
