//! [`GramAccumulator`]: the one place where the sums behind [`NormalEquations`] are formed.
//!
//! Rows of `Z = [Ψ | Y | 1]` are summed as `A = Σ(z − s)(z − s)ᵀ` about a provisional shift
//! `s`, the mean of the first block of rows summed (the column of ones rides along unshifted,
//! so `A` also holds `S = Σ(z − s)` and the row count). With `δ = S/m = z̄ − s` the centred
//! moments are `M = A − m·δδᵀ`; that correction cancels only as far as δ is large against the
//! spread σ, and it cannot be: the first block (b rows) has mean s, so `σ² ≥ (b/m)·δ²`, i.e.
//! `(δ/σ)² ≤ m/b` — at most 8 rounding units for chunks of 4096 rows in blocks of 512, however
//! the data drift.
//!
//! **The rows alone decide the sums.** They are cut into chunks of [`PARALLEL_CHUNK_ROWS`]
//! counted from the accumulator's first row, and each chunk into blocks of 512 rows; each chunk
//! is summed about its own shift, and the chunks are merged in row order. A push that ends
//! inside a block keeps its last rows pending until the next push completes the block. So
//! pushing rows all at once, a file's chunks one by one, or a fold at a time gives the same
//! sums bit for bit, and the whole chunks of one push can be summed on several threads (rayon's
//! pool) without the result depending on how many.
//!
//! **A polynomial library sums each moment once.** Its ΨᵀΨ repeats moments (the paper's 406
//! entries hold 210), which sums of shifted columns cannot share; so each chunk of such a
//! library is summed about a shift of its *inputs* instead, one entry per moment, and carried
//! exactly (up to rounding) to the sums above before it is merged ([`shared`]). The paper's
//! problem then takes 480 multiply–adds per row where the whole triangle took 630.
//!
//! Summed chunks combine by the pairwise update of Chan, Golub and LeVeque
//! (`M = M_a + M_b + (m_a·m_b/m)·ddᵀ`, `d = z̄_b − z̄_a`), re-expressed about the left operand's
//! shift. That shift is the mean of the first block of rows the left operand saw, which the
//! merged rows include, so the bound above still holds for the merged sums.

mod kernel;
mod moments;
mod pending;
mod plan;
mod shared;
mod source;
mod tiles;

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use ndarray::ArrayView2;

use super::NormalEquations;
use crate::error::{CoreError, Result};
use crate::library::Features;
use moments::{BlockBuffer, Moments};
use pending::PendingBlock;
use plan::ColumnPlan;
pub(crate) use plan::PlanCache;
pub(super) use source::copy_into;
use source::{Filler, Source};

/// Rows per block of the accumulation: the block of `[Ψ | Y | 1]` (rows × columns) stays in L2
/// cache, and the first block's mean is the provisional shift.
pub(super) const BLOCK_ROWS: usize = 512;
const _: () = assert!(BLOCK_ROWS.is_multiple_of(kernel::MAX_LANES));

/// Doubles from one column of the block to the next: one cache line more than its rows, so
/// that the columns do not lie a multiple of 4 KiB apart. At 4 KiB the same row of every
/// column fell in one L1 set and aliased in the loads' disambiguation against earlier
/// stores, which made forming the columns (products, shifts) about a third slower.
const BLOCK_LD: usize = BLOCK_ROWS + kernel::MAX_LANES;

/// Bytes per cache line: the block's columns start on one (`BLOCK_LD` doubles are whole lines),
/// so that no SIMD load or store straddles two lines. A vector's 16-byte alignment left every
/// AVX-512 access split in two, which cost a quarter of the pass.
const CACHE_LINE: usize = 64;
const _: () = assert!((BLOCK_LD * size_of::<f64>()).is_multiple_of(CACHE_LINE));

/// Rows per chunk: each chunk is summed on its own (in parallel where a push holds several)
/// and the chunks are merged in row order. Fixed, and counted from the accumulator's first
/// row, so the sums depend neither on the number of threads nor on where pushes end. 4096 rows
/// cut the paper's 44 485 training rows into 11 chunks, enough to keep two cores evenly busy.
pub const PARALLEL_CHUNK_ROWS: usize = 4096;

/// The most memory the sums of one push's chunks hold before they are merged (see
/// `push_rows`): every chunk of the paper's library at once (11 of 9 KB), a few of a
/// 3 000-term library's (72 MB each) — where all of them, 49 for 200 000 rows, took 3.5 GB.
const WAVE_BYTES: usize = 64 << 20;
const _: () = assert!(PARALLEL_CHUNK_ROWS.is_multiple_of(BLOCK_ROWS));

/// Sums ΨᵀΨ, ΨᵀY and yᵀy, raw and centred, with the column means, over rows pushed a block at
/// a time; [`GramAccumulator::finish`] turns them into [`NormalEquations`].
///
/// Pushing rows extends the sums (an expanding window keeps its accumulator and pushes the next
/// rows), and the sums depend only on the rows pushed and their order, never on how they were
/// cut into pushes nor on the number of threads: every push runs its whole chunks of
/// [`PARALLEL_CHUNK_ROWS`] rows in parallel on rayon's pool. [`GramAccumulator::merge`] adds
/// another accumulator's rows exactly up to rounding, in any order to about 1e-12 relative, and
/// [`GramAccumulator::finish`] leaves the accumulator as it was.
///
/// ```
/// use ndarray::{array, s};
/// use sins_core::{Features, GramAccumulator, NormalEquations, Term};
///
/// let f = Features::new(vec![Term::Constant, Term::linear(0)], 1).unwrap();
/// let x = array![[1.0], [2.0], [4.0]];
/// let y = array![[3.0], [5.0], [9.0]];
/// let mut acc = GramAccumulator::for_features(&f, 1).unwrap();
/// acc.push(&f, x.slice(s![..2, ..]), y.slice(s![..2, ..])).unwrap();
/// let two = acc.finish().unwrap();
/// acc.push(&f, x.slice(s![2.., ..]), y.slice(s![2.., ..])).unwrap();
/// let all = acc.finish().unwrap();
/// assert_eq!((two.n_rows(), all.n_rows()), (2, 3));
/// assert!((all.gram()[(1, 1)] - 21.0).abs() < 1e-12 * 21.0); // 1 + 4 + 16
/// assert!((all.xty()[(1, 0)] - 49.0).abs() < 1e-12 * 49.0); // 3 + 10 + 36
/// // All rows in one push: the same sums, bit for bit.
/// let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
/// assert_eq!(once.xty(), all.xty());
/// ```
#[derive(Debug, Clone)]
pub struct GramAccumulator {
    n_terms: usize,
    n_targets: usize,
    /// The column of `Z` holding ones: Ψ's constant term, or one more column after Y.
    ones: usize,
    /// The whole chunks summed so far, merged in row order.
    closed: Moments,
    /// The whole blocks of the chunk being filled.
    open: Moments,
    /// The rows after those blocks, fewer than a block.
    pending: PendingBlock,
    /// `open` with the pending rows added as a block: what [`GramAccumulator::finish`] takes
    /// (formed at the end of every push, so that finishing needs no scratch).
    tail: Moments,
    /// Scratch for one block of `Z`.
    scratch: BlockBuffer,
    /// Block scratch for the helper threads, allocated by this thread: from memory the process
    /// already holds (a first touch costs ~5 µs a page on a VM, and a helper's own allocator
    /// arena starts empty: its first chunk took twice as long as its later ones).
    helper_scratch: Vec<BlockBuffer>,
    /// Whether a push's chunks may be summed on rayon's threads too.
    parallel: bool,
    /// The most memory a push's chunk sums hold before they are merged ([`WAVE_BYTES`]).
    wave_bytes: usize,
}

impl GramAccumulator {
    /// An empty accumulator for `n_terms` columns of Ψ and `n_targets` targets. `constant`
    /// names a column of Ψ that is exactly 1 on every row (the intercept), which then serves as
    /// the column of ones; `None` adds one.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when `constant` is not below `n_terms`, or when the sums
    /// need more memory than the machine has available
    /// ([`check_gram_fits`](crate::memory::check_gram_fits)).
    pub fn new(n_terms: usize, n_targets: usize, constant: Option<usize>) -> Result<Self> {
        let ones = match constant {
            Some(j) if j >= n_terms => {
                return Err(CoreError::invalid(
                    "constant",
                    j,
                    format!("the index of a column of Ψ, below n_terms = {n_terms}"),
                ));
            }
            Some(j) => j,
            None => n_terms + n_targets,
        };
        crate::memory::check_gram_fits(n_terms, n_targets)?;
        let width = n_terms + n_targets + usize::from(constant.is_none());
        let empty = Moments::new(width, ones);
        Ok(Self {
            n_terms,
            n_targets,
            ones,
            closed: empty.clone(),
            open: empty.clone(),
            pending: PendingBlock::default(),
            tail: empty,
            scratch: BlockBuffer::default(),
            helper_scratch: Vec::new(),
            parallel: true,
            wave_bytes: WAVE_BYTES,
        })
    }

    /// An empty accumulator for the terms of `features` and `n_targets` targets, whose constant
    /// term (if any) serves as the column of ones.
    ///
    /// # Errors
    /// As [`GramAccumulator::new`]: sums that need more memory than the machine has.
    pub fn for_features(features: &Features, n_targets: usize) -> Result<Self> {
        let constant = features.terms().iter().position(|t| t.is_constant());
        Self::new(features.n_terms(), n_targets, constant)
    }

    /// The accumulator summing every push on the calling thread alone — the same sums — for a
    /// caller whose rayon threads are busy elsewhere: a streamed pass, whose pool parses the
    /// next chunks while this one is summed, so that a helper would only start after a parse
    /// job and leave the caller waiting for it.
    pub fn serial(mut self) -> Self {
        self.parallel = false;
        self
    }

    /// The accumulator holding at most `bytes` of chunk sums before merging them (at least a
    /// chunk a thread): a test's way to make a narrow library take several waves.
    #[cfg(test)]
    pub(super) fn with_wave_bytes(mut self, bytes: usize) -> Self {
        self.wave_bytes = bytes;
        self
    }

    /// Adds the rows of `x` (inputs) and `y` (targets), Ψ(X) evaluated through `features` a
    /// block of rows at a time. Zero rows change nothing.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `features` does not have the accumulator's terms (or its
    /// constant), `x` has the wrong number of columns for `features`, `y` the wrong number of
    /// targets, or the two differ in rows.
    pub fn push(
        &mut self,
        features: &Features,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
    ) -> Result<()> {
        if features.n_terms() != self.n_terms {
            return Err(CoreError::Shape(format!(
                "the accumulator sums {} terms but the library has {}",
                self.n_terms,
                features.n_terms()
            )));
        }
        if self.ones < self.n_terms && !features.terms()[self.ones].is_constant() {
            return Err(CoreError::Shape(format!(
                "the accumulator takes term {} as the constant, but the library's term {} is not \
                 constant",
                self.ones, self.ones
            )));
        }
        features.check_inputs(x)?;
        self.check_targets(x.nrows(), y)?;
        self.push_rows(&Source::Inputs {
            features,
            plan: features.gram_plans().get(features, self.n_targets),
            x,
            y,
        });
        Ok(())
    }

    /// Adds the rows of an already evaluated design `psi` (rows × n_terms) and their targets
    /// `y`. Zero rows change nothing.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `psi` does not have the accumulator's terms, `y` its targets,
    /// or the two differ in rows; [`CoreError::InvalidParameter`] when the column named as the
    /// constant is not exactly 1 on every row.
    pub fn push_design(&mut self, psi: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>) -> Result<()> {
        if psi.ncols() != self.n_terms {
            return Err(CoreError::Shape(format!(
                "the accumulator sums {} terms but the design has {} columns",
                self.n_terms,
                psi.ncols()
            )));
        }
        self.check_targets(psi.nrows(), y)?;
        if self.ones < self.n_terms
            && let Some(row) = psi.column(self.ones).iter().position(|&v| v != 1.0)
        {
            return Err(CoreError::invalid(
                "psi",
                format!(
                    "{} at row {row}, column {}",
                    psi[(row, self.ones)],
                    self.ones
                ),
                "1 on every row of the column the accumulator takes as the constant",
            ));
        }
        self.push_rows(&Source::Design {
            plan: Arc::default(),
            psi,
            y,
        });
        Ok(())
    }

    /// Adds the rows summed by `other` (rows disjoint from `self`'s), by the pairwise update of
    /// the centred moments about `self`'s shift. Rows pushed afterwards start a new chunk.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the two do not sum the same terms, targets and constant.
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        if (self.n_terms, self.n_targets, self.ones) != (other.n_terms, other.n_targets, other.ones)
        {
            return Err(CoreError::Shape(format!(
                "cannot merge sums of {} terms and {} targets (constant column {}) with sums of \
                 {} terms and {} targets (constant column {})",
                self.n_terms, self.n_targets, self.ones, other.n_terms, other.n_targets, other.ones
            )));
        }
        if other.n_rows() == 0 {
            return Ok(());
        }
        let mut merged = self.total();
        merged.merge(&other.total());
        self.closed = merged;
        self.open.clear();
        self.pending.clear();
        self.tail.clear();
        Ok(())
    }

    /// The normal equations of the rows pushed so far; the accumulator is left as it was, so it
    /// can be extended and finished again.
    ///
    /// # Errors
    /// [`CoreError::Empty`] when no rows have been pushed.
    pub fn finish(&self) -> Result<NormalEquations> {
        if self.n_rows() == 0 {
            return Err(CoreError::Empty("the training data".into()));
        }
        Ok(self.total().normal_equations(self.n_terms, self.n_targets))
    }

    /// Number of rows summed so far.
    pub fn n_rows(&self) -> usize {
        self.closed.n_rows() + self.tail.n_rows()
    }

    /// Number of terms n.
    pub fn n_terms(&self) -> usize {
        self.n_terms
    }

    /// Number of targets k.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// Columns of `Z = [Ψ | Y | 1]`.
    fn width(&self) -> usize {
        self.n_terms + self.n_targets + usize::from(self.ones >= self.n_terms)
    }

    fn check_targets(&self, rows: usize, y: ArrayView2<'_, f64>) -> Result<()> {
        if y.ncols() != self.n_targets {
            return Err(CoreError::Shape(format!(
                "the accumulator sums {} targets but the data have {}",
                self.n_targets,
                y.ncols()
            )));
        }
        if y.nrows() != rows {
            return Err(CoreError::Shape(format!(
                "inputs have {rows} rows but targets have {}",
                y.nrows()
            )));
        }
        Ok(())
    }

    /// Every row summed: the closed chunks, then the open one with its pending rows.
    fn total(&self) -> Moments {
        let mut total = self.closed.clone();
        total.merge(&self.tail);
        total
    }

    /// Adds the rows of `source`: first into the pending block, then whole blocks up to the
    /// end of the open chunk, then — from a chunk boundary — whole chunks and the whole blocks
    /// after them (in parallel), and the rows left over into the pending block.
    fn push_rows(&mut self, source: &Source<'_>) {
        let m = source.n_rows();
        if m == 0 {
            return;
        }
        let shape = (self.width(), self.ones);
        let plan = source.plan();
        let mut filler = source.filler();
        let mut at = 0;
        if self.pending.rows() > 0 {
            at = (BLOCK_ROWS - self.pending.rows()).min(m);
            self.pending.append(shape, plan, &mut filler, 0..at);
            if self.pending.rows() == BLOCK_ROWS {
                self.pending.add_to(plan, &mut self.open, &mut self.scratch);
                self.pending.clear();
                self.close_full_chunk();
            }
        }
        if self.pending.rows() == 0 && !self.open.is_empty() {
            let room = PARALLEL_CHUNK_ROWS - self.open.n_rows();
            let whole = room.min(whole_blocks(m - at));
            let rows = at..at + whole;
            add_blocks(&mut self.open, &mut self.scratch, plan, &mut filler, rows);
            at += whole;
            self.close_full_chunk();
        }
        if self.pending.rows() == 0 && self.open.is_empty() {
            let jobs = chunks(at, m);
            at = jobs.last().map_or(at, |r| r.end);
            let ends_open = jobs.last().is_some_and(|r| r.len() < PARALLEL_CHUNK_ROWS);
            // Each job holds a width² matrix until it is merged: a wide library's jobs are
            // summed a wave at a time, so that they hold at most `wave_bytes` (and at least one
            // job a thread), merged in row order as before — the same sums, bit for bit.
            let job_bytes = self.width().pow(2).saturating_mul(size_of::<f64>());
            let wave = (self.wave_bytes / job_bytes.max(1)).max(rayon::current_num_threads());
            let waves = jobs.len().div_ceil(wave);
            for (w, jobs) in jobs.chunks(wave).enumerate() {
                let mut sums = self.sum_chunks(source, &mut filler, jobs.to_vec());
                if w + 1 == waves
                    && ends_open
                    && let Some(partial) = sums.pop()
                {
                    self.open = partial;
                }
                sums.iter().for_each(|chunk| self.closed.merge(chunk));
            }
        }
        self.pending.append(shape, plan, &mut filler, at..m);
        self.tail.clone_from(&self.open);
        self.pending.add_to(plan, &mut self.tail, &mut self.scratch);
    }

    /// Merges the open chunk into the closed ones once it is full.
    fn close_full_chunk(&mut self) {
        if self.open.n_rows() == PARALLEL_CHUNK_ROWS {
            self.closed.merge(&self.open);
            self.open.clear();
        }
    }

    /// The sums of each range of `jobs` (each from a fresh shift), in order. This thread takes
    /// jobs in turn with as many of rayon's threads as there are jobs for (each with its own
    /// evaluator and scratch): its caches hold the rows it has just read, and only the helpers
    /// have to be woken — the pool alone, with this thread waiting, took about a tenth longer
    /// in a fresh `sins fit`.
    fn sum_chunks(
        &mut self,
        source: &Source<'_>,
        filler: &mut Filler<'_>,
        jobs: Vec<Range<usize>>,
    ) -> Vec<Moments> {
        let width = self.width();
        let empty = Moments::new(width, self.ones);
        let queue = ChunkQueue {
            // A partial last chunk stays open, to be extended about its own shift.
            open: jobs
                .last()
                .filter(|r| r.len() < PARALLEL_CHUNK_ROWS)
                .map(|_| jobs.len() - 1),
            jobs: &jobs,
            next: AtomicUsize::new(0),
            // Every job's sums allocated here, for the reason of `helper_scratch`.
            done: jobs.iter().map(|_| Mutex::new(empty.clone())).collect(),
            plan: source.plan(),
        };
        let helpers = if self.parallel {
            helpers(jobs.len())
        } else {
            0
        };
        if self.helper_scratch.len() < helpers {
            self.helper_scratch
                .resize_with(helpers, BlockBuffer::default);
        }
        let (scratch, helper_scratch) = (&mut self.scratch, &mut self.helper_scratch);
        scratch.prepare_carry(queue.plan);
        rayon::in_place_scope(|scope| {
            for buffer in helper_scratch.iter_mut().take(helpers) {
                buffer.columns(width);
                buffer.prepare_carry(queue.plan);
                let queue = &queue;
                scope.spawn(move |_| queue.work(&mut source.filler(), buffer));
            }
            queue.work(filler, scratch);
        });
        queue
            .done
            .into_iter()
            .map(|sums| sums.into_inner().unwrap_or_else(PoisonError::into_inner))
            .collect()
    }
}

/// Chunks to sum, taken one at a time by whichever thread is free; each one's sums kept in its
/// place, so the result is in row order whoever summed what.
struct ChunkQueue<'q> {
    jobs: &'q [Range<usize>],
    /// The job whose sums stay as summed (the open chunk); the others are carried to the
    /// columns' shift by the thread that summed them.
    open: Option<usize>,
    next: AtomicUsize,
    /// Each job's sums, empty until its thread sums them (each job is taken once, so no lock
    /// is ever contended).
    done: Vec<Mutex<Moments>>,
    plan: &'q ColumnPlan,
}

impl ChunkQueue<'_> {
    /// Sums chunks until none is left.
    fn work(&self, filler: &mut Filler<'_>, scratch: &mut BlockBuffer) {
        loop {
            let job = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(rows) = self.jobs.get(job) else {
                return;
            };
            let mut sums = self.done[job]
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            add_blocks(&mut sums, scratch, self.plan, filler, rows.clone());
            if self.open != Some(job) {
                sums.carry_with(&mut scratch.carry);
            }
        }
    }
}

/// The rows of `n` rows that fill whole blocks.
fn whole_blocks(n: usize) -> usize {
    n / BLOCK_ROWS * BLOCK_ROWS
}

/// The whole chunks of rows `from..to` (`from` on a chunk boundary), then the whole blocks
/// after them as one more range if there are any.
fn chunks(from: usize, to: usize) -> Vec<Range<usize>> {
    let whole = (to - from) / PARALLEL_CHUNK_ROWS;
    let mut jobs: Vec<Range<usize>> = (0..whole)
        .map(|c| from + c * PARALLEL_CHUNK_ROWS..from + (c + 1) * PARALLEL_CHUNK_ROWS)
        .collect();
    let start = from + whole * PARALLEL_CHUNK_ROWS;
    let blocks = whole_blocks(to - start);
    if blocks > 0 {
        jobs.push(start..start + blocks);
    }
    jobs
}

/// How many of rayon's workers, besides the caller, a fresh accumulator's first push of `rows`
/// rows sums with: one per chunk after the caller's, as many as the pool has.
pub(crate) fn helpers_for(rows: usize) -> usize {
    helpers(chunks(0, rows).len())
}

/// The workers besides the caller for `jobs` chunks.
fn helpers(jobs: usize) -> usize {
    rayon::current_num_threads().min(jobs).saturating_sub(1)
}

/// Adds the rows `rows` of a push (whole blocks) to `sums`, a block at a time.
fn add_blocks(
    sums: &mut Moments,
    scratch: &mut BlockBuffer,
    plan: &ColumnPlan,
    filler: &mut Filler<'_>,
    rows: Range<usize>,
) {
    debug_assert!(rows.len().is_multiple_of(BLOCK_ROWS));
    for start in rows.step_by(BLOCK_ROWS) {
        let block = start..start + BLOCK_ROWS;
        sums.add_block(scratch, BLOCK_ROWS, plan, &mut |j, column| {
            filler.fill(block.clone(), j, column);
        });
    }
}

#[cfg(test)]
mod tests;
