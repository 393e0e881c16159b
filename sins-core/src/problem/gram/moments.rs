//! [`Moments`]: the sums `A = Σ(z − s)(z − s)ᵀ` of some rows of `Z = [Ψ | Y | 1]` about one
//! provisional shift `s`, extended a block at a time, merged pairwise, and turned into
//! [`NormalEquations`]. A polynomial library's chunk is summed about its inputs' shift
//! instead ([`super::shared`]) and carried to that form before it is merged.

use std::borrow::Cow;
use std::sync::Arc;

use faer::Mat;

use super::kernel;
use super::plan::ColumnPlan;
use super::shared::{CarryScratch, SharedMoments};
use super::{BLOCK_LD, CACHE_LINE};
use crate::problem::NormalEquations;

/// The lower triangle of `A` for the rows summed so far, the shift `s` (set by the first block)
/// and the row count.
#[derive(Debug, Clone)]
pub(super) struct Moments {
    /// The column of `Z` holding ones.
    ones: usize,
    /// `−s`, one per column of `Z`, 0 for the ones column.
    neg_shift: Vec<f64>,
    /// The lower triangle of `A`, column-major, width × width.
    sums: Vec<f64>,
    n_rows: usize,
    /// `Some` while the sums are those of the library's columns about the inputs' shift (the
    /// representatives of their shared moments only); carried to `A` by
    /// [`Moments::carry_to_column_shift`].
    about_inputs: Option<Arc<SharedMoments>>,
}

impl Moments {
    /// No rows yet, for `width` columns with ones in column `ones`.
    pub(super) fn new(width: usize, ones: usize) -> Self {
        Self {
            ones,
            neg_shift: vec![0.0; width],
            sums: vec![0.0; width * width],
            n_rows: 0,
            about_inputs: None,
        }
    }

    pub(super) fn n_rows(&self) -> usize {
        self.n_rows
    }

    pub(super) fn is_empty(&self) -> bool {
        self.n_rows == 0
    }

    /// Forgets every row (the next block sets a new shift).
    pub(super) fn clear(&mut self) {
        self.neg_shift.fill(0.0);
        self.sums.fill(0.0);
        self.n_rows = 0;
        self.about_inputs = None;
    }

    fn width(&self) -> usize {
        self.neg_shift.len()
    }

    /// Adds one block of `rows` (1 ..= [`super::BLOCK_ROWS`]) rows, formed in `scratch`;
    /// `fill(j, column)` writes column j of `[Ψ | Y]` for those rows, for every column but the
    /// ones and the products of the `plan`, which the [`kernel`] forms from earlier columns.
    ///
    /// The kernel also sets the shift `s` if this is the first block, shifts the block by it
    /// and adds its lower-triangular `Z_bᵀZ_b` — ΨᵀΨ, YᵀΨ, yᵀy and, through the ones, the
    /// shifted sums and the row count — to the sums. The first block of a polynomial
    /// library's `plan` starts sums about the inputs' shift, which its later blocks extend; a
    /// block of another library carries them to `A` first.
    pub(super) fn add_block(
        &mut self,
        scratch: &mut BlockBuffer,
        rows: usize,
        plan: &ColumnPlan,
        fill: &mut kernel::Fill<'_>,
    ) {
        debug_assert!((1..=super::BLOCK_ROWS).contains(&rows));
        if self.n_rows == 0 {
            self.about_inputs = plan.shared().cloned();
        } else if let Some(mine) = &self.about_inputs
            && !plan.shared().is_some_and(|theirs| theirs.same_as(mine))
        {
            self.carry_to_column_shift();
        }
        let width = self.width();
        let block = kernel::Block {
            data: scratch.columns(width),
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
            about_inputs: self.about_inputs.as_deref().map(SharedMoments::tiles),
        };
        kernel::accumulate(block, pass, fill);
        self.n_rows += rows;
    }

    /// Adds the rows summed by `other` (disjoint from these), by the pairwise update of
    /// Chan, Golub and LeVeque (`M = M_a + M_b + (m_a·m_b/m)·ddᵀ`, `d = z̄_b − z̄_a`)
    /// re-expressed about this shift. Merging into no rows copies `other`.
    pub(super) fn merge(&mut self, other: &Self) {
        debug_assert_eq!((self.width(), self.ones), (other.width(), other.ones));
        if other.n_rows == 0 {
            return;
        }
        if self.n_rows == 0 {
            self.clone_from(other);
            self.carry_to_column_shift();
            return;
        }
        self.carry_to_column_shift();
        let other = other.about_column_shift();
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
        // Column by column of the triangle, contiguous (so the loop vectorises): the centred
        // sums M_a + M_b + w·ddᵀ, back about this shift.
        for j in 0..width {
            let below = j..width;
            let a = &mut self.sums[j * width..][below.clone()];
            let b = &other.sums[j * width..][below.clone()];
            let by_row = da[below.clone()]
                .iter()
                .zip(&db[below.clone()])
                .zip(d[below.clone()].iter().zip(&delta[below]));
            for ((sa, sb), ((dai, dbi), (di, deltai))) in a.iter_mut().zip(b).zip(by_row) {
                let centred =
                    (*sa - ma * dai * da[j]) + (sb - mb * dbi * db[j]) + weight * di * d[j];
                *sa = centred + m * deltai * delta[j];
            }
        }
        // The ones' row: m·δ_j; m itself on the diagonal (δ_o = 1).
        for j in 0..width {
            self.sums[o.max(j) + o.min(j) * width] = m * delta[o] * delta[j];
        }
        self.n_rows += other.n_rows;
    }

    /// The normal equations of these rows (at least one), for `n` terms and `k` targets.
    pub(super) fn normal_equations(&self, n: usize, k: usize) -> NormalEquations {
        debug_assert!(self.n_rows > 0);
        let this = self.about_column_shift();
        this.column_shift_normal_equations(n, k)
    }

    /// Carries sums about the inputs' shift to `A` about the columns' shift; sums already
    /// there stay as they are.
    pub(super) fn carry_to_column_shift(&mut self) {
        self.carry_with(&mut CarryScratch::default());
    }

    /// [`Moments::carry_to_column_shift`] in `scratch`'s buffers (a thread's, from chunk to
    /// chunk), which get this sums' old buffers back.
    pub(super) fn carry_with(&mut self, scratch: &mut CarryScratch) {
        if let Some(shared) = self.about_inputs.take() {
            shared.carry(&self.sums, &self.neg_shift, scratch);
            std::mem::swap(&mut self.sums, &mut scratch.sums);
            std::mem::swap(&mut self.neg_shift, &mut scratch.shift);
        }
    }

    /// These sums about the columns' shift: borrowed if they are, carried in a copy if not.
    fn about_column_shift(&self) -> Cow<'_, Self> {
        if self.about_inputs.is_none() {
            Cow::Borrowed(self)
        } else {
            let mut copy = self.clone();
            copy.carry_to_column_shift();
            Cow::Owned(copy)
        }
    }

    /// [`Self::normal_equations`] of sums about the columns' shift.
    fn column_shift_normal_equations(&self, n: usize, k: usize) -> NormalEquations {
        debug_assert!(self.about_inputs.is_none());
        let o = self.ones;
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
        NormalEquations {
            gram: Mat::from_fn(n, n, raw),
            xty: Mat::from_fn(n, k, |j, t| raw(n + t, j)),
            yty: (0..k).map(|t| raw(n + t, n + t)).collect(),
            centered_gram: Mat::from_fn(n, n, centred),
            centered_xty: Mat::from_fn(n, k, |j, t| centred(n + t, j)),
            centered_yty: (0..k).map(|t| centred(n + t, n + t)).collect(),
            means: mean[..n].to_vec(),
            target_means: mean[n..n + k].to_vec(),
            n_rows: self.n_rows,
        }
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
}

/// Room for one block of `Z`, column by column (`BLOCK_LD` doubles each), starting on a cache
/// line; allocated on first use, so that accumulators which never sum a block cost nothing.
#[derive(Debug, Default)]
pub(super) struct BlockBuffer {
    data: Vec<f64>,
    /// The buffers of carrying the chunks this thread sums ([`Moments::carry_with`]).
    pub(super) carry: CarryScratch,
}

/// Scratch holds nothing worth keeping: a copy starts without it (copies of accumulators are
/// taken at every fold's end).
impl Clone for BlockBuffer {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl BlockBuffer {
    /// Sizes the carry's buffers for `plan` ahead of the first chunk, so that a helper thread
    /// given this buffer allocates none itself.
    pub(super) fn prepare_carry(&mut self, plan: &ColumnPlan) {
        if let Some(shared) = plan.shared()
            && self.carry.sums.capacity() == 0
        {
            self.carry = shared.carry_scratch();
        }
    }

    /// The block's `width` columns, each `BLOCK_LD` doubles, the first on a cache line.
    pub(super) fn columns(&mut self, width: usize) -> &mut [f64] {
        let len = BLOCK_LD * width;
        if self.data.len() < len + kernel::MAX_LANES {
            self.data = vec![0.0; len + kernel::MAX_LANES];
        }
        // Where the block's first cache line starts (at most a line's doubles in).
        let start = self
            .data
            .as_ptr()
            .align_offset(CACHE_LINE)
            .min(kernel::MAX_LANES);
        &mut self.data[start..start + len]
    }
}
