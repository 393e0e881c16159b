//! The targets: one per input surface.
//!
//! Text readers ([`CsvTable`], [`ModelJson`], [`CameraJson`], [`PnpCases`]) take the bytes as
//! the file; the numeric targets ([`Fit`], [`PnpGeometry`]) read a structured case out of the
//! bytes with `arbitrary`, so every mutation is a new, typed case; [`Spec`] takes the bytes as
//! a `--library` spec.

mod files;
mod numeric;
mod spec;

pub use files::{CameraJson, CsvTable, ModelJson, PnpCases};
pub use numeric::{Fit, PnpGeometry};
pub use spec::Spec;

use crate::Verdict;

/// `Err` naming `what` when any value is not finite: the property of every accepted result.
fn all_finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<(), String> {
    match values.into_iter().find(|v| !v.is_finite()) {
        Some(v) => Err(format!("{what} holds {v} although the input was accepted")),
        None => Ok(()),
    }
}

/// `Accepted` for `Ok`, `Rejected` for `Err`: the result's own values are checked by the caller.
fn verdict<T, E>(result: &Result<T, E>) -> Verdict {
    if result.is_ok() {
        Verdict::Accepted
    } else {
        Verdict::Rejected
    }
}
