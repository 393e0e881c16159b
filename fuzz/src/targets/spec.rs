//! The library spec of `--library`: parsed, rebuilt and evaluated.

use ndarray::Array2;
use sins_core::{CustomRegistry, Features};
use sins_library::{LibraryConfig, spec};

use super::all_finite;
use crate::{Target, Verdict};

/// Libraries up to this many terms (by the parser's bound) are built and evaluated; larger
/// ones are only parsed and round-tripped, so one input stays well under the time limit.
const BUILD_LIMIT: usize = 3000;

/// `sins_library::spec::parse` on six pose inputs; an accepted spec must round-trip through
/// its JSON config, build, have unique term names and evaluate to finite columns; a refused
/// one must point inside the spec.
pub struct Spec;

impl Target for Spec {
    fn name(&self) -> &'static str {
        "spec"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        [
            "poly:2",
            "poly:2+trig:1@x_roll,x_pitch,x_yaw",
            "(poly:1+trig:2)*poly:1@x_tx",
            "poly:3 + trig:1 * poly:1",
            "((poly:1)@x_ty,x_tz)*trig:1@x_roll",
            "poly:2+tirg:1",
        ]
        .iter()
        .map(|s| s.as_bytes().to_vec())
        .collect()
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let Ok(text) = std::str::from_utf8(input) else {
            return Ok(Verdict::Rejected);
        };
        let names: Vec<String> = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let config = match spec::parse(text, &names) {
            Ok(config) => config,
            Err(e) if (1..=text.chars().count() + 1).contains(&e.column) => {
                return Ok(Verdict::Rejected);
            }
            Err(e) => return Err(format!("the error points outside the spec: {e}")),
        };
        let back = LibraryConfig::from_value(&config.to_value()).map_err(|e| e.to_string())?;
        if back != config {
            return Err(format!(
                "the config changed in a JSON round trip: {config:?}"
            ));
        }
        let library = config
            .build(&CustomRegistry::new())
            .map_err(|e| format!("an accepted spec does not build: {e}"))?;
        if library.config() != config.to_value() {
            return Err("the built library's config differs from the parsed one".into());
        }
        let bound = config.max_terms(6).map_err(|e| e.to_string())?;
        if bound > BUILD_LIMIT {
            return Ok(Verdict::Accepted);
        }
        let terms = library
            .terms(6)
            .map_err(|e| format!("an accepted spec lists no terms: {e}"))?;
        if terms.len() > bound {
            return Err(format!("{} terms exceed the bound {bound}", terms.len()));
        }
        let features = Features::new(terms, 6).map_err(|e| e.to_string())?;
        let mut shown = features.names(&names);
        shown.sort();
        if shown.windows(2).any(|w| w[0] == w[1]) {
            return Err("two terms have the same name".into());
        }
        let x = Array2::from_shape_fn((8, 6), |(r, c)| {
            [1500.0, -20.0, 800.0, 170.0, -89.0, 45.0][c] + r as f64
        });
        let psi = features.eval(x.view()).map_err(|e| e.to_string())?;
        all_finite("a library column", psi.iter())?;
        Ok(Verdict::Accepted)
    }
}
