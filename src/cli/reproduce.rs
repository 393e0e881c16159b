//! `sins reproduce`: the main job — the paper's evaluation on its seeded stand-in data set.

use std::path::PathBuf;

use clap::Args;
use sins::synthetic;

use super::CliError;
use super::common::{say, write_text};
use super::cv::EvaluationArgs;

/// Regenerate the paper's Tables 1–3 on the seeded synthetic data set (63 551 rows by default).
#[derive(Args, Debug)]
#[command(after_help = "Example:
  sins reproduce                       # paper's configuration, seed 42, 63 551 rows
  sins reproduce --seed 7 --json cv.json --write-data poses.csv")]
pub struct ReproduceArgs {
    /// Number of samples.
    #[arg(long, default_value_t = synthetic::PAPER_ROWS)]
    rows: usize,
    /// Seed of the data generator: same seed, same data, same tables.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    #[command(flatten)]
    evaluation: EvaluationArgs,
    /// Also write the generated data set as CSV (inputs then targets).
    #[arg(long, value_name = "poses.csv")]
    write_data: Option<PathBuf>,
}

/// Runs `sins reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let mut generated = None;
    args.evaluation.run(|| {
        let data = synthetic::paper_like(args.rows, args.seed)?;
        say(&format!(
            "synthetic data set: {} rows, seed {} (camera estimates x_*, tracker ground truth \
             y_*)\n\n",
            data.n_rows(),
            args.seed
        ))?;
        generated = Some(data.clone());
        Ok(data)
    })?;
    if let (Some(path), Some(data)) = (&args.write_data, &generated) {
        write_text(path, &data.to_csv_string()?)?;
        say(&format!("data written to {}\n", path.display()))?;
    }
    Ok(())
}
