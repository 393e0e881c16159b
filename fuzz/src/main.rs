//! `sins-fuzz`: run the fuzz targets in worker processes, so that panics, aborts, crashes and
//! hangs are all caught and each narrowed down to the input that caused it.
//!
//! ```text
//! cargo run --release -p sins-fuzz -- --iterations 1000000          # every target
//! cargo run --release -p sins-fuzz -- csv model --seconds 60 --seed 7
//! ```
//!
//! The supervisor cuts each target's inputs into chunks and runs every chunk in a worker (this
//! same binary with `--worker`), two at a time. A worker reports its progress every
//! [`PROGRESS_EVERY`] inputs and its tally at the end. A worker that dies or stops reporting is
//! rerun from its last report with every input traced, which names the input that killed it;
//! the run then goes on after that input. Findings are written to `--findings DIR` (the input
//! as `<target>-<seed>-<index>.bin`, what happened beside it as `.txt`), and the exit status is
//! 1 when there is any.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::Parser;
use sins_fuzz::run::{Stats, run_range};
use sins_fuzz::{Finding, Target, all_targets, mutate};

/// A worker reports its position this often, in inputs…
const PROGRESS_EVERY: u64 = 1000;

/// …and in time.
const REPORT_INTERVAL: Duration = Duration::from_secs(1);

/// Inputs per worker process.
const CHUNK: u64 = 50_000;

#[derive(Parser, Debug)]
#[command(
    name = "sins-fuzz",
    about = "Fuzz every input surface of sins: no panic, no abort, no hang; an error or a finite result"
)]
struct Args {
    /// Targets to run (default: all). `--list` names them.
    targets: Vec<String>,
    /// Inputs per target.
    #[arg(long, default_value_t = 100_000)]
    iterations: u64,
    /// Stop each target after this many seconds, whatever --iterations says.
    #[arg(long)]
    seconds: Option<f64>,
    /// Seed of the input generator: the same seed gives the same inputs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// First input index (to resume, or to reproduce one input with --iterations 1).
    #[arg(long, default_value_t = 0)]
    start: u64,
    /// An input slower than this is a finding.
    #[arg(long, default_value_t = 2000)]
    time_limit_ms: u64,
    /// Where findings are written.
    #[arg(long, default_value = "fuzz-findings")]
    findings: PathBuf,
    /// Worker processes at a time.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// List the targets and exit.
    #[arg(long)]
    list: bool,
    /// Internal: run one chunk in this process and report on stdout.
    #[arg(long, hide = true)]
    worker: bool,
    /// Internal: with --worker, report every input before running it.
    #[arg(long, hide = true)]
    trace: bool,
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let targets = all_targets();
    let selftest: Box<dyn Target> = Box::new(sins_fuzz::SelfTest);
    if args.list {
        for t in &targets {
            println!("{}", t.name());
        }
        return std::process::ExitCode::SUCCESS;
    }
    let chosen: Vec<&dyn Target> = if args.targets.is_empty() {
        targets.iter().map(AsRef::as_ref).collect()
    } else {
        let mut chosen = Vec::new();
        for name in &args.targets {
            match targets
                .iter()
                .chain(std::iter::once(&selftest))
                .find(|t| t.name() == name)
            {
                Some(t) => chosen.push(t.as_ref()),
                None => {
                    eprintln!("error: no target {name:?}; --list names them");
                    return std::process::ExitCode::from(2);
                }
            }
        }
        chosen
    };
    if args.worker {
        return match chosen.as_slice() {
            [t] => worker(*t, &args),
            _ => std::process::ExitCode::from(2),
        };
    }
    let mut any = false;
    for target in chosen {
        let clock = Instant::now();
        let stats = supervise(target, &args);
        let secs = clock.elapsed().as_secs_f64();
        println!(
            "{:<13} {:>9} inputs in {:>7.1} s ({:>7.0}/s): {} accepted, {} rejected, slowest {:.1} ms, {} finding(s)",
            target.name(),
            stats.executions,
            secs,
            stats.executions as f64 / secs.max(1e-9),
            stats.accepted,
            stats.rejected,
            stats.slowest.as_secs_f64() * 1e3,
            stats.findings.len()
        );
        for f in &stats.findings {
            any = true;
            match save(&args, f) {
                Ok(path) => println!("  input {}: {} ({})", f.index, f.what, path.display()),
                Err(e) => println!("  input {}: {} (not saved: {e})", f.index, f.what),
            }
        }
    }
    if any {
        std::process::ExitCode::FAILURE
    } else {
        std::process::ExitCode::SUCCESS
    }
}

/// A worker: runs `--start .. --start + --iterations` in-process and reports on stdout: each
/// finding as it happens, its position with the tally so far (`at <index> <executions>
/// <accepted> <rejected> <slowest µs>`), and the final tally (`done …`). If it dies, the
/// supervisor keeps what the last report said.
fn worker(target: &dyn Target, args: &Args) -> std::process::ExitCode {
    let out = std::io::stdout();
    let end = args.start.saturating_add(args.iterations);
    let mut last_report = Instant::now();
    let mut reported_findings = 0;
    let tally = |s: &Stats| {
        format!(
            "{} {} {} {}",
            s.executions,
            s.accepted,
            s.rejected,
            s.slowest.as_micros()
        )
    };
    let stats = run_range(
        target,
        args.seed,
        args.start..end,
        Duration::from_millis(args.time_limit_ms),
        None,
        |i, stats| {
            let mut o = out.lock();
            for f in &stats.findings[reported_findings..] {
                let _ = writeln!(o, "finding {} {}", f.index, f.what.replace('\n', " "));
            }
            reported_findings = stats.findings.len();
            // Every input when tracing; else the first, then by count, and at least once a
            // second so that a slow target is not mistaken for a hung one.
            if args.trace
                || i == args.start
                || i % PROGRESS_EVERY == 0
                || last_report.elapsed() > REPORT_INTERVAL
            {
                last_report = Instant::now();
                let _ = writeln!(o, "at {i} {}", tally(stats));
            }
            let _ = o.flush();
        },
    );
    let mut o = out.lock();
    for f in &stats.findings[reported_findings..] {
        let _ = writeln!(o, "finding {} {}", f.index, f.what.replace('\n', " "));
    }
    let _ = writeln!(o, "done {}", tally(&stats));
    std::process::ExitCode::SUCCESS
}

/// Runs a target's inputs in chunks, `--jobs` workers at a time, and collects their tallies.
fn supervise(target: &dyn Target, args: &Args) -> Stats {
    let end = args.start.saturating_add(args.iterations);
    let mut chunks: VecDeque<(u64, u64)> = (args.start..end)
        .step_by(CHUNK as usize)
        .map(|a| (a, (a + CHUNK).min(end)))
        .collect();
    let budget = args.seconds.map(Duration::from_secs_f64);
    let started = Instant::now();
    let mut total = Stats::default();
    while !chunks.is_empty() {
        if budget.is_some_and(|b| started.elapsed() >= b) {
            break;
        }
        let batch: Vec<(u64, u64)> = (0..args.jobs.max(1))
            .filter_map(|_| chunks.pop_front())
            .collect();
        let remaining = budget.map(|b| b.saturating_sub(started.elapsed()));
        let results: Vec<Stats> = std::thread::scope(|s| {
            let handles: Vec<_> = batch
                .iter()
                .map(|&(a, b)| s.spawn(move || run_chunk(target, args, a, b, remaining)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_default())
                .collect()
        });
        for r in results {
            total.merge(r);
        }
    }
    total
}

/// Runs inputs `a..b` in workers until all are done: a worker that dies or hangs is rerun
/// traced from its last report, which names the input to blame; the chunk resumes after it.
fn run_chunk(target: &dyn Target, args: &Args, a: u64, b: u64, budget: Option<Duration>) -> Stats {
    let seeds = target.seeds();
    let mut total = Stats::default();
    let mut from = a;
    let started = Instant::now();
    while from < b {
        if budget.is_some_and(|t| started.elapsed() >= t) {
            break;
        }
        let run = spawn_worker(target.name(), args, from, b, false);
        let (Some(failure), Some(last)) = (run.failure.clone(), run.last_seen) else {
            total.merge(run.stats);
            break;
        };
        // The inputs before its last report are accounted for; trace from there to find the
        // one to blame.
        total.merge(run.stats);
        let traced = spawn_worker(target.name(), args, last, b, true);
        total.merge(traced.stats);
        let (Some(_), Some(culprit)) = (traced.failure, traced.last_seen) else {
            // It passed when traced (a flaky failure): all of it has been counted.
            break;
        };
        total.findings.push(Finding {
            target: target.name(),
            index: culprit,
            what: failure,
            input: mutate::input(&seeds, args.seed, culprit),
        });
        total.executions += 1;
        from = culprit + 1;
    }
    total
}

/// What a worker process told us.
struct WorkerReport {
    /// Its tally: complete when it finished, up to its last report when it did not.
    stats: Stats,
    /// The last input index it reported (about to run it).
    last_seen: Option<u64>,
    /// Why it ended abnormally, if it did.
    failure: Option<String>,
}

fn spawn_worker(name: &'static str, args: &Args, from: u64, to: u64, trace: bool) -> WorkerReport {
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("sins-fuzz"));
    let mut cmd = Command::new(exe);
    cmd.args([
        "--worker",
        name,
        "--seed",
        &args.seed.to_string(),
        "--start",
        &from.to_string(),
        "--iterations",
        &(to - from).to_string(),
        "--time-limit-ms",
        &args.time_limit_ms.to_string(),
    ]);
    if trace {
        cmd.arg("--trace");
    }
    let mut report = WorkerReport {
        stats: Stats::default(),
        last_seen: None,
        failure: None,
    };
    let child = cmd.stdout(Stdio::piped()).stderr(Stdio::null()).spawn();
    let Ok(mut child) = child else {
        report.failure = Some("could not start a worker".into());
        return report;
    };
    let Some(stdout) = child.stdout.take() else {
        report.failure = Some("worker without stdout".into());
        return report;
    };
    // Lines arrive through a channel so that silence can be timed: a worker that reports
    // nothing for this long is hung.
    let silence =
        Duration::from_millis(args.time_limit_ms.saturating_mul(5)).max(Duration::from_secs(2));
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut tally = Stats::default();
    let mut done = false;
    loop {
        match rx.recv_timeout(silence) {
            Ok(line) => done |= parse_line(name, &line, &mut report, &mut tally),
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let _ = child.kill();
                report.failure = Some(format!("hang: no progress for {silence:?}"));
                break;
            }
        }
    }
    let status = wait(&mut child);
    if report.failure.is_none() && !done {
        report.failure = Some(format!("the worker died ({status})"));
    }
    let findings = std::mem::take(&mut report.stats.findings);
    report.stats = tally;
    report.stats.findings = findings;
    report
}

/// Reads one report line: findings into `report`, the latest tally into `tally`; `true` for
/// the final tally.
fn parse_line(
    name: &'static str,
    line: &str,
    report: &mut WorkerReport,
    tally: &mut Stats,
) -> bool {
    let (kind, rest) = line.split_once(' ').unwrap_or((line, ""));
    let numbers =
        |text: &str| -> Vec<u64> { text.split(' ').filter_map(|w| w.parse().ok()).collect() };
    let mut read_tally = |n: &[u64]| {
        if let [executions, accepted, rejected, slowest_us] = *n {
            tally.executions = executions;
            tally.accepted = accepted;
            tally.rejected = rejected;
            tally.slowest = Duration::from_micros(slowest_us);
        }
    };
    match kind {
        "at" => {
            let n = numbers(rest);
            report.last_seen = n.first().copied();
            read_tally(&n[1.min(n.len())..]);
            false
        }
        "finding" => {
            if let Some((index, what)) = rest.split_once(' ')
                && let Ok(index) = index.parse()
            {
                report.stats.findings.push(Finding {
                    target: name,
                    index,
                    what: what.to_owned(),
                    input: Vec::new(),
                });
            }
            false
        }
        "done" => {
            read_tally(&numbers(rest));
            true
        }
        _ => false,
    }
}

fn wait(child: &mut Child) -> String {
    match child.wait() {
        Ok(s) => s.to_string(),
        Err(e) => format!("cannot wait: {e}"),
    }
}

/// Writes a finding's input and description; the input is regenerated from its index when the
/// worker only reported the index.
fn save(args: &Args, f: &Finding) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(&args.findings)?;
    let stem = format!("{}-{}-{}", f.target, args.seed, f.index);
    let input = if f.input.is_empty() {
        all_targets()
            .into_iter()
            .chain(std::iter::once(
                Box::new(sins_fuzz::SelfTest) as Box<dyn Target>
            ))
            .find(|t| t.name() == f.target)
            .map(|t| mutate::input(&t.seeds(), args.seed, f.index))
            .unwrap_or_default()
    } else {
        f.input.clone()
    };
    let bin = args.findings.join(format!("{stem}.bin"));
    std::fs::write(&bin, &input)?;
    std::fs::write(
        args.findings.join(format!("{stem}.txt")),
        format!(
            "target {}\nseed {}\nindex {}\n{}\nreproduce: sins-fuzz {} --seed {} --start {} --iterations 1\n",
            f.target, args.seed, f.index, f.what, f.target, args.seed, f.index
        ),
    )?;
    Ok(bin)
}
