//! `sins reproduce`: the main job — the paper's evaluation on its seeded stand-in data set.

use std::path::PathBuf;

use clap::Args;
use sins::synthetic;

use super::CliError;
use super::common::{IntArg, count, say};
use super::cv::EvaluationArgs;

/// Regenerate the paper's Tables 1–3 on the seeded synthetic data set (63 551 rows by default).
#[derive(Args, Debug)]
#[command(after_help = "Example:
  sins reproduce                       # paper's configuration, seed 42, 63 551 rows
  sins reproduce --seed 7 --json cv.json --write-data poses.csv")]
pub struct ReproduceArgs {
    /// Number of samples (1 to 10 000 000).
    #[arg(long, default_value_t = synthetic::PAPER_ROWS as IntArg, allow_hyphen_values = true)]
    rows: IntArg,
    /// Seed of the data generator: same seed, same data, same tables.
    #[arg(long, default_value_t = 42, allow_hyphen_values = true)]
    seed: IntArg,
    #[command(flatten)]
    evaluation: EvaluationArgs,
    /// Also write the generated data set as CSV (inputs then targets).
    #[arg(long, value_name = "poses.csv")]
    write_data: Option<PathBuf>,
}

/// Runs `sins reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let rows = count("--rows", args.rows, 1..=MAX_ROWS)?;
    let seed = count("--seed", args.seed, 0..=u64::MAX)? as u64;
    let report = args.evaluation.run(
        &[],
        &[("--write-data", args.write_data.as_deref())],
        || {
            let data = synthetic::paper_like(rows, seed)?;
            say(&format!(
                "synthetic data set: {} rows, seed {seed} (camera estimates x_*, tracker ground \
                 truth y_*)\n\n",
                data.n_rows()
            ))?;
            Ok(data)
        },
        |data, files| {
            if let Some(path) = &args.write_data {
                files.add(path, data.to_csv_string()?);
            }
            Ok(())
        },
    )?;
    if let Some(path) = &args.write_data {
        say(&format!(
            "data ({} rows) written to {}\n",
            report
                .splits
                .first()
                .map_or(0, |s| s.n_train + s.n_validation),
            path.display()
        ))?;
    }
    Ok(())
}

/// The largest data set `reproduce` generates: about 1 GB in memory with its fits, a stated
/// limit instead of an allocation that aborts.
const MAX_ROWS: u64 = 10_000_000;
