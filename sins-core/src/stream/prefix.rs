//! The sums of several first-row ranges of a stream (the training rows of every split or fold
//! of a time-series cross-validation) from one pass, for one library and form or for several
//! at once.

use super::fit::check_rows;
use super::pass::{End, Factor, Lane, Order, Pass, Sums, run_lanes};
use super::source::DataStream;
use crate::error::{CoreError, Result};
use crate::form::Pairing;
use crate::library::Features;

/// One set of prefix sums to take ([`prefix_sums_of_each`]): the rows `0..end` for every `end`
/// of `ends`, of the library `features`, in the form `pairing` gives (formed in `order`), with
/// the QR factor as `factor` asks.
#[derive(Debug, Clone, Copy)]
pub struct Prefixes<'a> {
    /// Where the ranges end.
    pub ends: &'a [usize],
    /// The library's features.
    pub features: &'a Features,
    /// The residual form's pairing; `None` for the direct form.
    pub pairing: Option<&'a Pairing>,
    /// How a chunk's rows become what is summed.
    pub order: Order,
    /// Whether to accumulate the QR factor as well, and what for.
    pub factor: Factor,
}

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
    let job = Prefixes {
        ends,
        features,
        pairing,
        order,
        factor: Factor::stable_if(stable),
    };
    let mut each = prefix_sums_of_each(stream, &[job], progress)?;
    Ok(each.pop().unwrap_or_default())
}

/// [`prefix_sums`] of every job of `jobs`, from the same passes over the file: one that feeds
/// every job's accumulator each chunk, and (only when some range's angle columns move when
/// unwrapped) one more for all such ranges, each summed again unwrapped about its own centres.
/// The sums are those each job alone would give; the result has one entry per job, in order.
///
/// # Errors
/// As [`prefix_sums`], the first job's error first.
pub fn prefix_sums_of_each(
    stream: &DataStream,
    jobs: &[Prefixes<'_>],
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<Vec<Sums>>> {
    let cuts = jobs
        .iter()
        .map(|job| {
            let mut cuts = job.ends.to_vec();
            cuts.sort_unstable();
            cuts.dedup();
            cuts.iter()
                .try_for_each(|&end| check_rows(job.features, end))?;
            Ok(cuts)
        })
        .collect::<Result<Vec<_>>>()?;
    let passes: Vec<Pass<'_>> = jobs
        .iter()
        .map(|job| Pass {
            stream,
            features: job.features,
            pairing: job.pairing,
            order: job.order,
        })
        .collect();
    let mut sums: Vec<Sums> = jobs
        .iter()
        .map(|job| Sums::new(stream, job.features, job.factor, None))
        .collect::<Result<_>>()?;
    let mut lanes: Vec<Lane<'_, '_>> = passes
        .iter()
        .zip(&mut sums)
        .zip(&cuts)
        .map(|((pass, sums), cuts)| {
            let end = cuts.last().copied().unwrap_or(0);
            Lane::new(pass, sums, cuts, end, &mut [])
        })
        .collect();
    let ran = run_lanes(stream, 0, End::at(usize::MAX, None), &mut lanes, progress)?;
    let mut by_end: Vec<Vec<Sums>> = lanes.into_iter().map(|lane| lane.copies).collect();
    for (copies, cuts) in by_end.iter().zip(&cuts) {
        if let Some(&last) = cuts.last()
            && copies.len() != cuts.len()
        {
            return Err(CoreError::Shape(format!(
                "{} holds {} rows, fewer than the {last} the folds need",
                stream.path().display(),
                ran.end
            )));
        }
    }
    // Every range whose centres move a value, again about its centres, in one more pass.
    let mut again: Vec<(&Pass<'_>, &mut Sums)> = passes
        .iter()
        .zip(&mut by_end)
        .flat_map(|(pass, copies)| {
            copies
                .iter_mut()
                .filter(|sums| !sums.are_unwrapped())
                .map(move |sums| (pass, sums))
        })
        .collect();
    if !again.is_empty() {
        let ends: Vec<usize> = again.iter().map(|(_, sums)| sums.n_rows()).collect();
        for (pass, sums) in &mut again {
            sums.restart(stream, pass.features, sums.transform())?;
        }
        let mut lanes: Vec<Lane<'_, '_>> = again
            .iter_mut()
            .zip(&ends)
            .map(|((pass, sums), &end)| Lane::new(pass, sums, &[], end, &mut []))
            .collect();
        run_lanes(stream, 0, End::at(usize::MAX, None), &mut lanes, progress)?;
    }
    Ok(jobs
        .iter()
        .zip(cuts.iter().zip(by_end))
        .map(|(job, (cuts, by_end))| {
            job.ends
                .iter()
                .map(|end| by_end[cuts.partition_point(|c| c < end)].clone())
                .collect()
        })
        .collect())
}
