//! The streamed fit: the normal equations of the training rows summed chunk by chunk, then the
//! solver, giving the model [`SparseModel::fit_with`] gives on the same rows in memory.

use std::ops::{ControlFlow, Range};
use std::sync::mpsc;
use std::time::Instant;

use ndarray::{ArrayView2, CowArray, Ix2, s};

use super::source::{DataStream, Rows};
use crate::angles::{AngleSums, AngleTransform};
use crate::error::{CoreError, Result};
use crate::form::{FitOptions, Pairing};
use crate::library::{Features, Library};
use crate::model::{Fitted, SparseModel};
use crate::problem::{GramAccumulator, LinearProblem, QrAccumulator};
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
/// beside the Gram sums ([`GramAccumulator`]): whatever else a fit wants from the same pass
/// (the triangular factor of a QR accumulator, for a stable solve).
pub trait ChunkSink {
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
    let new_gram = || GramAccumulator::for_features(&features, targets.len());
    let mut gram = new_gram();
    let mut qr = options
        .stable
        .then(|| QrAccumulator::for_features(&features, targets.len()));
    let mut pass = Pass {
        stream,
        features: &features,
        pairing: pairing.as_ref(),
        centres: None,
        seconds: 0.0,
        prepare_seconds: 0.0,
    };
    let (range, fraction) = match rows {
        TrainRows::Fraction(p) => (0..usize::MAX, crate::split::check_train_fraction(p)?),
        TrainRows::Range(r) => (r, 1.0),
    };
    let min_rows = |n: usize| {
        if n < features.n_terms() {
            Err(CoreError::TooFewRows {
                n_rows: n,
                n_terms: features.n_terms(),
            })
        } else {
            Ok(())
        }
    };
    min_rows(range.len())?;
    // Below a fraction of 1 the rows are counted on a thread of their own while the first pass
    // runs; the pass sums its chunks on trust until the count tells where the training rows end.
    let (first, file_rows) = std::thread::scope(|scope| {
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
        pass.run(range.start, end, &mut gram, qr.as_mut(), sinks, progress)
    })?;
    let end = first.end;
    min_rows(end - range.start)?;
    let (mut angles, mut overshot, mut passes) = (first.angles, first.overshot, 1);
    // Again with the end known when the count came too late; again unwrapped when the centres
    // move some value (the raw sums, and so the centres, are the same in every pass).
    loop {
        let transform = angles.transform();
        if !overshot && (pass.centres.is_some() || angles.unwraps_nothing(&transform)) {
            break;
        }
        if !overshot {
            pass.centres = Some(transform);
        }
        gram = new_gram();
        for sink in sinks.iter_mut() {
            sink.reset();
        }
        if let Some(qr) = qr.as_mut() {
            qr.reset();
        }
        (pass.seconds, pass.prepare_seconds) = (0.0, 0.0);
        let (_, never) = mpsc::channel();
        let known = End {
            known: Some(end),
            count: never,
            fraction,
            file_rows,
        };
        let again = pass
            .run(range.start, known, &mut gram, qr.as_mut(), sinks, progress)?
            .0;
        (angles, overshot, passes) = (again.angles, again.overshot, passes + 1);
    }
    let transform = angles.transform();
    let n_rows = gram.n_rows();
    let start = Instant::now();
    let normal = gram.finish()?;
    if !normal.is_finite() {
        return Err(CoreError::Numerical(
            "the sums of products of the library's columns overflow f64; scale the data (e.g. \
             mm to m) or use a lower degree"
                .into(),
        ));
    }
    let constant = features.terms().iter().map(|t| t.is_constant()).collect();
    let mut problem = LinearProblem::from_normal(normal, constant)?;
    if let Some(qr) = &qr {
        let (r, _) = qr.finish()?.into_parts();
        problem = problem.with_r_factor(r)?.stable(true);
    }
    let solution = solver.solve(&problem)?;
    let seconds = pass.seconds + start.elapsed().as_secs_f64();
    let prepare_seconds = pass.prepare_seconds;
    let model = SparseModel::from_solution(
        Fitted {
            inputs: inputs.to_vec(),
            targets: targets.to_vec(),
            features,
            seconds,
            prepare_seconds,
            n_rows,
            angles: if angles.is_empty() {
                AngleTransform::default()
            } else {
                transform
            },
            angle_diagnostics: angles.diagnostics(),
            pairing,
        },
        solution,
        library,
        solver,
    )?;
    Ok(StreamedFit {
        model,
        file_rows,
        passes,
        wall_seconds: wall.elapsed().as_secs_f64(),
    })
}

/// Where a pass's training rows end.
struct End {
    /// The end, when known.
    known: Option<usize>,
    /// The file's row count, when a thread is counting them.
    count: mpsc::Receiver<Result<usize>>,
    /// The training fraction the count is cut at.
    fraction: f64,
    /// The file's rows, once counted.
    file_rows: Option<usize>,
}

impl End {
    /// The end if the count has come (waiting for it when `wait`).
    fn poll(&mut self, wait: bool) -> Result<Option<usize>> {
        if self.known.is_none() {
            let counted = if wait {
                self.count.recv().ok()
            } else {
                self.count.try_recv().ok()
            };
            if let Some(m) = counted.transpose()? {
                self.file_rows = Some(m);
                self.known = Some(crate::split::n_train(self.fraction, m)?);
            }
        }
        Ok(self.known)
    }
}

/// What one pass found.
struct Passed {
    angles: AngleSums,
    /// Where the training rows end.
    end: usize,
    /// Whether rows past the end were summed (the count came too late): the sums are void.
    overshot: bool,
}

/// One pass over the training rows.
struct Pass<'a> {
    stream: &'a DataStream,
    features: &'a Features,
    pairing: Option<&'a Pairing>,
    /// The centres to unwrap about; `None` for the first pass, which sums the rows raw.
    centres: Option<AngleTransform>,
    /// Seconds in the accumulators.
    seconds: f64,
    /// Seconds unwrapping and forming the residual.
    prepare_seconds: f64,
}

impl Pass<'_> {
    /// Pushes the rows from `start` to `end` into `gram`, `qr` and `sinks`; returns their angle
    /// sums, the end and the file's rows.
    fn run(
        &mut self,
        start: usize,
        mut end: End,
        gram: &mut GramAccumulator,
        mut qr: Option<&mut QrAccumulator>,
        sinks: &mut [&mut dyn ChunkSink],
        progress: &mut dyn FnMut(usize),
    ) -> Result<(Passed, Option<usize>)> {
        let stream = self.stream;
        let mut angles = AngleSums::new(
            stream.input_names(),
            stream.input_angles(),
            stream.target_names(),
            stream.target_angles(),
            self.centres.as_ref(),
        );
        let mut summed = start;
        let range = start..end.known.unwrap_or(usize::MAX);
        stream.for_each(range, 0, progress, &mut |rows: &Rows| {
            let stop = end.poll(false)?.unwrap_or(usize::MAX);
            let first = rows.first_row();
            if first >= stop {
                return Ok(ControlFlow::Break(()));
            }
            let n = rows.len().min(stop - first);
            let (x, y) = (
                rows.inputs().slice_move(s![..n, ..]),
                rows.targets().slice_move(s![..n, ..]),
            );
            angles.push(x, y);
            let prepare = Instant::now();
            let (x, y) = self.prepare(x, y)?;
            let start = Instant::now();
            self.prepare_seconds += (start - prepare).as_secs_f64();
            gram.push(self.features, x.view(), y.view())?;
            if let Some(qr) = qr.as_deref_mut() {
                qr.push(self.features, x.view(), y.view())?;
            }
            for sink in sinks.iter_mut() {
                sink.push(self.features, x.view(), y.view())?;
            }
            self.seconds += start.elapsed().as_secs_f64();
            summed = first + n;
            Ok(ControlFlow::Continue(()))
        })?;
        // The end asked for, or counted (waiting for the count); no further than the rows read.
        let asked = end.poll(true)?.unwrap_or(summed);
        let passed = Passed {
            angles,
            end: asked.min(summed),
            overshot: summed > asked,
        };
        Ok((passed, end.file_rows))
    }

    /// A chunk's rows as the solver sees them: angles unwrapped (in a second pass), and in the
    /// residual form the targets' errors, as [`SparseModel::fit_with`] forms them.
    fn prepare<'r>(
        &self,
        x: ArrayView2<'r, f64>,
        y: ArrayView2<'r, f64>,
    ) -> Result<(CowArray<'r, f64, Ix2>, CowArray<'r, f64, Ix2>)> {
        let stream = self.stream;
        let (mut x, mut y) = (CowArray::from(x), CowArray::from(y));
        if let Some(t) = &self.centres {
            x = CowArray::from(t.unwrap_inputs(x.view(), stream.input_names()).into_owned());
            y = CowArray::from(
                t.unwrap_targets(y.view(), stream.target_names())
                    .into_owned(),
            );
        }
        if let Some(p) = self.pairing {
            y = CowArray::from(p.residual(x.view(), y.view(), stream.target_angles())?);
        }
        Ok((x, y))
    }
}
