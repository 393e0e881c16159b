//! The streamed fit: the normal equations of the training rows summed chunk by chunk, then the
//! solver, giving the model [`SparseModel::fit_with`] gives on the same rows in memory.

use std::ops::Range;
use std::sync::mpsc;
use std::time::Instant;

use ndarray::ArrayView2;

use super::pass::{End, Factor, Order, Pass, Sums};
use super::source::DataStream;
use crate::error::{CoreError, Result};
use crate::form::{FitOptions, Pairing};
use crate::library::{Features, Library};
use crate::model::{Fitted, SparseModel};
use crate::problem::QrAccumulator;
use crate::solver::Solver;

/// Which rows of the file a streamed fit trains on.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainRows {
    /// The first ⌊P·m⌋ of the file's m rows (a time-ordered split), P in (0, 1]. Below 1 the
    /// rows are counted first, by one pass that only finds where the records end.
    Fraction(f64),
    /// These rows (a range past the end stops at the last row).
    Range(Range<usize>),
}

/// An accumulator fed the training rows of a streamed fit a chunk at a time, in file order,
/// beside the Gram sums ([`GramAccumulator`](crate::GramAccumulator)): whatever else a fit wants from the same pass
/// (the triangular factor of a QR accumulator, for a stable solve). `Send`, so that the lanes of
/// one pass can take a chunk on several threads.
pub trait ChunkSink: Send {
    /// Adds the next rows: `x` the inputs (unwrapped about the training rows' angle centres),
    /// `y` what the solver fits (the targets, or their residual in the residual form).
    ///
    /// # Errors
    /// Whatever the accumulator refuses.
    fn push(
        &mut self,
        features: &Features,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
    ) -> Result<()>;

    /// Forgets every row pushed: the pass starts again (with other angle centres).
    fn reset(&mut self);
}

impl ChunkSink for QrAccumulator {
    fn push(
        &mut self,
        features: &Features,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
    ) -> Result<()> {
        QrAccumulator::push(self, features, x, y)
    }

    fn reset(&mut self) {
        self.clear();
    }
}

/// The result of [`fit`].
#[derive(Debug)]
pub struct StreamedFit {
    /// The model, as [`SparseModel::fit_with`] makes it.
    pub model: SparseModel,
    /// The file's rows, when they were counted (a fraction below 1); `None` otherwise.
    pub file_rows: Option<usize>,
    /// Passes over the training rows: 1, or 2 when an angle column's values had to be
    /// unwrapped about a centre known only after the first.
    pub passes: usize,
    /// Wall seconds of the whole fit, reading included.
    pub wall_seconds: f64,
}

/// Fits `library` and `solver` to the training rows `rows` of `stream`, read in chunks, in the
/// form `options` asks for; `sinks` are fed the same chunks as the Gram sums; `progress` is
/// called after each chunk with the rows read in the pass.
///
/// The model equals [`SparseModel::fit_with`]'s on the same rows read into memory (the same
/// sums in the same order; the angle centres bit for bit): the rows are summed raw while the
/// angle columns' circular sums and ranges are taken, and only when the centres found move
/// some value (the angles cross ±180°) is the pass made again with the values unwrapped.
/// `fit.seconds` counts the normal equations and the solve, `fit.prepare_seconds` the
/// unwrapping and the residual; neither counts reading the file.
///
/// With [`FitOptions::stable`] the pass also accumulates the triangular factor R of `[Ψ | Y]`
/// chunk by chunk (a [`QrAccumulator`], a TSQR), and the solver solves from it. Without it the
/// rows are not kept, so when the Gram matrix is ill-conditioned the solver cannot fall back
/// on a QR of Ψ: it solves by an eigen pseudo-inverse instead and says so in the diagnostics
/// ([`crate::Diagnostic::IllConditioned`]).
///
/// # Errors
/// As [`SparseModel::fit_with`], and the file's errors (a bad cell, with its line and column).
pub fn fit(
    stream: &DataStream,
    rows: TrainRows,
    library: &dyn Library,
    solver: &dyn Solver,
    options: &FitOptions,
    sinks: &mut [&mut dyn ChunkSink],
    progress: &mut dyn FnMut(usize),
) -> Result<StreamedFit> {
    let wall = Instant::now();
    let (inputs, targets) = (stream.input_names(), stream.target_names());
    let pairing = options.residual_pairing_of(inputs, targets)?;
    let features = Features::from_library(library, inputs.len())?;
    let mut sums = Sums::new(stream, &features, Factor::stable_if(options.stable), None)?;
    let pass = Pass {
        stream,
        features: &features,
        pairing: pairing.as_ref(),
        order: Order::UnwrapFirst,
    };
    let (range, fraction) = match rows {
        TrainRows::Fraction(p) => (0..usize::MAX, crate::split::check_train_fraction(p)?),
        TrainRows::Range(r) => (r, 1.0),
    };
    let min_rows = |n: usize| check_rows(&features, n);
    min_rows(range.len())?;
    // Below a fraction of 1 the rows are counted on a thread of their own while the first pass
    // runs; the pass sums its chunks on trust until the count tells where the training rows end.
    let first = std::thread::scope(|scope| {
        let (send, count) = mpsc::channel();
        if fraction < 1.0 {
            scope.spawn(move || send.send(stream.count_rows()));
        }
        let end = End {
            known: (fraction == 1.0).then_some(range.end),
            count,
            fraction,
            file_rows: None,
        };
        pass.run(range.start, end, &mut sums, sinks, progress)
    })?;
    let (end, file_rows) = (first.end, first.file_rows);
    min_rows(end - range.start)?;
    let (mut overshot, mut passes) = (first.overshot, 1);
    // Again with the end known when the count came too late; again unwrapped when the centres
    // move some value (the raw sums, and so the centres, are the same in every pass).
    while overshot || !sums.are_unwrapped() {
        let centres = sums.unwrapped.clone().unwrap_or_else(|| sums.transform());
        sums.restart(stream, &features, centres)?;
        for sink in sinks.iter_mut() {
            sink.reset();
        }
        let again = pass.run(
            range.start,
            End::at(end, file_rows),
            &mut sums,
            sinks,
            progress,
        )?;
        (overshot, passes) = (again.overshot, passes + 1);
    }
    let model = model_from_sums(stream, &features, &sums, pairing, library, solver)?;
    Ok(StreamedFit {
        model,
        file_rows,
        passes,
        wall_seconds: wall.elapsed().as_secs_f64(),
    })
}

/// [`CoreError::TooFewRows`] when `n` rows cannot fit the terms of `features`.
pub(super) fn check_rows(features: &Features, n: usize) -> Result<()> {
    if n < features.n_terms() {
        Err(CoreError::TooFewRows {
            n_rows: n,
            n_terms: features.n_terms(),
        })
    } else {
        Ok(())
    }
}

/// The model `solver` fits to the sums of `stream`'s rows in the form of `pairing` (summed
/// [`Order::UnwrapFirst`] and unwrapped, as [`prefix_sums`](super::prefix_sums) leaves them),
/// as [`SparseModel::fit_with`] makes it from the same rows: for callers that take several
/// fits' sums from one pass.
///
/// # Errors
/// As the solver's, and [`CoreError::Numerical`] for sums that overflow or coefficients that
/// are not finite.
pub fn model_from_sums(
    stream: &DataStream,
    features: &Features,
    sums: &Sums,
    pairing: Option<Pairing>,
    library: &dyn Library,
    solver: &dyn Solver,
) -> Result<SparseModel> {
    let start = Instant::now();
    let problem = sums.problem(features)?;
    let solution = solver.solve(&problem)?;
    SparseModel::from_solution(
        Fitted {
            inputs: stream.input_names().to_vec(),
            targets: stream.target_names().to_vec(),
            features: features.clone(),
            seconds: sums.seconds() + start.elapsed().as_secs_f64(),
            prepare_seconds: sums.prepare_seconds(),
            n_rows: sums.n_rows(),
            angles: sums.transform(),
            angle_diagnostics: sums.angle_diagnostics(),
            pairing,
        },
        solution,
        library,
        solver,
    )
}
