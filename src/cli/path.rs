//! `sins path`: sweep STLSQ's threshold λ or the LASSO's α over a grid and score every point on
//! a time-ordered holdout.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use sins_core::Library;
use sins_core::angles::AngleColumns;
use sins_core::numbers::fixed;
use sins_solvers::path::{Grid, MAX_GRID_POINTS, PathFamily, PathReport, holdout_path_with};
use sins_solvers::{LassoMethod, LassoParams, StlsqParams};

use super::CliError;
use super::common::{
    ColumnArgs, DataArgs, FormArgs, IntArg, LibraryArgs, MAX_ITER_LIMIT, check_paths, count,
    print_angle_diagnostics, print_diagnostic_summary, say_beside, with_rows_advice,
};
use super::stream::Passes;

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
    /// Coordinate descent, warm-started along the grid, with strong-rule screening (the
    /// default, fastest).
    Cd,
    /// Clarabel's interior point: the same points, but much slower on a path — it cannot
    /// warm-start, so every point and target is a fresh interior-point solve.
    Clarabel,
}

/// The library, the solver family and its grid: shared by `sins path` and `sins select`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Solver family to sweep.
    #[arg(long, value_enum, default_value_t = SweepSolver::Stlsq)]
    pub solver: SweepSolver,
    #[command(flatten)]
    pub library: LibraryArgs,
    /// Grid values, comma-separated (λ for stlsq, α for lasso), used in the order given.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        conflicts_with = "n_points",
        value_name = "a,b,…"
    )]
    pub grid: Option<Vec<f64>>,
    /// Number of log-spaced points of the default grid, 1 to 10 000 (α_max … α_max·1e-4 for
    /// lasso; the range of the OLS coefficient magnitudes for stlsq).
    #[arg(long, default_value_t = 50, allow_hyphen_values = true)]
    pub n_points: IntArg,
    /// Iteration limit: STLSQ passes (default 10) or coordinate-descent sweeps (default
    /// 100000); 1 to 10 000 000.
    #[arg(long, allow_hyphen_values = true)]
    pub max_iter: Option<IntArg>,
    #[command(flatten)]
    pub columns: ColumnArgs,
    /// Elastic-net L1 share in [0, 1] (lasso only; 1 = LASSO; 0, pure ridge, needs --grid).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub l1_ratio: f64,
    /// The LASSO's algorithm. Clarabel gives the same points but cannot warm-start, so it is
    /// much slower: the 50 solves of a default path on the paper's data (6 targets) take it
    /// ~150 ms, against ~1.2 ms for coordinate descent.
    #[arg(long, value_enum, default_value_t = MethodArg::Cd)]
    pub lasso_method: MethodArg,
    /// Refit each LASSO support by least squares (removes the shrinkage).
    #[arg(long)]
    pub unbias: bool,
}

impl SweepArgs {
    /// The library for the inputs `input_names`, validated.
    pub fn library(
        &self,
        input_names: &[String],
        angles: &AngleColumns,
    ) -> Result<Box<dyn Library>, CliError> {
        self.library.build(input_names, angles)
    }

    /// The family and grid over the inputs `inputs`, every parameter validated before any data
    /// are read.
    pub fn family_and_grid(&self, inputs: &[String]) -> Result<(PathFamily, Grid), CliError> {
        let normalization = self.columns.normalization();
        let keep = self.columns.kept(
            self.library(inputs, &AngleColumns::ByName)?.as_ref(),
            inputs,
        )?;
        let max_iter = self
            .max_iter
            .map(|n| count("--max-iter", n, 1..=MAX_ITER_LIMIT))
            .transpose()?;
        let family = match self.solver {
            SweepSolver::Stlsq => {
                let mut p = StlsqParams::default()
                    .normalization(normalization)
                    .keep(keep);
                if let Some(n) = max_iter {
                    p = p.max_iter(n);
                }
                PathFamily::Stlsq(p)
            }
            SweepSolver::Lasso => {
                let mut p = LassoParams::default()
                    .l1_ratio(self.l1_ratio)
                    .normalization(normalization)
                    .keep(keep)
                    .unbias(self.unbias)
                    .method(match self.lasso_method {
                        MethodArg::Cd => LassoMethod::CoordinateDescent,
                        MethodArg::Clarabel => LassoMethod::Clarabel,
                    });
                if let Some(n) = max_iter {
                    p = p.max_iter(n);
                }
                PathFamily::Lasso(p)
            }
        };
        let grid = match &self.grid {
            Some(values) => {
                for &v in values {
                    // The solver names its own parameter (--threshold, --alpha); here the value
                    // came from --grid.
                    family.solver(v).map_err(|e| match e {
                        sins_core::CoreError::InvalidParameter {
                            value, expected, ..
                        } => sins_core::CoreError::InvalidParameter {
                            name: "--grid",
                            value,
                            expected,
                        },
                        e => e,
                    })?;
                }
                if values.is_empty() {
                    return Err(CliError::Invalid("--grid needs at least one value".into()));
                }
                Grid::Given(values.clone())
            }
            None => {
                let n_points = count("--n-points", self.n_points, 1..=MAX_GRID_POINTS as u64)?;
                // Validates the other parameters (the swept one is replaced at each point).
                family.solver(1.0)?;
                if matches!(&family, PathFamily::Lasso(p) if p.l1_ratio == 0.0) {
                    return Err(CliError::Invalid(
                        "--l1-ratio 0 (pure ridge) has no default α grid: it starts where every \
                         penalised coefficient is zero, which ridge never reaches; give the \
                         values with --grid (e.g. --grid 100,10,1,0.1)"
                            .into(),
                    ));
                }
                Grid::LogSpaced { n_points }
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

Trains on the first ⌊P·m⌋ rows, validates on the rest (never shuffled). The first row of the
table is the uncorrected estimate (each target's paired input, by position or --pairs); cells
marked * are worse than it.
JSON: {\"parameter\", \"solver\", \"targets\", \"n_train\", \"n_validation\", \"form\",
       \"uncorrected_mae\": [...],
       \"points\": [{\"lambda\"|\"alpha\", \"nonzeros\": [...], \"validation_mae\": [...],
                   \"worse_than_uncorrected\": [...], \"converged\": [...]}]}
       (and \"angle_diagnostics\" when the angle columns report any; see --angles)")]
pub struct PathArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    sweep: SweepArgs,
    #[command(flatten)]
    form: FormArgs,
    /// Train on the first ⌊P·m⌋ rows, validate on the rest; P in (0, 1).
    #[arg(
        long,
        default_value_t = 0.7,
        allow_hyphen_values = true,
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
    sins_core::split::check_holdout_fraction("--train-fraction", args.train_fraction)?;
    let library = args
        .sweep
        .library(&args.data.input_names(), &args.data.angle_columns()?)?;
    let (family, grid) = args.sweep.family_and_grid(&args.data.inputs)?;
    let options = args.form.options(true)?;
    check_paths(&args.data.inputs(), &[("--json", args.json.as_deref())])?;
    let advice = with_rows_advice("a larger --train-fraction");
    let report = if args.data.streams() {
        let stream = args.data.open_stream()?;
        args.form.check_stream(&options, &stream, &args.data)?;
        let mut passes = Passes::default();
        sins_solvers::stream::holdout_path(
            &stream,
            library.as_ref(),
            &family,
            &grid,
            args.train_fraction,
            &options,
            &mut passes.callback(),
        )
        .map_err(advice)?
    } else {
        let data = args.data.load()?;
        args.form.check(&options, &data)?;
        holdout_path_with(
            &data,
            library.as_ref(),
            &family,
            &grid,
            args.train_fraction,
            &options,
        )
        .map_err(advice)?
    };
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report.to_json())
            .map_err(|e| CliError::Invalid(format!("cannot encode the path: {e}")))?;
        sins_core::io::write_output(path, text.as_bytes())?;
    }
    let say = |text: &str| say_beside(args.json.as_deref(), text);
    say(&table(&report))?;
    if report.uncorrected_mae.is_none() {
        eprintln!("{NO_BASELINE}");
    }
    print_diagnostic_summary(
        report.points.iter().flat_map(|p| &p.diagnostics),
        report.points.len(),
        "grid points",
        &report.targets,
        true,
    );
    print_angle_diagnostics(&report.angle_diagnostics);
    if let Some(path) = &args.json {
        say(&format!("path written to {}\n", path.display()))?;
    }
    Ok(())
}

/// The note printed when the targets cannot be paired with inputs for the baseline.
pub const NO_BASELINE: &str = "note: no uncorrected baseline: there are more targets than \
     inputs to pair by position (give --pairs target=input,… to name each target's estimate)";

/// One row per point: the parameter, then `nonzeros / validation MAE` per target, a `*` where
/// that is worse than the uncorrected estimate (the first row, when there is a baseline).
fn table(report: &PathReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}{} path: trained on rows {}..{}, validated on rows {}..{}; cells are nonzeros / validation MAE",
        if report.residual { "residual " } else { "" },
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
    if let Some(uncorrected) = &report.uncorrected_mae {
        let _ = write!(out, "{:>12}", "uncorrected");
        for &e in uncorrected {
            let _ = write!(out, " {:>18}", format!("0 / {}", fixed(e, 5)));
        }
        out.push('\n');
    }
    for p in &report.points {
        let _ = write!(out, "{:>12.4e}", p.value);
        let worse = report.worse_than_uncorrected(p);
        for ((n, &e), w) in p.nonzeros.iter().zip(&p.validation_mae).zip(worse) {
            let mark = if w { "*" } else { "" };
            let _ = write!(out, " {:>18}", format!("{n} / {}{mark}", fixed(e, 5)));
        }
        if p.converged.iter().any(|c| !c) {
            out.push_str("  (not converged)");
        }
        out.push('\n');
    }
    out
}
