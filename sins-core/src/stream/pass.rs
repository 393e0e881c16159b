//! One pass over a stream's first rows: the sums a fit needs (Gram, optional QR, angle
//! statistics), with copies taken where given row counts end (the training rows of every fold
//! of a cross-validation, from one pass), for one accumulation or several at once (lanes: other
//! libraries and forms, one read of the file).

use std::ops::ControlFlow;
use std::sync::mpsc;
use std::time::Instant;

use ndarray::{ArrayView2, CowArray, Ix2, s};
use rayon::prelude::*;

use super::ChunkSink;
use super::source::{DataStream, Rows};
use crate::angles::{AngleSums, AngleTransform};
use crate::error::{CoreError, Result};
use crate::form::Pairing;
use crate::library::Features;
use crate::problem::{GramAccumulator, LinearProblem, QrAccumulator};

/// Whether a pass also accumulates the triangular factor R of `[Ψ | Y]` (a TSQR, about 4.5
/// times the Gram sums' work), and what the solves use it for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factor {
    /// No R: where the Gram matrix is too ill-conditioned to trust, the solvers fall back on an
    /// eigen pseudo-inverse of it.
    Without,
    /// R for the solvers' fallback where the Gram's condition estimate says it cannot be
    /// trusted — the fallback a fit in memory takes (a QR of Ψ) — the Gram elsewhere.
    Fallback,
    /// R for every solve (`--stable`).
    Stable,
}

impl Factor {
    /// [`Factor::Stable`] when `stable`, else [`Factor::Without`].
    pub fn stable_if(stable: bool) -> Self {
        if stable { Self::Stable } else { Self::Without }
    }
}

/// The sums of a stream's rows `0..n_rows()` (or of a training range): everything a solve and
/// the model's report need, without the rows.
#[derive(Debug, Clone)]
pub struct Sums {
    pub(super) gram: GramAccumulator,
    pub(super) qr: Option<QrAccumulator>,
    /// What the QR factor, when there is one, is for.
    factor: Factor,
    pub(super) angles: AngleSums,
    /// Whether the rows were unwrapped about centres known before the pass.
    pub(super) unwrapped: Option<AngleTransform>,
    /// Seconds in the accumulators.
    pub(super) seconds: f64,
    /// Seconds unwrapping and forming the residual.
    pub(super) prepare_seconds: f64,
}

impl Sums {
    /// Empty sums for `features` on the columns of `stream`, with a QR factor as `factor` asks.
    ///
    /// # Errors
    /// Sums that need more memory than the machine has
    /// ([`check_gram_fits`](crate::memory::check_gram_fits)).
    pub(super) fn new(
        stream: &DataStream,
        features: &Features,
        factor: Factor,
        centres: Option<&AngleTransform>,
    ) -> Result<Self> {
        let k = stream.target_names().len();
        Ok(Self {
            // The pool parses the next chunks meanwhile: summed here alone (the same sums).
            gram: GramAccumulator::for_features(features, k)?.serial(),
            qr: (factor != Factor::Without).then(|| QrAccumulator::for_features(features, k)),
            factor,
            angles: AngleSums::new(
                stream.input_names(),
                stream.input_angles(),
                stream.target_names(),
                stream.target_angles(),
                centres,
            ),
            unwrapped: centres.cloned(),
            seconds: 0.0,
            prepare_seconds: 0.0,
        })
    }

    /// The rows summed.
    pub fn n_rows(&self) -> usize {
        self.gram.n_rows()
    }

    /// The angle centres the rows are to be unwrapped about (their circular means; empty
    /// without angle columns), as an in-memory fit of the same rows finds them.
    pub fn transform(&self) -> AngleTransform {
        if self.angles.is_empty() {
            AngleTransform::default()
        } else {
            self.angles.transform()
        }
    }

    /// Whether these sums are those of the rows unwrapped about [`Sums::transform`]: they were
    /// unwrapped, or unwrapping would move no value.
    pub(super) fn are_unwrapped(&self) -> bool {
        self.unwrapped.is_some() || self.angles.unwraps_nothing(&self.angles.transform())
    }

    /// What the rows' angle columns tell the user.
    pub fn angle_diagnostics(&self) -> Vec<crate::angles::AngleDiagnostic> {
        self.angles.diagnostics()
    }

    /// Seconds spent summing (the accumulators, not reading or unwrapping).
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Seconds spent unwrapping angles and forming the residual.
    pub fn prepare_seconds(&self) -> f64 {
        self.prepare_seconds
    }

    /// The problem of these sums, for `features`: the normal equations, and with a QR factor
    /// its R, the problem marked stable for [`Factor::Stable`].
    ///
    /// # Errors
    /// [`CoreError::Numerical`] when the sums overflow; [`CoreError::Empty`] for no rows.
    pub fn problem(&self, features: &Features) -> Result<LinearProblem<'static>> {
        let normal = self.gram.finish()?;
        if !normal.is_finite() {
            return Err(CoreError::Numerical(
                "the sums of products of the library's columns overflow f64; scale the data \
                 (e.g. mm to m) or use a lower degree"
                    .into(),
            ));
        }
        let constant = features.terms().iter().map(|t| t.is_constant()).collect();
        let mut problem = LinearProblem::from_normal(normal, constant)?;
        if let Some(qr) = &self.qr {
            let (r, _) = qr.finish()?.into_parts();
            problem = problem
                .with_r_factor(r)?
                .stable(self.factor == Factor::Stable);
        }
        Ok(problem)
    }

    /// Forgets every row: the pass starts again about `centres`.
    pub(super) fn restart(
        &mut self,
        stream: &DataStream,
        features: &Features,
        centres: AngleTransform,
    ) -> Result<()> {
        *self = Self::new(stream, features, self.factor, Some(&centres))?;
        Ok(())
    }
}

/// Where a pass's rows end.
pub(super) struct End {
    /// The end, when known.
    pub(super) known: Option<usize>,
    /// The file's row count, when a thread is counting them.
    pub(super) count: mpsc::Receiver<Result<usize>>,
    /// The training fraction the count is cut at.
    pub(super) fraction: f64,
    /// The file's rows, once counted.
    pub(super) file_rows: Option<usize>,
}

impl End {
    /// A known end.
    pub(super) fn at(end: usize, file_rows: Option<usize>) -> Self {
        let (_, never) = mpsc::channel();
        Self {
            known: Some(end),
            count: never,
            fraction: 1.0,
            file_rows,
        }
    }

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

/// How a chunk's rows become what the solver fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Unwrap the angles, then form the residual: a model's fit
    /// ([`SparseModel::fit_with`](crate::SparseModel::fit_with)).
    UnwrapFirst,
    /// Form the residual of the raw rows, then unwrap it and the inputs: the paths and
    /// cross-validated paths of `sins-solvers`, which sweep the residual data set
    /// ([`FitOptions::working_data`](crate::FitOptions::working_data)).
    ResidualFirst,
}

/// One pass over a stream's first rows.
pub(super) struct Pass<'a> {
    pub(super) stream: &'a DataStream,
    pub(super) features: &'a Features,
    pub(super) pairing: Option<&'a Pairing>,
    pub(super) order: Order,
}

impl<'a> Pass<'a> {
    /// Pushes the rows from `start` to `end` into `sums` and `sinks`, with the centres `sums` was
    /// made with.
    pub(super) fn run(
        &self,
        start: usize,
        end: End,
        sums: &mut Sums,
        sinks: &mut [&mut dyn ChunkSink],
        progress: &mut dyn FnMut(usize),
    ) -> Result<Ran> {
        let mut lanes = [Lane::new(self, sums, &[], usize::MAX, sinks)];
        run_lanes(self.stream, start, end, &mut lanes, progress)
    }

    /// Pushes raw rows `x`, `y` into the sums.
    fn push(
        &self,
        sums: &mut Sums,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
        sinks: &mut [&mut dyn ChunkSink],
    ) -> Result<()> {
        let prepare = Instant::now();
        let (x, y) = self.prepare(sums, x, y)?;
        let start = Instant::now();
        sums.prepare_seconds += (start - prepare).as_secs_f64();
        sums.gram.push(self.features, x.view(), y.view())?;
        if let Some(qr) = sums.qr.as_mut() {
            qr.push(self.features, x.view(), y.view())?;
        }
        for sink in sinks.iter_mut() {
            sink.push(self.features, x.view(), y.view())?;
        }
        sums.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    /// A chunk's rows as the solver sees them, in the pass's [`Order`], their angle columns
    /// summed on the way (raw, or the raw residual's).
    fn prepare<'r>(
        &self,
        sums: &mut Sums,
        x: ArrayView2<'r, f64>,
        y: ArrayView2<'r, f64>,
    ) -> Result<(CowArray<'r, f64, Ix2>, CowArray<'r, f64, Ix2>)> {
        let (mut x, mut y) = (CowArray::from(x), CowArray::from(y));
        let residual = |x: &CowArray<'r, f64, Ix2>, y: &CowArray<'r, f64, Ix2>, p: &Pairing| {
            p.residual(x.view(), y.view(), self.stream.target_angles())
                .map(CowArray::from)
        };
        if let (Order::ResidualFirst, Some(p)) = (self.order, self.pairing) {
            y = residual(&x, &y, p)?;
        }
        sums.angles.push(x.view(), y.view());
        if let Some(t) = &sums.unwrapped {
            (x, y) = unwrap(t, self.stream, x, y);
        }
        if let (Order::UnwrapFirst, Some(p)) = (self.order, self.pairing) {
            y = residual(&x, &y, p)?;
        }
        Ok((x, y))
    }
}

/// One accumulation of a pass that feeds several ([`run_lanes`]): the rows as `pass` prepares
/// them, pushed into `sums` and `sinks` up to row `end`, a copy of the sums kept at every row
/// count of `cuts`.
pub(super) struct Lane<'l, 's> {
    pass: &'l Pass<'l>,
    sums: &'l mut Sums,
    cuts: std::iter::Peekable<std::iter::Copied<std::slice::Iter<'l, usize>>>,
    end: usize,
    sinks: &'l mut [&'s mut dyn ChunkSink],
    /// The sums at each cut reached, in order.
    pub(super) copies: Vec<Sums>,
}

impl<'l, 's> Lane<'l, 's> {
    /// A lane pushing the rows before `end` into `sums` and `sinks` as `pass` prepares them,
    /// copying the sums at each of `cuts` (ascending).
    pub(super) fn new(
        pass: &'l Pass<'l>,
        sums: &'l mut Sums,
        cuts: &'l [usize],
        end: usize,
        sinks: &'l mut [&'s mut dyn ChunkSink],
    ) -> Self {
        Self {
            pass,
            sums,
            cuts: cuts.iter().copied().peekable(),
            end,
            sinks,
            copies: Vec::new(),
        }
    }

    /// Pushes the rows `first..last` of the file, the first rows of `rows` (no further than
    /// the lane's end), in pieces that end where a copy is due.
    fn take(&mut self, rows: &Rows, last: usize) -> Result<()> {
        let first = rows.first_row();
        let last = last.min(self.end);
        let mut from = first;
        while from < last {
            let to = self.cuts.peek().map_or(last, |&c| c.clamp(from, last));
            if to > from {
                let (a, b) = (from - first, to - first);
                self.pass.push(
                    self.sums,
                    rows.inputs().slice_move(s![a..b, ..]),
                    rows.targets().slice_move(s![a..b, ..]),
                    self.sinks,
                )?;
            }
            if self.cuts.peek() == Some(&to) {
                self.copies.push(self.sums.clone());
                self.cuts.next();
            }
            from = to;
        }
        Ok(())
    }
}

/// Where a pass over several lanes ended.
pub(super) struct Ran {
    /// Where the rows end.
    pub(super) end: usize,
    /// Whether rows past the end were summed (the count came too late): the sums are void.
    pub(super) overshot: bool,
    /// The file's rows, when counted.
    pub(super) file_rows: Option<usize>,
}

/// One read of `stream`'s rows from `start` to `end` (or to the furthest lane's end) feeding
/// every lane with each chunk (the lanes in parallel): several accumulations — other libraries, forms, row
/// ranges — for the price of one read of the file.
pub(super) fn run_lanes(
    stream: &DataStream,
    start: usize,
    mut end: End,
    lanes: &mut [Lane<'_, '_>],
    progress: &mut dyn FnMut(usize),
) -> Result<Ran> {
    let mut summed = start;
    let furthest = lanes.iter().map(|l| l.end).max().unwrap_or(start);
    let range = start..end.known.unwrap_or(usize::MAX).min(furthest);
    stream.for_each(range, 0, progress, &mut |rows: &Rows| {
        let stop = end.poll(false)?.unwrap_or(usize::MAX);
        let first = rows.first_row();
        if first >= stop {
            return Ok(ControlFlow::Break(()));
        }
        let last = first + rows.len().min(stop - first);
        // The lanes share nothing but the chunk: each takes it on a thread of rayon's pool, in
        // its own row order, so the sums do not depend on the number of threads.
        lanes
            .par_iter_mut()
            .try_for_each(|lane| lane.take(rows, last))?;
        summed = last;
        Ok(ControlFlow::Continue(()))
    })?;
    // The end asked for, or counted (waiting for the count); no further than the rows read.
    let asked = end.poll(true)?.unwrap_or(summed);
    Ok(Ran {
        end: asked.min(summed),
        overshot: summed > asked,
        file_rows: end.file_rows,
    })
}

/// `x` and `y`, rows of `stream`'s inputs and targets, unwrapped about `t`'s centres.
fn unwrap<'r>(
    t: &AngleTransform,
    stream: &DataStream,
    x: CowArray<'r, f64, Ix2>,
    y: CowArray<'r, f64, Ix2>,
) -> (CowArray<'r, f64, Ix2>, CowArray<'r, f64, Ix2>) {
    let ux = t.unwrap_inputs(x.view(), stream.input_names()).into_owned();
    let uy = t
        .unwrap_targets(y.view(), stream.target_names())
        .into_owned();
    (CowArray::from(ux), CowArray::from(uy))
}
