//! What a user sees: `fit.seconds` of `sins fit` in fresh processes, not criterion's warm loop.
//!
//! A fresh process runs the same normal equations and solve more slowly than a warm loop (cold
//! code, caches and predictors, a pool whose second worker has just started), and it is the
//! figure `sins fit` reports, so it is measured here as a user gets it: each run is a new
//! process of the release binary on the paper's simulated data (63 551 samples, seed 1: the CSV
//! `sins simulate --samples 63551 --seed 1` writes), and its model's `fit.seconds` and
//! `fit.prepare_seconds` are read back. Configurations, both on the first 70 % of the rows:
//! - `stlsq`: the paper's (degree 2, λ = 0.001);
//! - `lasso`: `--solver lasso --alpha 0.00169 --normalize rms`.
//!
//! The host's other tenants move these figures by tens of per cent from one minute to the next,
//! so the runs are interleaved — configuration by configuration and, with
//! `SINS_FRESH_BASELINE=/path/to/another/sins`, binary by binary — and a lever is judged by the
//! two binaries' medians in the same minutes. Printed per configuration and binary: the median,
//! the quartiles, min and max of `fit.seconds`, the median `prepare_seconds` and wall time, and
//! the largest peak RSS of any run (Linux).
//!
//! With `SINS_FRESH_PYTHON=/path/to/python` (a Python with PySINDy), PySINDy's STLSQ runs on
//! the same rows after ours (`benches/reference/pysindy_stlsq.py`), and the ratio of the two
//! medians is printed: the "100× PySINDy, measured in one run".
//!
//! Run: `cargo bench --bench fresh_fit` (`SINS_FRESH_RUNS` runs of each, default 40). Under
//! `cargo test --benches` it makes 2 runs of each, as a check that it works.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use pose_vision::experiment::{Scenario, simulate};
use sins::experiment::{PAPER_SAMPLES, to_csv};

/// The paper's inputs and targets, as `sins fit` names them.
const INPUTS: &str = "x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw";
const TARGETS: &str = "y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw";

/// The configurations timed: a name and the arguments added to the paper's `sins fit`.
const CONFIGURATIONS: [(&str, &[&str]); 2] = [
    ("stlsq", &[]),
    (
        "lasso",
        &[
            "--solver",
            "lasso",
            "--alpha",
            "0.00169",
            "--normalize",
            "rms",
        ],
    ),
];

/// What one fresh run reported.
struct Run {
    fit_seconds: f64,
    prepare_seconds: f64,
    wall_seconds: f64,
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` does not.
    let benching = std::env::args().any(|a| a == "--bench");
    let runs = if benching {
        std::env::var("SINS_FRESH_RUNS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(40)
    } else {
        2
    };
    let mut binaries = vec![("this build", PathBuf::from(env!("CARGO_BIN_EXE_sins")))];
    if let Some(other) = std::env::var_os("SINS_FRESH_BASELINE") {
        binaries.push(("baseline", PathBuf::from(other)));
    }
    let dir = tempfile::tempdir().expect("a temporary directory");
    let data = dir.path().join("poses.csv");
    // Simulated here rather than by `sins simulate`, so that the peak RSS is the fits' alone.
    let simulation = simulate(&Scenario::paper(), PAPER_SAMPLES, 1).expect("the paper's run");
    std::fs::write(&data, to_csv(&simulation).expect("as CSV")).expect("data written");

    let mut results: Vec<Vec<Run>> = (0..binaries.len() * CONFIGURATIONS.len())
        .map(|_| Vec::with_capacity(runs))
        .collect();
    for run in 0..runs {
        // Every other round the binaries take turns in reverse, so that neither is always first.
        let mut order: Vec<usize> = (0..binaries.len()).collect();
        if run % 2 == 1 {
            order.reverse();
        }
        for b in order {
            let binary = &binaries[b].1;
            for (c, (name, extra)) in CONFIGURATIONS.iter().enumerate() {
                let model = dir.path().join(format!("model-{b}-{name}.json"));
                results[b * CONFIGURATIONS.len() + c].push(fit(binary, &data, extra, &model));
            }
        }
    }

    println!(
        "sins fit in fresh processes, {runs} runs each, 44 485 training rows × 28 terms × 6 targets"
    );
    println!(
        "{:<11} {:<10} {:>8} {:>16} {:>8} {:>8} {:>10} {:>9}",
        "binary", "solver", "median", "quartiles", "min", "max", "prepare", "wall"
    );
    for (b, (label, _)) in binaries.iter().enumerate() {
        for (c, (name, _)) in CONFIGURATIONS.iter().enumerate() {
            let runs = &results[b * CONFIGURATIONS.len() + c];
            let fit = sorted_ms(runs, |r| r.fit_seconds);
            println!(
                "{label:<11} {name:<10} {:>6.3}ms {:>7.3}–{:<6.3}ms {:>6.3}ms {:>6.3}ms {:>8.2}ms {:>7.1}ms",
                quantile(&fit, 0.5),
                quantile(&fit, 0.25),
                quantile(&fit, 0.75),
                fit[0],
                fit[fit.len() - 1],
                quantile(&sorted_ms(runs, |r| r.prepare_seconds), 0.5),
                quantile(&sorted_ms(runs, |r| r.wall_seconds), 0.5),
            );
        }
    }
    if let Some(kib) = peak_rss_of_children_kib() {
        println!(
            "largest peak RSS of a run: {:.1} MB",
            kib as f64 * 1024.0 / 1e6
        );
    }
    if let Some(python) = std::env::var_os("SINS_FRESH_PYTHON") {
        let ours = quantile(&sorted_ms(&results[0], |r| r.fit_seconds), 0.5);
        pysindy(Path::new(&python), &data, runs.min(10), ours);
    }
}

/// PySINDy's STLSQ on the same rows (`benches/reference/pysindy_stlsq.py`, one BLAS thread),
/// and how many times our median `fit.seconds` (`ours`, ms) its median is.
fn pysindy(python: &Path, data: &Path, runs: usize, ours: f64) {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/reference/pysindy_stlsq.py"
    );
    let output = Command::new(python)
        .arg(script)
        .arg(data)
        .arg(runs.to_string())
        .envs([("OMP_NUM_THREADS", "1"), ("OPENBLAS_NUM_THREADS", "1")])
        .output()
        .expect("python runs");
    let text = String::from_utf8_lossy(&output.stdout);
    let median = text
        .split_whitespace()
        .skip_while(|w| *w != "median")
        .nth(1)
        .and_then(|v| v.parse::<f64>().ok());
    match median {
        Some(median) if output.status.success() => println!(
            "PySINDy STLSQ (library + fit, {runs} runs, one BLAS thread): {} -> {:.0}x our median",
            text.trim(),
            median / ours
        ),
        _ => println!(
            "PySINDy did not run: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        ),
    }
}

/// One fresh `sins fit` of the paper's configuration plus `extra`, its model written to
/// `model` and read back.
fn fit(binary: &Path, data: &Path, extra: &[&str], model: &Path) -> Run {
    let start = Instant::now();
    let output = Command::new(binary)
        .arg("fit")
        .arg("--data")
        .arg(data)
        .args([
            "--inputs",
            INPUTS,
            "--targets",
            TARGETS,
            "--train-fraction",
            "0.7",
        ])
        .args(extra)
        .arg("--out")
        .arg(model)
        .output()
        .expect("sins fit runs");
    let wall_seconds = start.elapsed().as_secs_f64();
    assert!(
        output.status.success(),
        "sins fit failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(model).expect("the model is written"))
            .expect("the model is JSON");
    let seconds = |key: &str| {
        json["fit"][key]
            .as_f64()
            .unwrap_or_else(|| panic!("the model has fit.{key}"))
    };
    Run {
        fit_seconds: seconds("seconds"),
        prepare_seconds: seconds("prepare_seconds"),
        wall_seconds,
    }
}

/// One figure of every run, in ms, sorted.
fn sorted_ms(runs: &[Run], figure: fn(&Run) -> f64) -> Vec<f64> {
    let mut ms: Vec<f64> = runs.iter().map(|r| figure(r) * 1e3).collect();
    ms.sort_by(f64::total_cmp);
    ms
}

/// The `q` quantile of sorted `values`, linearly interpolated.
fn quantile(values: &[f64], q: f64) -> f64 {
    let at = q * (values.len() - 1) as f64;
    let (low, high) = (at.floor() as usize, at.ceil() as usize);
    values[low] + (values[high] - values[low]) * (at - low as f64)
}

/// The largest peak resident set of the child processes waited for, in KiB (Linux).
#[cfg(target_os = "linux")]
fn peak_rss_of_children_kib() -> Option<i64> {
    // SAFETY: `getrusage` writes the struct it is given and nothing else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: a valid pointer to a `rusage`.
    let ok = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) } == 0;
    ok.then_some(usage.ru_maxrss)
}

#[cfg(not(target_os = "linux"))]
fn peak_rss_of_children_kib() -> Option<i64> {
    None
}
