//! `sins predict`: apply a saved model to a CSV file.

use std::path::PathBuf;

use clap::Args;
use sins_core::io::NamedPath;
use sins_core::{SparseModel, to_csv_string};

use super::CliError;
use super::common::{check_paths, say_beside};
use super::stream;

/// Apply a saved model: read its inputs by name, write one column per target.
#[derive(Args, Debug)]
#[command(after_help = "Example:
  sins predict --model model.json --data new_poses.csv --out corrected.csv")]
pub struct PredictArgs {
    /// A model written by `sins fit` or `sins select`.
    #[arg(long, value_name = "model.json")]
    model: PathBuf,
    /// The data: a CSV file or a NumPy `.npz` archive holding (at least) the model's input
    /// columns by name, or a `.npy` matrix of exactly the model's inputs, in order.
    #[arg(long, value_name = "FILE.csv|.npz|.npy")]
    data: PathBuf,
    /// Where to write the corrected values (CSV, one column per target; `-` for standard
    /// output).
    #[arg(long, value_name = "corrected.csv")]
    out: PathBuf,
    /// Read the data in chunks of rows and write each chunk's predictions as they are made, in
    /// memory bounded by the chunk size; the output is the same. Automatic for data files of
    /// 256 MiB and more.
    #[arg(long)]
    stream: bool,
    /// Read the data whole even from 256 MiB on.
    #[arg(long, conflicts_with = "stream")]
    no_stream: bool,
}

/// Runs `sins predict`.
pub fn run(args: &PredictArgs) -> Result<(), CliError> {
    check_paths(
        &[
            NamedPath::new("--model", &args.model),
            NamedPath::new("--data", &args.data),
        ],
        &[("--out", Some(&args.out))],
    )?;
    let model = SparseModel::load(&args.model)?;
    let rows = if args.stream || (!args.no_stream && stream::is_large(&args.data, None)) {
        stream::predict(&model, &args.data, &args.out)?
    } else {
        let predicted = model.predict_file(&args.data)?;
        sins_core::io::write_output(
            &args.out,
            to_csv_string(model.targets(), predicted.view())?.as_bytes(),
        )?;
        predicted.nrows()
    };
    let summary = format!(
        "{} rows corrected ({}) written to {}\n",
        rows,
        model.targets().join(", "),
        args.out.display()
    );
    say_beside([args.out.as_path()], &summary)
}
