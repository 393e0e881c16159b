//! [`Design`]: the data behind a problem, from which a solver materialises columns of Ψ or the
//! triangular factor R of `[Ψ | Y]`.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::{Mat, Par};
use ndarray::{ArrayView2, s};

use super::gram::copy_into;
use crate::library::Features;

/// The data behind a problem, so a solver can materialise columns of Ψ when it needs them.
#[derive(Debug, Clone, Copy)]
pub struct Design<'a> {
    features: &'a Features,
    x: ArrayView2<'a, f64>,
    y: ArrayView2<'a, f64>,
}

impl<'a> Design<'a> {
    /// The design of `features` on inputs `x` and targets `y` (checked by the caller).
    pub(super) fn new(
        features: &'a Features,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    ) -> Self {
        Self { features, x, y }
    }

    /// The chosen columns of Ψ(X), m × cols.len(), column-major.
    ///
    /// # Panics
    /// If a column index is out of range.
    pub fn columns(&self, cols: &[usize]) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.x.nrows(), cols.len());
        let mut evaluator = self.features.evaluator(self.x);
        for (k, &j) in cols.iter().enumerate() {
            evaluator.column_into(0..self.x.nrows(), j, out.col_as_slice_mut(k));
        }
        out
    }

    /// The targets Y, m × k.
    pub fn targets(&self) -> ArrayView2<'a, f64> {
        self.y
    }

    /// The upper-triangular factor R of a QR factorisation `[Ψ | Y] = Q·R`, (n + k) × (n + k),
    /// by one blocked pass over the rows without materialising Ψ (see
    /// [`LinearProblem::r_factor`](super::LinearProblem::r_factor), which computes it once and
    /// keeps it).
    ///
    /// TSQR: chunks of rows are stacked under the R of the rows before them and factored by
    /// faer's blocked Householder QR, `Par::Seq`; each step is backward stable, so R is the
    /// factor of `[Ψ | Y]` plus a perturbation of rounding size in each column, and a least
    /// squares problem on any subset of its columns keeps the accuracy of QR on Ψ itself.
    /// A chunk holds eight times as many rows as R has columns (at least 4096), so the stacked R
    /// adds about 10 % to the 2m(n + k)² flops of a single QR while the working set stays
    /// 72·(n + k)² bytes instead of 8·m·(n + k).
    pub fn r_factor(&self) -> Mat<f64> {
        let (n, k) = (self.features.n_terms(), self.y.ncols());
        let width = n + k;
        let chunk = (8 * width).max(4096);
        let m = self.x.nrows();
        let mut stack = Mat::<f64>::zeros(width + chunk.min(m), width);
        let block_size = qr::recommended_block_size::<f64>(stack.nrows(), width);
        let mut householder = Mat::<f64>::zeros(block_size, width);
        let mut mem = MemBuffer::new(qr::qr_in_place_scratch::<f64>(
            stack.nrows(),
            width,
            block_size,
            Par::Seq,
            Default::default(),
        ));
        let mut evaluator = self.features.evaluator(self.x);
        let mut start = 0;
        while start < m {
            let end = (start + chunk).min(m);
            let rows = end - start;
            {
                // Rows `width..` of the stack take the chunk's [Ψ | Y]; rows `..width` hold R.
                for j in 0..n {
                    let col = &mut stack.col_as_slice_mut(j)[width..width + rows];
                    evaluator.column_into(start..end, j, col);
                }
                for t in 0..k {
                    let dst = &mut stack.col_as_slice_mut(n + t)[width..width + rows];
                    copy_into(dst, self.y.slice(s![start..end, t]));
                }
            }
            let mut active = stack.as_mut().subrows_mut(0, width + rows);
            qr::qr_in_place(
                active.as_mut(),
                householder.as_mut(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            );
            // Keep R (the upper triangle); clear the Householder vectors below it.
            for j in 0..width {
                active
                    .as_mut()
                    .col_mut(j)
                    .subrows_mut(j + 1, width - j - 1)
                    .fill(0.0);
            }
            start = end;
        }
        Mat::from_fn(
            width,
            width,
            |i, j| if i <= j { stack[(i, j)] } else { 0.0 },
        )
    }
}
