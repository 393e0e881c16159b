//! [`QrAccumulator`]: the triangular factor R of `[Ψ | Y]`, accumulated a block of rows at a time
//! (TSQR), for solves that must not square the condition number as the Gram matrix does.
//!
//! The accumulator factors `Z = [1 | Ψ′ | Y]`, where Ψ′ is Ψ without its constant term (the
//! column of ones comes first, once). Each chunk of rows is stacked under the R of the rows
//! before it and the stack factored by faer's blocked Householder QR (`Par::Seq`); two
//! accumulators merge by the QR of their two stacked R's. Every step is backward stable, so the
//! result is the R of `Z` plus a perturbation of rounding size in each column, whatever the
//! chunking and the merge order (R is unique up to the signs of its rows, which
//! [`QrAccumulator::finish`] makes nonnegative on the diagonal).
//!
//! Taking the ones first gives the column means and the centred moments without cancellation:
//! with `Z = Q·R_Z`, the first column of Q is `1/√m`, so `R_Z[0, c]/√m` is the mean of column c
//! and `R_Z[1.., 1..]` is the R factor of the **centred** columns — its products are the
//! centred moments [`NormalEquations`] holds, accurate to about ε·|μ|/σ relative as the
//! [`GramAccumulator`](super::GramAccumulator)'s are. The factor of `[Ψ | Y]` in term order is
//! the QR of the small `R_Z·P` (P puts the columns back in order; for a library whose
//! constant is its first term, `R_Z` is that factor already).

use std::ops::Range;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as householder_qr;
use faer::{Mat, MatMut, MatRef, Par};
use ndarray::{ArrayView2, s};

use super::NormalEquations;
use super::gram::copy_into;
use crate::error::{CoreError, Result};
use crate::library::Features;

/// Rows per chunk of the TSQR, for `width` columns of `Z`: eight times as many rows as R has
/// columns (at least 4096), so the stacked R adds about 10 % to the 2m·width² flops of a single
/// QR while the stack (≤ 1.2 MB for the paper's 34 columns) stays in L2 cache.
fn chunk_rows(width: usize) -> usize {
    (8 * width).max(4096)
}

/// The triangular factor R of `[Ψ | Y]`, with the row count, column means and centred moments,
/// over rows pushed a block at a time; [`QrAccumulator::finish`] turns it into a [`QrFactor`].
///
/// It has [`GramAccumulator`](super::GramAccumulator)'s shape: pushing rows extends the factor
/// (an expanding window keeps its accumulator and pushes the next rows; a streamed pass pushes
/// each chunk as it is read), [`QrAccumulator::merge`] adds another accumulator's rows (the QR
/// of the two stacked factors), and [`QrAccumulator::finish`] leaves the accumulator as it
/// was. Results do not depend on the chunking or the merge order beyond rounding.
///
/// ```
/// use ndarray::{array, s};
/// use sins_core::{Features, LinearProblem, QrAccumulator, Term};
///
/// // y = 1 + 2·x on three rows, pushed in two blocks.
/// let f = Features::new(vec![Term::Constant, Term::linear(0)], 1).unwrap();
/// let x = array![[1.0], [2.0], [4.0]];
/// let y = array![[3.0], [5.0], [9.0]];
/// let mut acc = QrAccumulator::for_features(&f, 1);
/// acc.push(&f, x.slice(s![..2, ..]), y.slice(s![..2, ..])).unwrap();
/// acc.push(&f, x.slice(s![2.., ..]), y.slice(s![2.., ..])).unwrap();
/// let qr = acc.finish().unwrap();
/// // RᵀR = [Ψ | Y]ᵀ[Ψ | Y]: R₀₀ = √m, and the fit is exact (no residual).
/// let r = qr.r_factor();
/// assert!((r[(0, 0)] - 3f64.sqrt()).abs() < 1e-15);
/// assert!(qr.residual_norms()[0] < 1e-14);
/// assert_eq!(qr.normal().n_rows(), 3);
/// assert!((qr.normal().means()[1] - 7.0 / 3.0).abs() < 1e-15);
/// // A problem known only through R: any support solves from R[:, S], without the data.
/// let problem = LinearProblem::from_qr(qr).unwrap();
/// assert!(problem.r_factor().is_some() && problem.design().is_none());
/// ```
#[derive(Debug, Clone)]
pub struct QrAccumulator {
    n_terms: usize,
    n_targets: usize,
    /// The term of Ψ that is exactly 1 (it is `Z`'s column of ones), if any.
    constant: Option<usize>,
    /// R of the rows so far, `width × width`, upper triangular (zero rows while fewer rows than
    /// columns have been pushed).
    r: Mat<f64>,
    n_rows: usize,
}

impl QrAccumulator {
    /// An empty accumulator for `n_terms` columns of Ψ and `n_targets` targets. `constant`
    /// names a column of Ψ that is exactly 1 on every row (the intercept), which then serves as
    /// the column of ones; `None` adds one (which [`QrFactor::r_factor`] leaves out).
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when `constant` is not below `n_terms`.
    pub fn new(n_terms: usize, n_targets: usize, constant: Option<usize>) -> Result<Self> {
        if let Some(j) = constant.filter(|&j| j >= n_terms) {
            return Err(CoreError::invalid(
                "constant",
                j,
                format!("the index of a column of Ψ, below n_terms = {n_terms}"),
            ));
        }
        let width = n_terms + n_targets + usize::from(constant.is_none());
        Ok(Self {
            n_terms,
            n_targets,
            constant,
            r: Mat::zeros(width, width),
            n_rows: 0,
        })
    }

    /// An empty accumulator for the terms of `features` and `n_targets` targets, whose constant
    /// term (if any) serves as the column of ones.
    pub fn for_features(features: &Features, n_targets: usize) -> Self {
        Self::new(features.n_terms(), n_targets, constant_term(features))
            .expect("the constant is a term")
    }

    /// Forgets every row pushed, keeping the columns.
    pub(crate) fn clear(&mut self) {
        self.r.fill(0.0);
        self.n_rows = 0;
    }

    /// Adds the rows of `x` (inputs) and `y` (targets), Ψ(X) evaluated through `features` a
    /// chunk of rows at a time (never materialised whole). Zero rows change nothing.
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
        let constant = constant_term(features);
        if features.n_terms() != self.n_terms || self.constant.is_some_and(|c| constant != Some(c))
        {
            return Err(CoreError::Shape(format!(
                "the accumulator factors {} terms (constant {:?}) but the library has {} \
                 (constant {constant:?})",
                self.n_terms,
                self.constant,
                features.n_terms()
            )));
        }
        features.check_inputs(x)?;
        self.check_data(x.nrows(), y)?;
        let n = self.n_terms;
        let mut evaluator = features.evaluator(x);
        self.push_rows(x.nrows(), |j, rows, col| {
            if j < n {
                evaluator.column_into(rows, j, col);
            } else {
                copy_into(col, y.slice(s![rows, j - n]));
            }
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
        self.check_design(psi)?;
        self.check_data(psi.nrows(), y)?;
        let n = self.n_terms;
        let column = |j: usize, rows: Range<usize>| match j.checked_sub(n) {
            None => psi.slice(s![rows, j]),
            Some(t) => y.slice(s![rows, t]),
        };
        self.push_rows(psi.nrows(), |j, rows, col| copy_into(col, column(j, rows)));
        Ok(())
    }

    /// Adds the rows factored by `other` (rows disjoint from `self`'s): R becomes the factor of
    /// the two stacked R's, which is the factor of all the rows.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the two do not factor the same terms, targets and constant.
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        let shape = |a: &Self| (a.n_terms, a.n_targets, a.constant);
        if shape(self) != shape(other) {
            return Err(CoreError::Shape(format!(
                "cannot merge the factor of {} terms and {} targets (constant {:?}) with that of \
                 {} terms and {} targets (constant {:?})",
                self.n_terms,
                self.n_targets,
                self.constant,
                other.n_terms,
                other.n_targets,
                other.constant
            )));
        }
        let width = self.width();
        let mut stack = Mat::zeros(2 * width, width);
        stack.as_mut().subrows_mut(width, width).copy_from(&other.r);
        self.absorb(stack.as_mut());
        self.n_rows += other.n_rows;
        Ok(())
    }

    /// The factor of the rows pushed so far, with its normal equations; the accumulator is left
    /// as it was, so it can be extended and finished again.
    ///
    /// # Errors
    /// [`CoreError::Empty`] when no rows have been pushed.
    pub fn finish(&self) -> Result<QrFactor> {
        if self.n_rows == 0 {
            return Err(CoreError::Empty("the training data".into()));
        }
        let rz = nonnegative_diagonal(self.r.as_ref());
        let (n, k) = (self.n_terms, self.n_targets);
        let root_m = (self.n_rows as f64).sqrt();
        // Column j of [Ψ | Y] is column `z(j)` of Z; the means are R_Z[0, c]/√m (1 for the
        // ones), the centred moments the products of R_Z's columns below row 0.
        let z = |j: usize| self.z_column(j);
        let mean: Vec<f64> = (0..n + k)
            .map(|j| match z(j) {
                0 => 1.0,
                c => rz[(0, c)] / root_m,
            })
            .collect();
        let centred = |i: usize, j: usize| {
            let (a, b) = (z(i), z(j));
            (1..=a.min(b)).map(|r| rz[(r, a)] * rz[(r, b)]).sum::<f64>()
        };
        let m = self.n_rows as f64;
        let raw = |i: usize, j: usize| centred(i, j) + m * mean[i] * mean[j];
        let normal = NormalEquations {
            gram: Mat::from_fn(n, n, raw),
            xty: Mat::from_fn(n, k, |j, t| raw(j, n + t)),
            yty: (0..k).map(|t| raw(n + t, n + t)).collect(),
            centered_gram: Mat::from_fn(n, n, centred),
            centered_xty: Mat::from_fn(n, k, |j, t| centred(j, n + t)),
            centered_yty: (0..k).map(|t| centred(n + t, n + t)).collect(),
            means: mean[..n].to_vec(),
            target_means: mean[n..].to_vec(),
            n_rows: self.n_rows,
        };
        let r = if self.constant == Some(0) {
            // Z is [Ψ | Y] itself.
            rz
        } else {
            let mut permuted = Mat::from_fn(rz.nrows(), n + k, |i, j| rz[(i, z(j))]);
            triangularise(permuted.as_mut());
            nonnegative_diagonal(permuted.as_ref().subrows(0, n + k))
        };
        Ok(QrFactor {
            r,
            normal,
            constant: self.constant,
        })
    }

    /// Number of rows factored so far.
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

    /// Columns of `Z = [1 | Ψ′ | Y]`.
    fn width(&self) -> usize {
        self.r.ncols()
    }

    /// The column of `Z` that holds column `j` of `[Ψ | Y]`: the constant is column 0, the other
    /// columns keep their order after it.
    fn z_column(&self, j: usize) -> usize {
        match self.constant {
            Some(c) if j == c => 0,
            Some(c) if j < c => j + 1,
            Some(_) => j,
            None => j + 1,
        }
    }

    /// Checks that `psi` has the accumulator's terms and ones in the column it takes as the
    /// constant.
    fn check_design(&self, psi: ArrayView2<'_, f64>) -> Result<()> {
        if psi.ncols() != self.n_terms {
            return Err(CoreError::Shape(format!(
                "the accumulator factors {} terms but the design has {} columns",
                self.n_terms,
                psi.ncols()
            )));
        }
        let not_one = |c: usize| psi.column(c).iter().position(|&v| v != 1.0).map(|r| (r, c));
        match self.constant.and_then(not_one) {
            None => Ok(()),
            Some((row, c)) => Err(CoreError::invalid(
                "psi",
                format!("{} at row {row}, column {c}", psi[(row, c)]),
                "1 on every row of the column the accumulator takes as the constant",
            )),
        }
    }

    /// Checks that `y` has the accumulator's targets and `rows` rows.
    fn check_data(&self, rows: usize, y: ArrayView2<'_, f64>) -> Result<()> {
        match (y.ncols() == self.n_targets, y.nrows() == rows) {
            (true, true) => Ok(()),
            (false, _) => Err(CoreError::Shape(format!(
                "the accumulator factors {} targets but the data have {}",
                self.n_targets,
                y.ncols()
            ))),
            (true, false) => Err(CoreError::Shape(format!(
                "inputs have {rows} rows but targets have {}",
                y.nrows()
            ))),
        }
    }

    /// Adds `rows` rows, a chunk at a time; `fill(j, rows, column)` writes column j of
    /// `[Ψ | Y]` for the chunk's rows (every column but the constant).
    fn push_rows(&mut self, rows: usize, mut fill: impl FnMut(usize, Range<usize>, &mut [f64])) {
        if rows == 0 {
            return;
        }
        let width = self.width();
        let chunk = chunk_rows(width).min(rows);
        // Rows `..width` of the stack take R, rows `width..` the chunk's Z.
        let mut stack = Mat::<f64>::zeros(width + chunk, width);
        for start in (0..rows).step_by(chunk) {
            let end = (start + chunk).min(rows);
            let len = end - start;
            stack.col_as_slice_mut(0)[width..width + len].fill(1.0);
            for j in (0..self.n_terms + self.n_targets).filter(|&j| Some(j) != self.constant) {
                let c = self.z_column(j);
                fill(
                    j,
                    start..end,
                    &mut stack.col_as_slice_mut(c)[width..width + len],
                );
            }
            self.absorb(stack.as_mut().subrows_mut(0, width + len));
        }
        self.n_rows += rows;
    }

    /// R becomes the factor of `stack`, whose rows `..width` are overwritten by R first.
    fn absorb(&mut self, mut stack: MatMut<'_, f64>) {
        let width = self.width();
        stack.as_mut().subrows_mut(0, width).copy_from(&self.r);
        triangularise(stack.as_mut());
        self.r.copy_from(stack.as_ref().subrows(0, width));
    }
}

/// The first term of `features` that is the constant 1, if any.
fn constant_term(features: &Features) -> Option<usize> {
    features.terms().iter().position(|t| t.is_constant())
}

/// Replaces `a` (rows ≥ columns) by its R factor in the leading rows, zeros below (faer's
/// blocked Householder QR, `Par::Seq`).
fn triangularise(mut a: MatMut<'_, f64>) {
    let (rows, cols) = (a.nrows(), a.ncols());
    let block = householder_qr::recommended_block_size::<f64>(rows, cols);
    let mut householder = Mat::<f64>::zeros(block, cols.min(rows));
    let mut mem = MemBuffer::new(householder_qr::qr_in_place_scratch::<f64>(
        rows,
        cols,
        block,
        Par::Seq,
        Default::default(),
    ));
    householder_qr::qr_in_place(
        a.as_mut(),
        householder.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    // Keep R (the upper triangle); clear the Householder vectors below it.
    for j in 0..cols {
        let below = (j + 1).min(rows);
        a.as_mut()
            .col_mut(j)
            .subrows_mut(below, rows - below)
            .fill(0.0);
    }
}

/// The square upper triangle of `r` with each row's sign flipped to make the diagonal
/// nonnegative (the R factor is unique up to those signs).
fn nonnegative_diagonal(r: MatRef<'_, f64>) -> Mat<f64> {
    let w = r.ncols();
    Mat::from_fn(w, w, |i, j| {
        if i > j {
            0.0
        } else if r[(i, i)] < 0.0 {
            -r[(i, j)]
        } else {
            r[(i, j)]
        }
    })
}

/// What a [`QrAccumulator`] has gathered: the factor R of `[Ψ | Y]` and the normal equations
/// of the same rows, derived from it (the centred moments without cancellation, as the
/// [`QrAccumulator`] explains).
#[derive(Debug, Clone)]
pub struct QrFactor {
    r: Mat<f64>,
    normal: NormalEquations,
    constant: Option<usize>,
}

impl QrFactor {
    /// R of `[Ψ | Y] = Q·R`, (n + k) × (n + k), upper triangular with a nonnegative diagonal,
    /// columns in term order then the targets: `RᵀR = [Ψ | Y]ᵀ[Ψ | Y]`.
    pub fn r_factor(&self) -> MatRef<'_, f64> {
        self.r.as_ref()
    }

    /// The normal equations of the rows factored: `ΨᵀΨ`, `ΨᵀY`, the centred moments and the
    /// means, from R (the centred moments without cancellation).
    pub fn normal(&self) -> &NormalEquations {
        &self.normal
    }

    /// Number of rows factored.
    pub fn n_rows(&self) -> usize {
        self.normal.n_rows()
    }

    /// `true` for the term that served as the column of ones.
    pub fn constant_terms(&self) -> Vec<bool> {
        (0..self.normal.n_terms())
            .map(|j| self.constant == Some(j))
            .collect()
    }

    /// `‖y_t − Ψ·φ̂_t‖` for each target t, with φ̂_t the least-squares coefficients on every
    /// term (`‖R[n..=n + t, n + t]‖`; for a Ψ of full column rank).
    pub fn residual_norms(&self) -> Vec<f64> {
        let n = self.normal.n_terms();
        (0..self.normal.n_targets())
            .map(|t| {
                let col = self.r.col(n + t);
                (n..=n + t).map(|i| col[i] * col[i]).sum::<f64>().sqrt()
            })
            .collect()
    }

    /// The factor and the normal equations, taken apart.
    pub fn into_parts(self) -> (Mat<f64>, NormalEquations) {
        (self.r, self.normal)
    }
}

#[cfg(test)]
mod tests;
