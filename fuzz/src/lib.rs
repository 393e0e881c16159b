//! # sins-fuzz
//!
//! Seeded fuzzing of every surface a user can feed, on the stable toolchain: the CSV table
//! reader, the model, camera and PnP-case JSON readers, fitting on arbitrary numbers, and PnP on
//! arbitrary geometry (degenerate, near-planar, behind the camera, huge and tiny scales).
//!
//! The property every [`Target`] checks: **no panic, no abort, no hang; an error or a finite
//! result.** A target returns [`Verdict::Rejected`] for an input the toolkit refused with an
//! error and [`Verdict::Accepted`] for one it processed, after checking that what it produced is
//! finite; anything else is a [`Finding`].
//!
//! Inputs are generated deterministically: input `i` of a run with seed `s` is a mutation of one
//! of the target's seed inputs by a generator seeded with `(s, i)` ([`mutate::input`]), so a
//! finding is reproduced by its seed and index alone, and runs split into ranges give the same
//! inputs as one run.
//!
//! The `sins-fuzz` binary runs targets in worker processes so that an abort or a hang is caught
//! too and narrowed down to the input that caused it; `tests/smoke.rs` runs every target for a
//! few thousand inputs in CI.

#![warn(missing_docs)]

pub mod mutate;
pub mod run;
pub mod targets;

/// What a target made of one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Refused with an error (the message is not kept: most inputs are garbage).
    Rejected,
    /// Processed, and every number produced was finite.
    Accepted,
}

/// One input surface under test.
pub trait Target: Sync {
    /// The target's name on the command line, e.g. `csv`.
    fn name(&self) -> &'static str;

    /// Valid or nearly valid inputs the mutator starts from: the closer to real files, the
    /// deeper the mutations reach.
    fn seeds(&self) -> Vec<Vec<u8>>;

    /// Feeds one input to the toolkit.
    ///
    /// # Errors
    /// A description of the violated property (a NaN or infinite result, a round trip that
    /// changed the value); panics are caught by the runner.
    fn run(&self, input: &[u8]) -> Result<Verdict, String>;
}

/// An input that broke the property.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finding {
    /// The target's name.
    pub target: &'static str,
    /// The input's index in the run (reproduce it with the run's seed).
    pub index: u64,
    /// What went wrong: a panic message, a violated property, a time limit.
    pub what: String,
    /// The input itself.
    pub input: Vec<u8>,
}

/// A target that misbehaves on purpose, to test the runner: it aborts the process on the
/// input `abort`, hangs for a minute on `hang`, and accepts everything else. Never part of
/// [`all_targets`]; `sins-fuzz selftest` runs it.
pub struct SelfTest;

impl Target for SelfTest {
    fn name(&self) -> &'static str {
        "selftest"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        vec![b"ok".to_vec(), b"abort".to_vec(), b"hang".to_vec()]
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        match input {
            b"abort" => std::process::abort(),
            b"hang" => {
                std::thread::sleep(std::time::Duration::from_secs(60));
                Ok(Verdict::Accepted)
            }
            _ => Ok(Verdict::Accepted),
        }
    }
}

/// Every target, in the order the runner lists them.
pub fn all_targets() -> Vec<Box<dyn Target>> {
    vec![
        Box::new(targets::CsvTable),
        Box::new(targets::ModelJson),
        Box::new(targets::CameraJson),
        Box::new(targets::PnpCases),
        Box::new(targets::PnpGeometry),
        Box::new(targets::Fit),
        Box::new(targets::Spec),
    ]
}
