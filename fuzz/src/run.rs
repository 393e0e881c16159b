//! The in-process loop: generate, run, catch panics, time, tally.

use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use crate::{Finding, Target, Verdict, mutate};

/// What a range of inputs gave.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    /// Inputs run.
    pub executions: u64,
    /// Inputs processed with finite results.
    pub accepted: u64,
    /// Inputs refused with an error.
    pub rejected: u64,
    /// Inputs that broke the property.
    pub findings: Vec<Finding>,
    /// The longest single input.
    pub slowest: Duration,
}

impl Stats {
    /// Adds another range's tally.
    pub fn merge(&mut self, other: Stats) {
        self.executions += other.executions;
        self.accepted += other.accepted;
        self.rejected += other.rejected;
        self.findings.extend(other.findings);
        self.slowest = self.slowest.max(other.slowest);
    }
}

/// Runs inputs `range` of `target` with `seed`, stopping early once `budget` has elapsed.
/// An input slower than `time_limit` is a finding (a hang in the making), as is a panic or a
/// violated property. `on_input` is called with each index before it runs and the tally of the
/// inputs before it (the worker reports progress, and findings as they come, through it).
///
/// Panics inside the target are caught; the process's panic hook is silenced meanwhile, so a
/// million garbage inputs do not print a million messages.
pub fn run_range(
    target: &dyn Target,
    seed: u64,
    range: Range<u64>,
    time_limit: Duration,
    budget: Option<Duration>,
    mut on_input: impl FnMut(u64, &Stats),
) -> Stats {
    let seeds = target.seeds();
    let mut stats = Stats::default();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let started = Instant::now();
    for index in range {
        if budget.is_some_and(|b| started.elapsed() >= b) {
            break;
        }
        on_input(index, &stats);
        let input = mutate::input(&seeds, seed, index);
        let clock = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| target.run(&input)));
        let took = clock.elapsed();
        stats.executions += 1;
        stats.slowest = stats.slowest.max(took);
        let problem = match outcome {
            Ok(Ok(Verdict::Accepted)) => {
                stats.accepted += 1;
                None
            }
            Ok(Ok(Verdict::Rejected)) => {
                stats.rejected += 1;
                None
            }
            Ok(Err(violation)) => Some(violation),
            Err(payload) => Some(format!("panic: {}", panic_message(payload.as_ref()))),
        };
        let problem = problem.or_else(|| {
            (took > time_limit).then(|| format!("took {took:?}, over the {time_limit:?} limit"))
        });
        if let Some(what) = problem {
            stats.findings.push(Finding {
                target: target.name(),
                index,
                what,
                input,
            });
        }
    }
    std::panic::set_hook(hook);
    stats
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A target with known bugs: panics on `!`, loops on `~`, returns NaN on `?`.
    struct Buggy;

    impl Target for Buggy {
        fn name(&self) -> &'static str {
            "buggy"
        }
        fn seeds(&self) -> Vec<Vec<u8>> {
            vec![b"!".to_vec(), b"?".to_vec(), b"~".to_vec(), b"ok".to_vec()]
        }
        fn run(&self, input: &[u8]) -> Result<Verdict, String> {
            match input {
                b"!" => panic!("bang"),
                b"?" => Err("NaN accepted".into()),
                b"~" => {
                    std::thread::sleep(Duration::from_millis(30));
                    Ok(Verdict::Accepted)
                }
                b"ok" => Ok(Verdict::Accepted),
                _ => Ok(Verdict::Rejected),
            }
        }
    }

    #[test]
    fn panics_violations_and_slow_inputs_are_findings() {
        let stats = run_range(
            &Buggy,
            1,
            0..400,
            Duration::from_millis(10),
            None,
            |_, _| {},
        );
        assert_eq!(stats.executions, 400);
        let kinds = |needle: &str| {
            stats
                .findings
                .iter()
                .filter(|f| f.what.contains(needle))
                .count()
        };
        // Unmutated seeds come through about 1 time in 32, each seed a quarter of those.
        assert!(kinds("panic: bang") > 0, "{:?}", stats.findings);
        assert!(kinds("NaN accepted") > 0);
        assert!(kinds("over the") > 0);
        assert_eq!(
            stats.accepted + stats.rejected + stats.findings.len() as u64,
            400 + kinds("over the") as u64
        );
        // A finding is reproduced by its index.
        let f = &stats.findings[0];
        assert_eq!(mutate::input(&Buggy.seeds(), 1, f.index), f.input);
    }
}
