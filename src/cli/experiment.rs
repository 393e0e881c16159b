//! Options shared by `sins simulate` and `sins reproduce`: which scenario, how many samples,
//! which seed — and the simulation run with a progress bar on a terminal.

use std::io::IsTerminal;
use std::path::Path;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pose_vision::experiment::{Scenario, Simulation, Simulator};
use sins_core::io::NamedPath;

use super::CliError;
use super::common::{IntArg, count};
use sins::experiment::PAPER_SAMPLES;

/// The most samples a run may have: about 1.5 GB of frames, a stated limit rather than an
/// allocation that aborts.
const MAX_SAMPLES: u64 = 10_000_000;

/// The scenario, the number of samples and the seed of a simulated run.
#[derive(Args, Debug, Clone)]
pub struct SimulationArgs {
    /// `paper` (the error sources tuned to the paper's Table 1), `ideal` (no error source:
    /// the camera's estimate equals the truth) or a scenario JSON file (every field optional,
    /// missing ones taken from `paper`; `sins simulate` writes the one it used beside the data).
    #[arg(long, default_value = "paper", value_name = "paper|ideal|FILE.json")]
    pub scenario: String,
    /// Synchronised samples over the run's 105.9 min (2 to 10 000 000; the paper's 63 551).
    #[arg(long, default_value_t = PAPER_SAMPLES as IntArg, allow_hyphen_values = true)]
    pub samples: IntArg,
    /// The same as --samples (its name in earlier versions of `sins reproduce`).
    #[arg(
        long,
        allow_hyphen_values = true,
        conflicts_with = "samples",
        hide = true
    )]
    pub rows: Option<IntArg>,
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
        let samples = match self.rows {
            Some(rows) => count("--rows", rows, 2..=MAX_SAMPLES)?,
            None => count("--samples", self.samples, 2..=MAX_SAMPLES)?,
        };
        let seed = count("--seed", self.seed, 0..=u64::MAX)? as u64;
        let (mut scenario, name) = match self.scenario.as_str() {
            "paper" => (Scenario::paper(), "paper".to_owned()),
            "ideal" => (Scenario::ideal(), "ideal".to_owned()),
            path => (Scenario::from_path(path.as_ref())?, format!("file {path}")),
        };
        scenario.trajectory.samples = samples;
        scenario.validate()?;
        Ok((scenario, name, seed))
    }

    /// Simulates the scenario, showing a progress bar when stderr is a terminal.
    ///
    /// # Errors
    /// As [`SimulationArgs::scenario`], and what the simulator refuses.
    pub fn simulate(&self) -> Result<Run, CliError> {
        let (scenario, name, seed) = self.scenario()?;
        let simulator = Simulator::new(&scenario, seed)?;
        let bar = progress_bar(simulator.len() as u64, "simulating frames");
        let clock = Instant::now();
        let simulation = simulator.simulate_with_progress(|done, _| {
            if let Some(b) = &bar {
                b.set_position(done as u64);
            }
        })?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        Ok(Run {
            scenario,
            name,
            simulation,
            seconds: clock.elapsed().as_secs_f64(),
        })
    }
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
    /// Wall time of the simulation.
    pub seconds: f64,
}

impl Run {
    /// One line per fact a reader needs: frames, estimates, missing frames by reason, time.
    pub fn summary(&self) -> String {
        let frames = self.simulation.frames.len();
        let estimated = self.simulation.rows().count();
        let missing: Vec<String> = self
            .simulation
            .missing_counts()
            .iter()
            .map(|(kind, n)| format!("{n} {kind}"))
            .collect();
        format!(
            "simulated the {} scenario, seed {}: {frames} frames in {:.2} s, {estimated} with a \
             camera estimate{}\n",
            self.name,
            self.simulation.seed,
            self.seconds,
            if missing.is_empty() {
                String::new()
            } else {
                format!(" (missing: {})", missing.join(", "))
            }
        )
    }
}

/// A progress bar on stderr for `total` steps, or `None` when stderr is not a terminal (piped
/// output stays clean).
pub fn progress_bar(total: u64, message: &'static str) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(total).with_message(message);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({per_sec}, {eta} left)")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(Duration::from_millis(200));
    Some(bar)
}
