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

use faer::linalg::matmul::{
    self,
    triangular::{self, BlockStructure},
};
use faer::{Accum, Mat, Par};
use ndarray::{ArrayView1, ArrayView2, s};
use rayon::prelude::*;

use super::NormalEquations;
use crate::error::{CoreError, Result};
use crate::library::Features;

/// Rows per block of the accumulation: the block of `[Ψ | Y | 1]` (rows × columns) stays in L2
/// cache, and the first block's mean is the provisional shift.
pub(super) const BLOCK_ROWS: usize = 512;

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
    /// `−sᵀ` (1 × width), 0 for the ones column; set by the first block.
    neg_shift: Mat<f64>,
    /// The lower triangle of `A = Σ(z − s)(z − s)ᵀ`.
    sums: Mat<f64>,
    n_rows: usize,
    /// Scratch for one block of `Z` and a column of ones, allocated on the first push.
    block: Mat<f64>,
    ones_column: Mat<f64>,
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
            neg_shift: Mat::zeros(1, width),
            sums: Mat::zeros(width, width),
            n_rows: 0,
            block: Mat::new(),
            ones_column: Mat::new(),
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
        let mut evaluator = features.evaluator(x);
        for start in (0..x.nrows()).step_by(BLOCK_ROWS) {
            let end = (start + BLOCK_ROWS).min(x.nrows());
            self.push_block(end - start, |j, col| {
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
        for start in (0..psi.nrows()).step_by(BLOCK_ROWS) {
            let end = (start + BLOCK_ROWS).min(psi.nrows());
            self.push_block(end - start, |j, col| {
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
            self.neg_shift.copy_from(&other.neg_shift);
            self.sums.copy_from(&other.sums);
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
                    (self.neg_shift[(0, j)] - other.neg_shift[(0, j)]) + (db[j] - da[j])
                }
            })
            .collect();
        let delta: Vec<f64> = (0..self.width())
            .map(|j| if j == o { 1.0 } else { da[j] + mb / m * d[j] })
            .collect();
        let weight = ma * mb / m;
        for j in 0..self.width() {
            for i in j..self.width() {
                self.sums[(i, j)] = if i == o || j == o {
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
            .map(|j| delta[j] - self.neg_shift[(0, j)])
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
        self.sums.nrows()
    }

    /// An accumulator of no rows with the same columns.
    fn empty_like(&self) -> Self {
        let width = self.width();
        Self {
            neg_shift: Mat::zeros(1, width),
            sums: Mat::zeros(width, width),
            n_rows: 0,
            block: Mat::new(),
            ones_column: Mat::new(),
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
        self.sums[(i.max(j), i.min(j))]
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
    /// of `[Ψ | Y]` (every column but the ones) for those rows.
    ///
    /// The block `Z_b` is shifted by `s` (a rank-one update `Z_b −= 1·sᵀ` by faer's matmul,
    /// whose kernels dispatch to the machine's widest SIMD: loops of our own compile for
    /// baseline x86-64, and summing and shifting every column that way cost twice as much),
    /// and one lower-triangular product accumulates `Z_bᵀZ_b` — ΨᵀΨ, YᵀΨ, yᵀy and, through
    /// the ones, the shifted sums and the row count in a single gemm call, which keeps the
    /// microkernel busy on the target columns too.
    fn push_block(&mut self, rows: usize, mut fill: impl FnMut(usize, &mut [f64])) {
        debug_assert!((1..=BLOCK_ROWS).contains(&rows));
        let width = self.width();
        if self.block.nrows() == 0 {
            self.block = Mat::zeros(BLOCK_ROWS, width);
            self.block.col_as_slice_mut(self.ones).fill(1.0);
            self.ones_column = Mat::ones(BLOCK_ROWS, 1);
        }
        let first = self.n_rows == 0;
        for j in (0..self.n_terms + self.n_targets).filter(|&j| j != self.ones) {
            let col = &mut self.block.col_as_slice_mut(j)[..rows];
            fill(j, col);
            if first {
                self.neg_shift[(0, j)] = -col.iter().sum::<f64>() / rows as f64;
            }
        }
        let mut b = self.block.as_mut().subrows_mut(0, rows);
        matmul::matmul(
            b.as_mut(),
            Accum::Add,
            self.ones_column.as_ref().subrows(0, rows),
            self.neg_shift.as_ref(),
            1.0,
            Par::Seq,
        );
        let b = b.as_ref();
        triangular::matmul(
            self.sums.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            b.transpose(),
            BlockStructure::Rectangular,
            b,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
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
mod tests {
    use super::*;
    use crate::term::Term;
    use ndarray::Array2;
    use proptest::prelude::*;

    /// Every monomial of degree ≤ 2 in `n_inputs` inputs, the constant first.
    fn quadratic(n_inputs: usize) -> Features {
        let mut terms = vec![Term::Constant];
        terms.extend((0..n_inputs).map(Term::linear));
        for i in 0..n_inputs {
            for j in i..n_inputs {
                let factors = if i == j {
                    vec![(i, 2)]
                } else {
                    vec![(i, 1), (j, 1)]
                };
                terms.push(Term::Monomial { factors });
            }
        }
        Features::new(terms, n_inputs).unwrap()
    }

    /// Positions near 1000 mm with a spread of ~10 mm (and drifting), an angle near 0: the
    /// raw second moments of the products are ~10⁸ times their spread's.
    fn offset_data(m: usize) -> (Array2<f64>, Array2<f64>) {
        let x = Array2::from_shape_fn((m, 3), |(i, j)| {
            let t = i as f64;
            [
                1000.0 + 10.0 * (t / 97.0).sin() + t * 1e-3,
                -1000.0 + 10.0 * (t / 31.0).cos(),
                5.0 * (t / 13.0).sin(),
            ][j]
        });
        let y = Array2::from_shape_fn((m, 2), |(i, t)| {
            1.001 * x[(i, t)] + 1e-4 * x[(i, 0)] * x[(i, 1)] + ((i * 7) % 11) as f64 * 0.01
        });
        (x, y)
    }

    /// Σ of `values` with Neumaier's compensation.
    fn compensated(values: impl Iterator<Item = f64>) -> f64 {
        let (mut sum, mut carry) = (0.0_f64, 0.0_f64);
        for v in values {
            let t = sum + v;
            carry += if sum.abs() >= v.abs() {
                (sum - t) + v
            } else {
                (v - t) + sum
            };
            sum = t;
        }
        sum + carry
    }

    /// The columns of `[Ψ | Y]`, materialised.
    fn columns(f: &Features, x: &Array2<f64>, y: &Array2<f64>) -> Vec<Vec<f64>> {
        let psi = f.eval(x.view()).unwrap();
        psi.columns()
            .into_iter()
            .chain(y.columns())
            .map(|c| c.to_vec())
            .collect()
    }

    /// Entry (i, j) of `[Ψ | Y]`'s centred moments from `ne`, either block.
    fn centred_entry(ne: &NormalEquations, i: usize, j: usize) -> f64 {
        let n = ne.n_terms();
        match (i < n, j < n) {
            (true, true) => ne.centered_gram()[(i, j)],
            (true, false) => ne.centered_xty()[(i, j - n)],
            (false, true) => ne.centered_xty()[(j, i - n)],
            (false, false) => ne.centered_yty()[i - n],
        }
    }

    /// Entry (i, j) of `[Ψ | Y]`'s raw moments from `ne` (the targets' diagonal only).
    fn raw_entry(ne: &NormalEquations, i: usize, j: usize) -> f64 {
        let n = ne.n_terms();
        match (i < n, j < n) {
            (true, true) => ne.gram()[(i, j)],
            (true, false) => ne.xty()[(i, j - n)],
            (false, true) => ne.xty()[(j, i - n)],
            (false, false) => ne.yty()[i - n],
        }
    }

    /// The pairs (i, j) of `[Ψ | Y]` that the normal equations hold.
    fn entries(ne: &NormalEquations) -> impl Iterator<Item = (usize, usize)> {
        let (n, k) = (ne.n_terms(), ne.n_targets());
        (0..n + k).flat_map(move |i| {
            (0..n + k)
                .map(move |j| (i, j))
                .filter(move |&(i, j)| i < n || j < n || i == j)
        })
    }

    /// The largest difference of every sum between `a` and `b`, relative to the scale of the
    /// entry (√(M_ii·M_jj) for centred moments, √(G_ii·G_jj) for raw ones, |mean| or the spread
    /// for means).
    fn worst_difference(a: &NormalEquations, b: &NormalEquations) -> f64 {
        assert_eq!((a.n_rows(), a.n_terms()), (b.n_rows(), b.n_terms()));
        let mut worst = 0.0_f64;
        for (i, j) in entries(a) {
            let c = (centred_entry(b, i, i) * centred_entry(b, j, j)).sqrt();
            if c > 0.0 {
                worst = worst.max((centred_entry(a, i, j) - centred_entry(b, i, j)).abs() / c);
            } else {
                assert_eq!(
                    centred_entry(a, i, j),
                    0.0,
                    "the constant's centred {i},{j}"
                );
            }
            let r = (raw_entry(b, i, i) * raw_entry(b, j, j)).sqrt();
            worst = worst.max((raw_entry(a, i, j) - raw_entry(b, i, j)).abs() / r);
        }
        let m = a.n_rows() as f64;
        for (j, (ma, mb)) in a.means().iter().zip(b.means()).enumerate() {
            let spread = (b.centered_gram()[(j, j)] / m).sqrt();
            worst = worst.max((ma - mb).abs() / mb.abs().max(spread));
        }
        for (t, (ma, mb)) in a.target_means().iter().zip(b.target_means()).enumerate() {
            let spread = (b.centered_yty()[t] / m).sqrt();
            worst = worst.max((ma - mb).abs() / mb.abs().max(spread));
        }
        worst
    }

    fn rows(a: &Array2<f64>, r: std::ops::Range<usize>) -> ArrayView2<'_, f64> {
        a.slice(s![r, ..])
    }

    /// Accumulators of the consecutive row ranges cut at `cuts` (sorted, within 0..=m).
    fn parts(
        f: &Features,
        x: &Array2<f64>,
        y: &Array2<f64>,
        cuts: &[usize],
    ) -> Vec<GramAccumulator> {
        let bounds: Vec<usize> = std::iter::once(0)
            .chain(cuts.iter().copied())
            .chain(std::iter::once(x.nrows()))
            .collect();
        bounds
            .windows(2)
            .map(|w| {
                let mut acc = GramAccumulator::for_features(f, y.ncols());
                acc.push(f, rows(x, w[0]..w[1]), rows(y, w[0]..w[1]))
                    .unwrap();
                acc
            })
            .collect()
    }

    #[test]
    fn centred_moments_match_a_compensated_two_pass_reference_after_merges() {
        let (x, y) = offset_data(5000);
        let f = quadratic(3);
        let cols = columns(&f, &x, &y);
        let m = x.nrows() as f64;
        let means: Vec<f64> = cols
            .iter()
            .map(|c| compensated(c.iter().copied()) / m)
            .collect();
        let moment = |i: usize, j: usize| {
            compensated(
                cols[i]
                    .iter()
                    .zip(&cols[j])
                    .map(|(a, b)| (a - means[i]) * (b - means[j])),
            )
        };
        let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        // Seven parts of uneven sizes merged out of order: the last first, then the rest.
        let mut p = parts(&f, &x, &y, &[3, 700, 701, 2048, 3333, 4999]);
        let mut merged = p.pop().unwrap();
        for part in p.iter().rev() {
            merged.merge(part).unwrap();
        }
        let merged = merged.finish().unwrap();
        for ne in [&once, &merged] {
            let mut worst = 0.0_f64;
            for (i, j) in entries(ne) {
                let reference = if i == 0 || j == 0 { 0.0 } else { moment(i, j) };
                let scale = (moment(i, i) * moment(j, j)).sqrt().max(f64::MIN_POSITIVE);
                worst = worst.max((centred_entry(ne, i, j) - reference).abs() / scale);
            }
            // ε·|μ|/σ ≈ 2e-16·10⁶/10⁴ for the products of positions: ~1e-14 expected.
            assert!(worst < 1e-11, "centred moments off by {worst:e}");
            for (j, mean) in ne.means().iter().enumerate() {
                let error = (mean - means[j]).abs() / means[j].abs().max(1.0);
                // Summation over 5000 rows: a few ε·√m.
                assert!(error < 1e-13, "mean {j} off by {error:e}");
            }
        }
        assert!(worst_difference(&merged, &once) < 1e-12);
    }

    #[test]
    fn finish_leaves_the_sums_to_extend() {
        // An expanding window: finish after 2000 rows, push the next 1000, finish again.
        let (x, y) = offset_data(3000);
        let f = quadratic(3);
        let mut acc = GramAccumulator::for_features(&f, 2);
        acc.push(&f, rows(&x, 0..2000), rows(&y, 0..2000)).unwrap();
        let first = acc.finish().unwrap();
        acc.push(&f, rows(&x, 2000..3000), rows(&y, 2000..3000))
            .unwrap();
        let second = acc.finish().unwrap();
        assert_eq!(first.n_rows(), 2000);
        let head = NormalEquations::accumulate(&f, rows(&x, 0..2000), rows(&y, 0..2000)).unwrap();
        assert_eq!(first.gram(), head.gram());
        let all = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        // Blocks start at rows 0, 512, …, 1536, 2000, 2512: the same shift, other blocks.
        assert!(worst_difference(&second, &all) < 1e-12);
        assert_eq!(acc.n_rows(), 3000);
    }

    #[test]
    fn the_design_path_equals_the_features_path() {
        let (x, y) = offset_data(1500);
        let f = quadratic(3);
        let psi = f.eval(x.view()).unwrap();
        let by_features = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        let by_design = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        assert!(worst_difference(&by_design, &by_features) < 1e-12);
        // The design's constant column can serve as the ones (the same sums exactly).
        let mut acc = GramAccumulator::new(f.n_terms(), 2, Some(0)).unwrap();
        acc.push_design(psi.view(), y.view()).unwrap();
        assert_eq!(acc.finish().unwrap().gram(), by_features.gram());
    }

    #[test]
    fn parallel_accumulation_does_not_depend_on_the_thread_count() {
        let (x, y) = offset_data(3 * PARALLEL_CHUNK_ROWS + 123);
        let f = quadratic(3);
        let in_pool = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut acc = GramAccumulator::for_features(&f, 2);
                acc.par_push(&f, x.view(), y.view()).unwrap();
                acc.finish().unwrap()
            })
        };
        let (one, three) = (in_pool(1), in_pool(3));
        assert_eq!(one.gram(), three.gram());
        assert_eq!(one.centered_xty(), three.centered_xty());
        assert_eq!(one.means(), three.means());
        let serial = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        assert!(worst_difference(&one, &serial) < 1e-12);
    }

    #[test]
    fn bad_shapes_and_constants_are_refused_naming_what_is_wrong() {
        let f = quadratic(2);
        let x = Array2::<f64>::ones((4, 2));
        let y = Array2::<f64>::ones((4, 1));
        let e = GramAccumulator::new(3, 1, Some(3)).unwrap_err().to_string();
        assert!(e.contains("`constant`") && e.contains("n_terms = 3"), "{e}");
        let mut acc = GramAccumulator::for_features(&f, 1);
        let e = acc.finish().unwrap_err().to_string();
        assert!(e.contains("no data rows"), "{e}");
        let e = acc
            .push(&quadratic(3), x.view(), y.view())
            .unwrap_err()
            .to_string();
        assert!(e.contains("6 terms but the library has 10"), "{e}");
        let e = acc
            .push(&f, x.view(), Array2::ones((4, 2)).view())
            .unwrap_err()
            .to_string();
        assert!(e.contains("1 targets but the data have 2"), "{e}");
        let e = acc
            .push(&f, x.view(), Array2::ones((3, 1)).view())
            .unwrap_err()
            .to_string();
        assert!(e.contains("4 rows but targets have 3"), "{e}");
        let mut psi = f.eval(x.view()).unwrap();
        psi[(2, 0)] = 0.5;
        let e = acc
            .push_design(psi.view(), y.view())
            .unwrap_err()
            .to_string();
        assert!(e.contains("`psi`") && e.contains("row 2, column 0"), "{e}");
        let other = GramAccumulator::new(6, 1, None).unwrap();
        let e = acc.merge(&other).unwrap_err().to_string();
        assert!(e.contains("cannot merge"), "{e}");
        // The library's constant must be where the accumulator takes it.
        let mut acc = GramAccumulator::new(6, 1, Some(1)).unwrap();
        let e = acc.push(&f, x.view(), y.view()).unwrap_err().to_string();
        assert!(e.contains("term 1 is not constant"), "{e}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Pushing all rows at once, pushing them in pieces cut anywhere, and merging the
        /// pieces' accumulators in any order agree to 1e-12 relative.
        #[test]
        fn pushes_and_merges_in_any_order_agree(
            mut cuts in proptest::collection::vec(0usize..=2600, 0..6),
            order_seed in any::<u64>(),
        ) {
            let (x, y) = offset_data(2600);
            let f = quadratic(3);
            cuts.sort_unstable();
            let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();

            let mut pushed = GramAccumulator::for_features(&f, 2);
            let mut start = 0;
            for &cut in cuts.iter().chain(std::iter::once(&2600)) {
                pushed.push(&f, rows(&x, start..cut), rows(&y, start..cut)).unwrap();
                start = cut;
            }
            let pushed = pushed.finish().unwrap();
            prop_assert!(worst_difference(&pushed, &once) < 1e-12);

            // The parts in an order drawn from the seed (a deterministic shuffle).
            let mut p = parts(&f, &x, &y, &cuts);
            let mut state = order_seed | 1;
            for i in (1..p.len()).rev() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                p.swap(i, (state % (i as u64 + 1)) as usize);
            }
            let mut merged = GramAccumulator::for_features(&f, 2);
            for part in &p {
                merged.merge(part).unwrap();
            }
            let merged = merged.finish().unwrap();
            prop_assert!(worst_difference(&merged, &once) < 1e-12);
        }
    }
}
