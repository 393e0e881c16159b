//! [`GramAccumulator`]: the one place where the sums behind [`NormalEquations`] are formed.
//!
//! Rows of `Z = [Ψ | Y | 1]` are summed as `A = Σ(z − s)(z − s)ᵀ` about a provisional shift
//! `s`, the mean of the first block of rows the accumulator sees (the column of ones rides
//! along unshifted, so `A` also holds `S = Σ(z − s)` and the row count). With `δ = S/m = z̄ − s`
//! the centred moments are `M = A − m·δδᵀ`; that correction cancels only as far as δ is large
//! against the spread σ, and it cannot be: the first block (b rows) has mean s, so
//! `σ² ≥ (b/m)·δ²`, i.e. `(δ/σ)² ≤ m/b` — at most ~90 rounding units for the paper's 44 485
//! rows in blocks of 512, however the data drift.
//!
//! Accumulators of disjoint rows combine by the pairwise update of Chan, Golub and LeVeque
//! (`M = M_a + M_b + (m_a·m_b/m)·ddᵀ`, `d = z̄_b − z̄_a`), re-expressed about the left operand's
//! shift. That shift is the mean of the first block of rows the left operand saw, which the
//! merged rows include, so the bound above still holds for the merged sums.

mod kernel;
mod plan;

use faer::Mat;
use ndarray::{ArrayView1, ArrayView2, s};
use rayon::prelude::*;

use super::NormalEquations;
use crate::error::{CoreError, Result};
use crate::library::Features;
use plan::ColumnPlan;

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

/// Rows per chunk of [`GramAccumulator::par_push`]: fixed, so the chunks — and the result —
/// do not depend on the number of threads.
pub const PARALLEL_CHUNK_ROWS: usize = 32_768;

/// Sums ΨᵀΨ, ΨᵀY and yᵀy, raw and centred, with the column means, over rows pushed a block at
/// a time; [`GramAccumulator::finish`] turns them into [`NormalEquations`].
///
/// Pushing rows extends the sums (an expanding window keeps its accumulator and pushes the next
/// rows), [`GramAccumulator::merge`] adds another accumulator's rows exactly up to rounding, in
/// any order to about 1e-12 relative, and [`GramAccumulator::finish`] leaves the accumulator
/// as it was. The first block pushed (up to 512 rows) sets the provisional shift the centred
/// moments are taken about, so it should hold a few hundred rows where the data have them:
/// the centred moments lose at most `m/b` rounding units for a first block of `b` rows.
///
/// ```
/// use ndarray::array;
/// use sins_core::{Features, GramAccumulator, NormalEquations, Term};
///
/// let f = Features::new(vec![Term::Constant, Term::linear(0)], 1).unwrap();
/// let x = array![[1.0], [2.0], [4.0]];
/// let y = array![[3.0], [5.0], [9.0]];
/// let mut acc = GramAccumulator::for_features(&f, 1);
/// acc.push(&f, x.slice(ndarray::s![..2, ..]), y.slice(ndarray::s![..2, ..])).unwrap();
/// let two = acc.finish().unwrap();
/// acc.push(&f, x.slice(ndarray::s![2.., ..]), y.slice(ndarray::s![2.., ..])).unwrap();
/// let all = acc.finish().unwrap();
/// assert_eq!((two.n_rows(), all.n_rows()), (2, 3));
/// assert_eq!(all.gram()[(1, 1)], 21.0);
/// // All rows in one push: the same sums up to rounding (another provisional shift).
/// let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
/// assert!((once.xty()[(1, 0)] - 49.0).abs() < 1e-12 * 49.0);
/// assert!((all.xty()[(1, 0)] - 49.0).abs() < 1e-12 * 49.0);
/// ```
#[derive(Debug, Clone)]
pub struct GramAccumulator {
    n_terms: usize,
    n_targets: usize,
    /// The column of `Z` holding ones: Ψ's constant term, or one more column after Y.
    ones: usize,
    /// `−s`, one per column of `Z`, 0 for the ones column; set by the first block.
    neg_shift: Vec<f64>,
    /// The lower triangle of `A = Σ(z − s)(z − s)ᵀ`, column-major, width × width.
    sums: Vec<f64>,
    n_rows: usize,
    /// Scratch for one block of `Z`, column by column, allocated on the first push with room to
    /// start on a cache line.
    block: Vec<f64>,
}

impl GramAccumulator {
    /// An empty accumulator for `n_terms` columns of Ψ and `n_targets` targets. `constant`
    /// names a column of Ψ that is exactly 1 on every row (the intercept), which then serves as
    /// the column of ones; `None` adds one.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when `constant` is not below `n_terms`.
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
        let width = n_terms + n_targets + usize::from(constant.is_none());
        Ok(Self {
            n_terms,
            n_targets,
            ones,
            neg_shift: vec![0.0; width],
            sums: vec![0.0; width * width],
            n_rows: 0,
            block: Vec::new(),
        })
    }

    /// An empty accumulator for the terms of `features` and `n_targets` targets, whose constant
    /// term (if any) serves as the column of ones.
    pub fn for_features(features: &Features, n_targets: usize) -> Self {
        let constant = features.terms().iter().position(|t| t.is_constant());
        Self::new(features.n_terms(), n_targets, constant).expect("the constant is a term")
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
        let n = self.n_terms;
        let plan = ColumnPlan::new(features);
        let mut evaluator = features.evaluator(x);
        for start in (0..x.nrows()).step_by(BLOCK_ROWS) {
            let end = (start + BLOCK_ROWS).min(x.nrows());
            self.push_block(end - start, &plan, &mut |j, col| {
                if j < n {
                    evaluator.column_into(start..end, j, col);
                } else {
                    copy_into(col, y.slice(s![start..end, j - n]));
                }
            });
        }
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
        let n = self.n_terms;
        let plan = ColumnPlan::default();
        for start in (0..psi.nrows()).step_by(BLOCK_ROWS) {
            let end = (start + BLOCK_ROWS).min(psi.nrows());
            self.push_block(end - start, &plan, &mut |j, col| {
                let src = if j < n {
                    psi.slice(s![start..end, j])
                } else {
                    y.slice(s![start..end, j - n])
                };
                copy_into(col, src);
            });
        }
        Ok(())
    }

    /// Adds the rows of `x` and `y` as [`GramAccumulator::push`] does, in parallel: the rows are
    /// cut into chunks of [`PARALLEL_CHUNK_ROWS`], each accumulated on its own (on rayon's
    /// pool), and the chunks merged into `self` in row order — so the sums do not depend on
    /// the number of threads (they differ from [`GramAccumulator::push`]'s by rounding).
    ///
    /// # Errors
    /// As [`GramAccumulator::push`].
    pub fn par_push(
        &mut self,
        features: &Features,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
    ) -> Result<()> {
        features.check_inputs(x)?;
        self.check_targets(x.nrows(), y)?;
        let m = x.nrows();
        let chunks: Vec<Self> = (0..m.div_ceil(PARALLEL_CHUNK_ROWS))
            .into_par_iter()
            .map(|c| {
                let rows = c * PARALLEL_CHUNK_ROWS..((c + 1) * PARALLEL_CHUNK_ROWS).min(m);
                let mut chunk = self.empty_like();
                chunk.push(
                    features,
                    x.slice(s![rows.clone(), ..]),
                    y.slice(s![rows, ..]),
                )?;
                Ok(chunk)
            })
            .collect::<Result<_>>()?;
        chunks.iter().try_for_each(|chunk| self.merge(chunk))
    }

    /// Adds the rows summed by `other` (rows disjoint from `self`'s), by the pairwise update of
    /// the centred moments about `self`'s shift.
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
        if other.n_rows == 0 {
            return Ok(());
        }
        if self.n_rows == 0 {
            self.neg_shift.copy_from_slice(&other.neg_shift);
            self.sums.copy_from_slice(&other.sums);
            self.n_rows = other.n_rows;
            return Ok(());
        }
        let (ma, mb) = (self.n_rows as f64, other.n_rows as f64);
        let m = ma + mb;
        let (da, db) = (self.deltas(), other.deltas());
        let o = self.ones;
        // d = z̄_b − z̄_a = (s_b − s_a) + (δ_b − δ_a); the new δ about s_a is δ_a + (m_b/m)·d.
        let d: Vec<f64> = (0..self.width())
            .map(|j| {
                if j == o {
                    0.0
                } else {
                    (self.neg_shift[j] - other.neg_shift[j]) + (db[j] - da[j])
                }
            })
            .collect();
        let delta: Vec<f64> = (0..self.width())
            .map(|j| if j == o { 1.0 } else { da[j] + mb / m * d[j] })
            .collect();
        let weight = ma * mb / m;
        let width = self.width();
        for j in 0..width {
            for i in j..width {
                self.sums[i + j * width] = if i == o || j == o {
                    // m·δ_j; m itself on the diagonal (δ_o = 1).
                    m * delta[i] * delta[j]
                } else {
                    let centred =
                        self.centred(&da, i, j) + other.centred(&db, i, j) + weight * d[i] * d[j];
                    centred + m * delta[i] * delta[j]
                };
            }
        }
        self.n_rows += other.n_rows;
        Ok(())
    }

    /// The normal equations of the rows pushed so far; the accumulator is left as it was, so it
    /// can be extended and finished again.
    ///
    /// # Errors
    /// [`CoreError::Empty`] when no rows have been pushed.
    pub fn finish(&self) -> Result<NormalEquations> {
        if self.n_rows == 0 {
            return Err(CoreError::Empty("the training data".into()));
        }
        let (n, k, o) = (self.n_terms, self.n_targets, self.ones);
        let m = self.n_rows as f64;
        let delta = self.deltas();
        let mean: Vec<f64> = (0..self.width())
            .map(|j| delta[j] - self.neg_shift[j])
            .collect();
        let centred = |i: usize, j: usize| {
            if i == o || j == o {
                // The constant: no spread, exactly.
                0.0
            } else {
                self.centred(&delta, i, j)
            }
        };
        let raw = |i: usize, j: usize| centred(i, j) + m * mean[i] * mean[j];
        Ok(NormalEquations {
            gram: Mat::from_fn(n, n, raw),
            xty: Mat::from_fn(n, k, |j, t| raw(n + t, j)),
            yty: (0..k).map(|t| raw(n + t, n + t)).collect(),
            centered_gram: Mat::from_fn(n, n, centred),
            centered_xty: Mat::from_fn(n, k, |j, t| centred(n + t, j)),
            centered_yty: (0..k).map(|t| centred(n + t, n + t)).collect(),
            means: mean[..n].to_vec(),
            target_means: mean[n..n + k].to_vec(),
            n_rows: self.n_rows,
        })
    }

    /// Number of rows summed so far.
    pub fn n_rows(&self) -> usize {
        self.n_rows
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
        self.neg_shift.len()
    }

    /// An accumulator of no rows with the same columns.
    fn empty_like(&self) -> Self {
        let width = self.width();
        Self {
            neg_shift: vec![0.0; width],
            sums: vec![0.0; width * width],
            n_rows: 0,
            block: Vec::new(),
            ..*self
        }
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

    /// `A_ij`, either triangle.
    fn shifted(&self, i: usize, j: usize) -> f64 {
        self.sums[i.max(j) + i.min(j) * self.width()]
    }

    /// `δ = S/m`, the means about the shift (1 for the ones column).
    fn deltas(&self) -> Vec<f64> {
        let m = self.n_rows as f64;
        (0..self.width())
            .map(|j| self.shifted(self.ones, j) / m)
            .collect()
    }

    /// `M_ij = A_ij − m·δ_iδ_j`, given `delta` from [`Self::deltas`].
    fn centred(&self, delta: &[f64], i: usize, j: usize) -> f64 {
        self.shifted(i, j) - self.n_rows as f64 * delta[i] * delta[j]
    }

    /// Adds one block of `rows` (1 ..= [`BLOCK_ROWS`]) rows; `fill(j, column)` writes column j
    /// of `[Ψ | Y]` for those rows, for every column but the ones and the products of the
    /// `plan`, which the [`kernel`] forms from earlier columns.
    ///
    /// The kernel also sets the shift `s` if this is the first block, shifts the block by it
    /// and adds its lower-triangular `Z_bᵀZ_b` — ΨᵀΨ, YᵀΨ, yᵀy and, through the ones, the
    /// shifted sums and the row count — to the sums.
    fn push_block(&mut self, rows: usize, plan: &ColumnPlan, fill: &mut kernel::Fill<'_>) {
        debug_assert!((1..=BLOCK_ROWS).contains(&rows));
        let width = self.width();
        if self.block.is_empty() {
            self.block = vec![0.0; BLOCK_LD * width + kernel::MAX_LANES];
        }
        // Where the block's first cache line starts (at most a line's doubles in).
        let start = self
            .block
            .as_ptr()
            .align_offset(CACHE_LINE)
            .min(kernel::MAX_LANES);
        let block = kernel::Block {
            data: &mut self.block[start..],
            ld: BLOCK_LD,
            width,
            rows,
            ones: self.ones,
        };
        let pass = kernel::Pass {
            plan,
            neg_shift: &mut self.neg_shift,
            set_shift: self.n_rows == 0,
            sums: &mut self.sums,
        };
        kernel::accumulate(block, pass, fill);
        self.n_rows += rows;
    }
}

/// Copies a (possibly strided) column into the head of a contiguous slice.
pub(super) fn copy_into(dst: &mut [f64], src: ArrayView1<'_, f64>) {
    match src.as_slice() {
        Some(src) => dst[..src.len()].copy_from_slice(src),
        None => dst.iter_mut().zip(src).for_each(|(d, v)| *d = *v),
    }
}

#[cfg(test)]
mod tests;
