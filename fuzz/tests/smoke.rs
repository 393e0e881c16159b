//! A few seconds of every fuzz target, as CI runs them: no panic, no hang, an error or a
//! finite result for every input. The full runs (10⁶ inputs per target) go through the
//! `sins-fuzz` binary; see the README.

use std::time::Duration;

use sins_fuzz::all_targets;
use sins_fuzz::run::run_range;

/// Inputs per target, and the time after which a target stops anyway (on a slow machine).
const INPUTS: u64 = 20_000;
const BUDGET: Duration = Duration::from_secs(5);

#[test]
fn the_library_spec_is_a_target() {
    let names: Vec<&str> = all_targets().iter().map(|t| t.name()).collect();
    assert!(names.contains(&"spec"), "{names:?}");
}

#[test]
fn every_target_survives_its_smoke_run() {
    let mut report = Vec::new();
    for target in all_targets() {
        let stats = run_range(
            target.as_ref(),
            20261216,
            0..INPUTS,
            Duration::from_secs(2),
            Some(BUDGET),
            |_, _| {},
        );
        assert!(
            stats.executions > 100,
            "{}: only {} inputs",
            target.name(),
            stats.executions
        );
        // The seeds are valid files: some inputs must get through, or the target tests nothing.
        assert!(stats.accepted > 0, "{}: nothing accepted", target.name());
        assert!(
            stats.findings.is_empty(),
            "{}: {} finding(s), first: input {} {:?}: {}",
            target.name(),
            stats.findings.len(),
            stats.findings[0].index,
            String::from_utf8_lossy(
                &stats.findings[0].input[..stats.findings[0].input.len().min(200)]
            ),
            stats.findings[0].what
        );
        report.push(format!(
            "{}: {} inputs, {} accepted, {} rejected",
            target.name(),
            stats.executions,
            stats.accepted,
            stats.rejected
        ));
    }
    println!("{}", report.join("\n"));
}
