//! The error budget: which source makes which error. Each error source is switched on alone
//! (every other off, [`ErrorSources::only`](super::errors::ErrorSources::only)) and the
//! camera's error measured on the same run, seed and detector.
//!
//! The effects do not add up to the whole scenario's: absolute errors of different sources
//! partly cancel, and some need another to show at all — a pose flip needs corner noise to
//! leave a second minimum, since noise-free corners tell the two apart.

use serde::Serialize;

use super::errors::Source;
use super::scenario::Scenario;
use super::simulate::simulate;
use super::stats::AxisErrors;
use crate::error::Result;

/// One source's effect alone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SourceEffect {
    /// The source.
    pub source: Source,
    /// The camera's error with only this source on, over every frame with an estimate.
    pub errors: AxisErrors,
    /// Frames without an estimate.
    pub missing: usize,
}

/// Every source of `scenario` alone ([`Source::ALL`] order), each on `samples` synchronised
/// samples with `seed`.
///
/// # Errors
/// As [`simulate`]: an invalid scenario, naming the field.
pub fn source_effects(scenario: &Scenario, samples: usize, seed: u64) -> Result<Vec<SourceEffect>> {
    Source::ALL
        .iter()
        .map(|&source| {
            let alone = Scenario {
                errors: scenario.errors.only(source),
                ..scenario.clone()
            };
            let sim = simulate(&alone, samples, seed)?;
            Ok(SourceEffect {
                source,
                errors: sim.errors(),
                missing: sim.frames.len() - sim.rows().count(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_source_shows_on_its_own_axes() {
        let effects = source_effects(&Scenario::paper(), 300, 4).unwrap();
        assert_eq!(effects.len(), Source::ALL.len());
        let of = |s: Source| effects.iter().find(|e| e.source == s).unwrap().errors;
        // A focal-length error is a depth error; a principal-point error a lateral one.
        let focal = of(Source::FocalLength);
        assert!(
            focal.mae[2] > 5.0 * focal.mae[0].max(focal.mae[1]),
            "{focal:?}"
        );
        let pp = of(Source::PrincipalPoint);
        assert!(pp.mae[0] > 3.0 * pp.mae[2], "{pp:?}");
        // A target↔probe rotation is an orientation bias of its size (1.4°).
        let probe = of(Source::ProbeRegistration);
        let angle = probe.mae[3..].iter().map(|a| a * a).sum::<f64>().sqrt();
        assert!((1.0..1.8).contains(&angle), "{probe:?}");
        // The tracker's noise is a few µm.
        assert!(of(Source::Tracker).mae[..3].iter().all(|e| *e < 0.02));
    }
}
