//! The `sins-fuzz` binary catches what an in-process loop cannot: an input that aborts the
//! process or hangs it. Its `selftest` target aborts on `abort` and hangs on `hang`; the run
//! must name exactly those inputs and go on past them.

use std::process::Command;

use sins_fuzz::{SelfTest, Target, mutate};

#[test]
fn aborts_and_hangs_are_found_and_named() {
    let seeds = SelfTest.seeds();
    let n = 120;
    let expected = |seed: u64, what: &[u8]| -> Vec<u64> {
        (0..n)
            .filter(|&i| mutate::input(&seeds, seed, i) == what)
            .collect()
    };
    // A seed whose first inputs hold at least one of each (found by the deterministic
    // generator itself, so the test does not depend on luck).
    let seed = (0..10_000u64)
        .find(|&s| {
            let (a, h) = (expected(s, b"abort"), expected(s, b"hang"));
            !a.is_empty() && h.len() == 1
        })
        .expect("a seed with both");
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sins-fuzz"))
        .args([
            "selftest",
            "--seed",
            &seed.to_string(),
            "--iterations",
            &n.to_string(),
            "--time-limit-ms",
            "200",
            "--findings",
            dir.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    let mut found: Vec<(u64, String)> = text
        .lines()
        .filter_map(|l| {
            let rest = l.trim().strip_prefix("input ")?;
            let (index, what) = rest.split_once(": ")?;
            Some((index.parse().ok()?, what.to_owned()))
        })
        .collect();
    found.sort();
    let mut want: Vec<u64> = expected(seed, b"abort");
    want.extend(expected(seed, b"hang"));
    want.sort();
    assert_eq!(
        found.iter().map(|f| f.0).collect::<Vec<_>>(),
        want,
        "{text}"
    );
    for (index, what) in &found {
        let hang = expected(seed, b"hang").contains(index);
        assert!(
            what.contains(if hang { "hang" } else { "died" }),
            "{index}: {what}"
        );
        // The input is saved for reproduction.
        let saved = dir.path().join(format!("selftest-{seed}-{index}.bin"));
        assert_eq!(
            std::fs::read(saved).unwrap(),
            if hang {
                b"hang".to_vec()
            } else {
                b"abort".to_vec()
            }
        );
    }
    // Every other input ran.
    assert!(text.contains(&format!("{n} inputs")), "{text}");
}
