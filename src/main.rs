//! The `sins` command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// SINS — sparse identification of nonlinear statics: correct a camera's pose estimates with a
/// sparse static model learned against ground truth.
#[derive(Parser, Debug)]
#[command(name = "sins", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fit a sparse model on a data file (CSV, .npy or .npz) and save it as JSON.
    Fit(cli::fit::FitArgs),
    /// Apply a saved model to a data file (CSV, .npy or .npz) and write its predictions as CSV.
    Predict(cli::predict::PredictArgs),
    /// Time-series evaluation at several training fractions (the paper's Tables 1-3).
    Cv(cli::cv::CvArgs),
    /// The main job: simulate the paper's experiment and regenerate its Tables 1–4 and
    /// Figures 4–5.
    Reproduce(cli::reproduce::ReproduceArgs),
    /// Simulate the paper's experiment (ISO 9283 trajectories, rig, camera, error sources,
    /// PnP) and write the data set as CSV.
    Simulate(cli::simulate::SimulateArgs),
    /// Sweep STLSQ's λ or the LASSO's α and score each point on a time-ordered holdout.
    Path(cli::path::PathArgs),
    /// Choose the sparsity level by rolling-origin cross-validation and save the model.
    Select(cli::select::SelectArgs),
    /// Compare model variants with the paper's 28×6 baseline on one time-ordered split.
    Compare(cli::compare::CompareArgs),
    /// The paper's camera target: export it, and check its visibility guarantee.
    Target(cli::target::TargetArgs),
    /// Write one ArUco marker (DICT_4X4_100) as a PNG, pixel-identical to OpenCV's.
    Marker(cli::marker::MarkerArgs),
    /// Find the ArUco markers (DICT_4X4_100) in an 8-bit grayscale PNG or PGM image.
    Detect(cli::detect::DetectArgs),
    /// Estimate poses from 2-D/3-D correspondences (closed-form start, Levenberg-Marquardt).
    Pnp(cli::pnp::PnpArgs),
    /// The camera target's pose from images: detection, PnP and the SINS correction.
    Pose(cli::pose::PoseArgs),
    /// Render the camera target at a pose as a grayscale PNG, with the true marker corners.
    Render(cli::render::RenderArgs),
}

fn main() -> ExitCode {
    // SIGINT/SIGTERM/SIGHUP: remove the temporaries of outputs still being written, so an
    // interrupted run leaves the old files and no hidden `.sins-*.tmp` beside them. If a
    // handler cannot be installed the run goes on; only that clean-up is lost.
    let _ = ctrlc::set_handler(|| {
        sins_core::io::remove_pending_temporaries();
        eprintln!("interrupted: no output was written");
        std::process::exit(130);
    });
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Fit(a) => cli::fit::run(a),
        Command::Predict(a) => cli::predict::run(a),
        Command::Cv(a) => cli::cv::run(a),
        Command::Reproduce(a) => cli::reproduce::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Path(a) => cli::path::run(a),
        Command::Select(a) => cli::select::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Target(a) => cli::target::run(a),
        Command::Pnp(a) => cli::pnp::run(a),
        Command::Pose(a) => cli::pose::run(a),
        Command::Marker(a) => cli::marker::run(a),
        Command::Detect(a) => cli::detect::run(a),
        Command::Render(a) => cli::render::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
