//! The sums of several first-row ranges of a stream (the training rows of every split or fold
//! of a time-series cross-validation) from one pass.

use super::fit::check_rows;
use super::pass::{End, Order, Pass, Sums};
use super::source::DataStream;
use crate::error::{CoreError, Result};
use crate::form::Pairing;
use crate::library::Features;

/// The sums of the rows `0..end` of `stream`, for every `end` of `ends` (in that order), as the
/// fits of those rows in memory form them: one pass over the rows up to the largest end keeps
/// extending one accumulator and copies it where an end comes (memory: one copy of the sums
/// per end, nothing per row). A range whose angle columns move when unwrapped about its own
/// circular means is summed again on its own, unwrapped (one more pass for that range).
///
/// `pairing` gives the residual form, formed in `order`; `stable` adds the QR factor of every
/// range. `progress` is called with the rows read in each pass.
///
/// # Errors
/// An end with fewer rows than `features` has terms ([`CoreError::TooFewRows`]), an end past
/// the file's rows, and the file's errors (a bad cell, with its line and column).
pub fn prefix_sums(
    stream: &DataStream,
    ends: &[usize],
    features: &Features,
    pairing: Option<&Pairing>,
    order: Order,
    stable: bool,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<Sums>> {
    let mut cuts: Vec<usize> = ends.to_vec();
    cuts.sort_unstable();
    cuts.dedup();
    for &end in &cuts {
        check_rows(features, end)?;
    }
    let Some(&last) = cuts.last() else {
        return Ok(Vec::new());
    };
    let pass = Pass {
        stream,
        features,
        pairing,
        order,
    };
    let mut sums = Sums::new(stream, features, stable, None);
    let passed = pass.run(0, End::at(last, None), &mut sums, &cuts, &mut [], progress)?;
    if passed.copies.len() != cuts.len() {
        return Err(CoreError::Shape(format!(
            "{} holds {} rows, fewer than the {last} the folds need",
            stream.path().display(),
            passed.end
        )));
    }
    let mut by_end = passed.copies;
    for sums in &mut by_end {
        if !sums.are_unwrapped() {
            let end = sums.n_rows();
            sums.restart(stream, features, sums.transform());
            pass.run(0, End::at(end, None), sums, &[], &mut [], progress)?;
        }
    }
    Ok(ends
        .iter()
        .map(|end| by_end[cuts.partition_point(|c| c < end)].clone())
        .collect())
}
