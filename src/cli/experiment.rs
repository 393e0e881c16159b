//! Options shared by `sins simulate` and `sins reproduce`: which scenario, how many samples,
//! which seed — and the simulation run with a progress bar on a terminal.

use std::path::Path;
use std::time::Instant;

use clap::Args;
use pose_vision::experiment::imaging::ImagePath;
use pose_vision::experiment::{Scenario, Simulation, Simulator};
use sins_core::io::NamedPath;

use super::CliError;
use super::common::{IntArg, count};
use super::stream::Progress;
use sins::experiment::PAPER_SAMPLES;

/// The most samples a run may have: about 1.5 GB of frames, a stated limit rather than an
/// allocation that aborts.
const MAX_SAMPLES: u64 = 10_000_000;

/// Whether the scenario file at `path` (read and checked already) sets
/// `trajectory.samples` itself.
fn gives_samples(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .is_some_and(|v| v.pointer("/trajectory/samples").is_some())
}

/// Frames of an image-path run unless told: a few minutes of rendering on two cores.
const DEFAULT_IMAGE_FRAMES: usize = 2000;

/// The scenario, the number of samples and the seed of a simulated run.
#[derive(Args, Debug, Clone)]
pub struct SimulationArgs {
    /// `paper` (the error sources tuned to the paper's Table 1), `ideal` (no error source:
    /// the camera's estimate equals the truth) or a scenario JSON file (every field optional,
    /// missing ones taken from `paper`; `sins simulate` writes the one it used beside the data).
    #[arg(long, default_value = "paper", value_name = "paper|ideal|FILE.json")]
    pub scenario: String,
    /// Synchronised samples over the run's 105.9 min (2 to 10 000 000) [default: a scenario
    /// file's `trajectory.samples`, else the paper's 63 551; with --images 2000].
    #[arg(long, allow_hyphen_values = true)]
    pub samples: Option<IntArg>,
    /// The same as --samples (its name in earlier versions of `sins reproduce`).
    #[arg(
        long,
        allow_hyphen_values = true,
        conflicts_with = "samples",
        hide = true
    )]
    pub rows: Option<IntArg>,
    /// Render every frame's image of the printed target through the true camera and find its
    /// markers with the detector, instead of projecting their true corners plus the scenario's
    /// corner noise (our image assumptions: blur σ = 0.6 px, noise σ = 2 gray levels). The
    /// projected path runs on the same frames too, for comparison.
    #[arg(long)]
    pub images: bool,
    /// Frames to render with --images (the same as --samples there).
    #[arg(long, requires = "images", conflicts_with_all = ["samples", "rows"], allow_hyphen_values = true)]
    pub frames: Option<IntArg>,
    /// Seed of every random draw: the same seed gives the same data, bit for bit, on any
    /// number of threads.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: IntArg,
}

impl SimulationArgs {
    /// The scenario file, when one is given, as an input no output may overwrite.
    pub fn input(&self) -> Option<NamedPath<'_>> {
        (!matches!(self.scenario.as_str(), "paper" | "ideal"))
            .then(|| NamedPath::new("--scenario", Path::new(&self.scenario)))
    }

    /// The checked scenario (with the sample count set), its name for reports, and the seed.
    ///
    /// # Errors
    /// An unreadable or invalid scenario file (naming the field), or a count out of range.
    pub fn scenario(&self) -> Result<(Scenario, String, u64), CliError> {
        let given = match (self.rows, self.frames, self.samples) {
            (Some(rows), _, _) => Some(count("--rows", rows, 2..=MAX_SAMPLES)?),
            (_, Some(frames), _) => Some(count("--frames", frames, 2..=MAX_SAMPLES)?),
            (_, _, Some(samples)) => Some(count("--samples", samples, 2..=MAX_SAMPLES)?),
            _ => None,
        };
        let seed = count("--seed", self.seed, 0..=u64::MAX)? as u64;
        let (mut scenario, name, file_samples) = match self.scenario.as_str() {
            "paper" => (Scenario::paper(), "paper".to_owned(), false),
            "ideal" => (Scenario::ideal(), "ideal".to_owned(), false),
            path => {
                let scenario = Scenario::from_path(path.as_ref())?;
                (
                    scenario,
                    format!("file {path}"),
                    gives_samples(path.as_ref()),
                )
            }
        };
        // The flags first, then the file's own count (the one `sins simulate` wrote), then the
        // default of the path.
        scenario.trajectory.samples = match given {
            Some(n) => n,
            None if file_samples => scenario.trajectory.samples,
            None if self.images => DEFAULT_IMAGE_FRAMES,
            None => PAPER_SAMPLES,
        };
        scenario.validate()?;
        Ok((scenario, name, seed))
    }

    /// Simulates the scenario, showing a progress bar when stderr is a terminal.
    ///
    /// # Errors
    /// As [`SimulationArgs::scenario`], and what the simulator refuses.
    pub fn simulate(&self) -> Result<Run, CliError> {
        let (scenario, name, seed) = self.scenario()?;
        let projected = Simulator::new(&scenario, seed)?;
        let clock = Instant::now();
        let (simulation, comparison) = if self.images {
            let rendered = projected.clone().with_images(ImagePath::default())?;
            let images = run_with_bar(&rendered, "rendering and detecting frames")?;
            (images, Some(projected.simulate()?))
        } else {
            (run_with_bar(&projected, "simulating frames")?, None)
        };
        Ok(Run {
            scenario,
            name,
            simulation,
            comparison,
            seconds: clock.elapsed().as_secs_f64(),
        })
    }
}

/// Every frame of `simulator`, with a progress bar on a terminal.
fn run_with_bar(simulator: &Simulator, message: &'static str) -> Result<Simulation, CliError> {
    let mut progress = Progress::task(message.to_owned(), "frames", Some(simulator.len()));
    Ok(simulator.simulate_with_progress(|done, _| progress.update(done))?)
}

/// A simulated run and what made it.
#[derive(Debug)]
pub struct Run {
    /// The scenario, checked, with the sample count used.
    pub scenario: Scenario,
    /// `paper`, `ideal` or `file …`.
    pub name: String,
    /// The frames.
    pub simulation: Simulation,
    /// With --images: the same frames by the projected path, for comparison.
    pub comparison: Option<Simulation>,
    /// Wall time of the simulation.
    pub seconds: f64,
}

impl Run {
    /// One line per fact a reader needs: frames, estimates, missing frames by reason, time.
    pub fn summary(&self) -> String {
        let frames = self.simulation.frames.len();
        let estimated = self.simulation.rows().count();
        let path = if self.simulation.rendered {
            "markers found by the detector in rendered images"
        } else {
            "markers projected by the detectability rule, corners plus noise"
        };
        let mut out = format!(
            "simulated the {} scenario, seed {}: {frames} frames in {:.2} s ({path}), {estimated} \
             with a camera estimate{}\n",
            self.name,
            self.simulation.seed,
            self.seconds,
            missing_list(&self.simulation)
        );
        if let Some(projected) = &self.comparison {
            out += &path_comparison(&self.simulation, projected);
        }
        out
    }
}

/// ` (missing: 3 too few markers, …)`, or nothing.
fn missing_list(simulation: &Simulation) -> String {
    let missing: Vec<String> = simulation
        .missing_counts()
        .iter()
        .map(|(kind, n)| format!("{n} {kind}"))
        .collect();
    if missing.is_empty() {
        String::new()
    } else {
        format!(" (missing: {})", missing.join(", "))
    }
}

/// How the image path's frames differ from the projected path's on the same samples: markers
/// per frame, estimates, and LM's error against the truth per axis.
fn path_comparison(images: &Simulation, projected: &Simulation) -> String {
    let markers = |s: &Simulation| {
        s.frames.iter().map(|f| f.visible_markers).sum::<usize>() as f64
            / s.frames.len().max(1) as f64
    };
    let errors = |s: &Simulation| {
        let e = s.errors();
        format!(
            "{:.3} {:.3} {:.3} mm, {:.4} {:.4} {:.4}°",
            e.mae[0], e.mae[1], e.mae[2], e.mae[3], e.mae[4], e.mae[5]
        )
    };
    format!(
        "  markers per frame: {:.2} found in the images, {:.2} by the projection rule\n  \
         frames with an estimate: {} from the images, {} projected{}\n  LM mean |error| \
         (Tx Ty Tz, roll pitch yaw): images {}; projected {}\n",
        markers(images),
        markers(projected),
        images.rows().count(),
        projected.rows().count(),
        missing_list(projected),
        errors(images),
        errors(projected)
    )
}
