//! Helpers shared by the integration tests that run the `sins` binary.

#![allow(dead_code)] // each test file uses its own subset

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `sins` binary built for these tests.
pub fn sins(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(args)
        .output()
        .expect("the sins binary runs")
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The process's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts a run succeeded, showing its standard error if not.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Reads a JSON file the binary wrote.
pub fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("output exists")).expect("valid JSON")
}

/// Asserts that a run failed cleanly: non-zero exit, no panic, every `needle` in its standard
/// error, and no file at `out`.
pub fn fails(args: &[&str], out: &Path, needles: &[&str]) {
    let o = sins(args);
    let err = stderr(&o);
    assert!(!o.status.success(), "expected failure for {args:?}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks {n:?}: {err}");
    }
    assert!(!out.exists(), "{args:?} left an output file");
}
