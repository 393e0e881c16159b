//! `sins simulate`: the paper's experiment simulated from the pixels up, written as a CSV data
//! set with the scenario beside it.

use std::path::{Path, PathBuf};

use clap::Args;

use super::CliError;
use super::common::{Outputs, check_paths, say_beside};
use super::experiment::SimulationArgs;

/// Simulate the experiment and write the camera's estimates beside the tracker's truth.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  sins simulate --out data.csv                          # the paper scenario, 63 551 samples
  sins simulate --scenario ideal --samples 1000 --seed 7 --out ideal.csv
  sins simulate --scenario my_rig.json --out data.csv   # any field of the scenario changed

Columns: t,trajectory,stop,visible_markers,x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw,
         y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw,missing
x is the camera's Levenberg-Marquardt estimate of the tracker probe's pose in the tracker's
frame, y the tracker's measurement (mm; degrees about a reference orientation, Z-Y-X). A frame
without an estimate has empty x cells, visible_markers 0 and its reason in `missing`. The
scenario used is written beside the data as <out stem>.scenario.json.")]
pub struct SimulateArgs {
    #[command(flatten)]
    simulation: SimulationArgs,
    /// Where to write the data set (CSV).
    #[arg(long, value_name = "data.csv")]
    out: PathBuf,
}

/// The scenario file written beside `out`: `data.csv` → `data.scenario.json`.
pub fn scenario_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "data".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}.scenario.json"))
}

/// Runs `sins simulate`.
///
/// # Errors
/// Invalid parameters or scenario (named, before any work), outputs that clash with each other
/// or the scenario file, or outputs that cannot be written; nothing is written on failure.
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let scenario_out = (!sins_core::io::is_stdout(&args.out)).then(|| scenario_path(&args.out));
    args.simulation.scenario()?;
    check_paths(
        &args.simulation.input().into_iter().collect::<Vec<_>>(),
        &[
            ("--out", Some(&args.out)),
            ("--out (scenario)", scenario_out.as_deref()),
        ],
    )?;
    let run = args.simulation.simulate()?;
    let mut files = Outputs::default();
    files.add(&args.out, sins::experiment::to_csv(&run.simulation)?);
    if let Some(path) = &scenario_out {
        files.add(path, run.scenario.to_json_string()?);
    }
    files.write()?;
    let mut text = run.summary();
    if run.simulation.rows().next().is_none() {
        // No error to average: a mean over no frames is no figure.
        text.push_str("camera error: none to measure, no frame has an estimate\n");
    } else {
        let errors = run.simulation.errors();
        text.push_str(&format!(
            "camera error |x − y| over every estimated frame, MAE: X {:.2} mm, Y {:.2} mm, Z \
             {:.2} mm, roll {:.3}°, pitch {:.3}°, yaw {:.3}°\n",
            errors.mae[0],
            errors.mae[1],
            errors.mae[2],
            errors.mae[3],
            errors.mae[4],
            errors.mae[5]
        ));
    }
    text.push_str(&format!("data written to {}", args.out.display()));
    if let Some(path) = &scenario_out {
        text.push_str(&format!(", scenario to {}", path.display()));
    }
    text.push('\n');
    say_beside([args.out.as_path()], &text)
}
