//! `sins compare`: model variants against the paper's 28 × 6 baseline on one time-ordered split.

use std::path::PathBuf;

use clap::Args;
use sins::compare::{
    BASELINE, CompareOptions, Comparison, UNCORRECTED_ROW, Variant, compare, compare_streamed,
    default_variants, pareto_figure,
};
use sins_core::io::NamedPath;
use sins_solvers::path::MAX_GRID_POINTS;

use super::CliError;
use super::common::{
    DataArgs, IntArg, Outputs, check_paths_making, count, parse_pairs, print_diagnostic_summary,
    removes_every_term, say_beside, to_json, warn_of_unlike_pairs, with_rows_advice,
};
use super::select::FoldArgs;
use super::stream::Passes;

/// Compare model variants with the paper's baseline: same split, same validation rows.
#[derive(Args, Debug)]
#[command(after_help = "A variant is NAME=LIBRARY/SOLVER[/OPTIONS]:
  LIBRARY  a library spec as --library reads it: poly:D, trig:K, A+B, A*B, (…), LIB@a,b
           (e.g. poly:2+trig:1@x_roll,x_pitch,x_yaw; poly:2 is the paper's 28 terms)
  SOLVER   stlsq[:λ|:cv]   STLSQ at λ (0.001 when omitted) or λ chosen per target by CV
           lasso[:α|:cv]   LASSO at α, or α chosen by CV (the default)
           ridge[:α|:cv]   ridge at α, or α chosen by CV (the default)
           ols             least squares on every term
  OPTIONS  comma-separated: normalize (thresholds and penalties on unit-norm columns),
           residual (fit the correction of the inputs paired by position: it shrinks toward
           no correction), iter=N (STLSQ passes, LASSO sweeps), l1_ratio=R (elastic net)
CV levels are chosen on rolling-origin folds of the training rows only (--folds, --gap, --rule,
--n-points); the validation rows are unseen until the comparison. The paper's baseline
(paper=poly:2/stlsq:0.001/iter=10) always comes first; without --variant the defaults follow:
  stlsq-cv=poly:2/stlsq:cv/normalize   poly3-stlsq-cv=poly:3/stlsq:cv/normalize
  trig-stlsq-cv=poly:2+trig:1@ANGLES/stlsq:cv/normalize (the inputs named roll, pitch, yaw…)
  lasso-cv=poly:2/lasso:cv/normalize   ridge-cv=poly:2/ridge:cv/normalize   ols=poly:2/ols
  residual-stlsq-cv=poly:2/stlsq:cv/normalize,residual
  residual-lasso-cv=poly:2/lasso:cv/normalize,residual
fit = seconds from the training rows to the model, cross-validation included (streamed: the
variant's own sums and solves; the reading of the file, shared by all variants, is not in it).
A data file of 256 MiB or more (or any, with --stream) is read in chunks, never whole: every
variant's sums are taken in one pass over the training rows, the folds of the CV variants
scored in a second and the validation rows of every variant in a third (after one that counts
the rows, and with one more training pass for a variant whose Gram matrix cannot be trusted:
its R factor, for the fallback a fit in memory takes); the comparison is the in-memory one.

Example:
  sins compare --data poses.csv --inputs x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw \\
      --targets y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw --train-fraction 0.7 \\
      --variant cubic=poly:3/stlsq:0.001 --json compare.json --plot plots")]
pub struct CompareArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Fraction of the rows (the first ones) to train on, in (0, 1).
    #[arg(long, default_value_t = 0.7, allow_hyphen_values = true)]
    train_fraction: f64,
    /// A variant, NAME=SPEC (repeatable); given, these replace the defaults after the baseline.
    #[arg(long = "variant", value_name = "NAME=SPEC")]
    variants: Vec<String>,
    /// How a level chosen by CV is chosen, on folds of the training rows.
    #[command(flatten)]
    folds: FoldArgs,
    /// Pair targets with the inputs that estimate them by name, e.g. `y_tx=x_tx,y_ty=x_ty` (one
    /// pair per target), for the uncorrected row and every residual variant; without it target
    /// t pairs with input t.
    #[arg(long, value_delimiter = ',', value_name = "target=input,…")]
    pairs: Option<Vec<String>>,
    /// Points of a CV variant's default grid (1 to 10 000).
    #[arg(long, default_value_t = 20, allow_hyphen_values = true)]
    n_points: IntArg,
    /// Also write the comparison as JSON (specs, metrics, chosen levels, coefficients).
    #[arg(long, value_name = "out.json")]
    json: Option<PathBuf>,
    /// Also write the Pareto plot (validation MAE against nonzeros, one panel per target) as
    /// DIR/pareto.png and DIR/pareto.svg.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

impl CompareArgs {
    /// Every option checked, before any data are read.
    fn options(&self) -> Result<CompareOptions, CliError> {
        sins_core::split::check_holdout_fraction("--train-fraction", self.train_fraction)?;
        let (folds, gap, rule) = self.folds.checked()?;
        Ok(CompareOptions {
            train_fraction: self.train_fraction,
            folds,
            gap,
            rule,
            n_points: count("--n-points", self.n_points, 1..=MAX_GRID_POINTS as u64)?,
            pairs: self
                .pairs
                .as_deref()
                .map(parse_pairs)
                .transpose()?
                .unwrap_or_default(),
        })
    }

    /// The variants, the baseline first, parsed for the input names.
    fn variants(&self) -> Result<Vec<Variant>, CliError> {
        let inputs = self.data.input_names();
        let angles = self.data.angle_columns()?;
        let mut specs = vec![(BASELINE.0.to_owned(), BASELINE.1.to_owned())];
        if self.variants.is_empty() {
            specs.extend(default_variants(&inputs, &angles).into_iter().skip(1));
        }
        for given in &self.variants {
            let Some((name, spec)) = given.split_once('=') else {
                return Err(CliError::Invalid(format!(
                    "--variant {given:?} needs a name: write NAME=SPEC, e.g. \
                     cubic=poly:3/stlsq:0.001"
                )));
            };
            specs.push((name.trim().to_owned(), spec.trim().to_owned()));
        }
        for (i, (name, _)) in specs.iter().enumerate() {
            if name == UNCORRECTED_ROW {
                return Err(CliError::Invalid(format!(
                    "--variant: {name:?} is the name of the uncorrected estimate's row; give \
                     the variant another name"
                )));
            }
            if specs[..i].iter().any(|(n, _)| n == name) {
                return Err(CliError::Invalid(format!(
                    "--variant: two variants are named {name:?} (the baseline is {:?}); give \
                     each a name of its own",
                    BASELINE.0
                )));
            }
        }
        specs
            .iter()
            .map(|(name, spec)| {
                Variant::parse(name, spec, &inputs, &angles)
                    .map_err(|e| CliError::Invalid(format!("--variant {name}: {e}")))
            })
            .collect()
    }

    fn plot_files(&self) -> Option<(PathBuf, PathBuf)> {
        let dir = self.plot.as_ref()?;
        Some((dir.join("pareto.png"), dir.join("pareto.svg")))
    }
}

/// Runs `sins compare`.
///
/// # Errors
/// Invalid options or variant specs (named, before the data are read), unreadable data, a
/// variant that cannot be fitted, or an output that cannot be written; nothing is written on
/// failure.
pub fn run(args: &CompareArgs) -> Result<(), CliError> {
    let options = args.options()?;
    let variants = args.variants()?;
    let plots = args.plot_files();
    check_paths_making(
        &args.data.inputs(),
        &[
            ("--json", args.json.as_deref()),
            ("--plot", plots.as_ref().map(|p| p.0.as_path())),
            ("--plot", plots.as_ref().map(|p| p.1.as_path())),
        ],
        &args
            .plot
            .iter()
            .map(|d| NamedPath::new("--plot", d))
            .collect::<Vec<_>>(),
    )?;
    let (inputs, targets) = (args.data.input_names(), args.data.target_names());
    match options
        .baseline_form()
        .baseline_pairing_of(&inputs, &targets)
    {
        Ok(Some(pairing)) if args.pairs.is_none() => {
            warn_of_unlike_pairs(&inputs, &targets, pairing.inputs(), "give --pairs");
        }
        Err(sins_core::CoreError::BadPairs { problem }) => {
            return Err(CliError::Invalid(format!("--pairs: {problem}")));
        }
        _ => {}
    }
    let advice = with_rows_advice("a larger --train-fraction, fewer --folds or a smaller --gap");
    let comparison = if args.data.streams() {
        let stream = args.data.open_stream()?;
        let mut passes = Passes::default();
        compare_streamed(&stream, &variants, &options, &mut passes.callback()).map_err(advice)?
    } else {
        compare(&args.data.load()?, &variants, &options).map_err(advice)?
    };
    let mut files = Outputs::default();
    if let Some(path) = &args.json {
        files.add(path, to_json(&comparison)?);
    }
    if let (Some(dir), Some((png, svg))) = (&args.plot, &plots) {
        let figure = pareto_figure(&comparison).map_err(|e| CliError::Invalid(e.to_string()))?;
        std::fs::create_dir_all(dir).map_err(|source| sins_core::CoreError::Io {
            path: dir.clone(),
            source,
        })?;
        files.add(png, figure.png);
        files.add(svg, figure.svg);
    }
    files.write()?;
    let say = |text: &str| say_beside(args.json.as_deref(), text);
    say(&comparison.render())?;
    summarise_diagnostics(&comparison);
    if let Some(path) = &args.json {
        say(&format!("comparison written to {}\n", path.display()))?;
    }
    if let Some(dir) = &args.plot {
        say(&format!(
            "Pareto plot written to {}/pareto.png and .svg\n",
            dir.display()
        ))?;
    }
    Ok(())
}

/// Each variant's diagnostics, summarised, with the variant named.
fn summarise_diagnostics(comparison: &Comparison) {
    for v in &comparison.variants {
        let chosen = v.parameter.is_some();
        let shown = v
            .diagnostics
            .iter()
            .any(|d| !(chosen && removes_every_term(d)));
        if shown {
            eprintln!("{}:", v.name);
            print_diagnostic_summary(&v.diagnostics, 1, "fits", &comparison.targets, chosen);
        }
    }
}
