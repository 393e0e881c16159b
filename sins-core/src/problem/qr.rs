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
mod tests {
    use super::*;
    use crate::term::Term;
    use crate::{GramAccumulator, LinearProblem};
    use faer::linalg::solvers::SolveLstsq;
    use ndarray::Array2;

    /// Every monomial of degree ≤ `degree` in `n_inputs` inputs (the constant first).
    fn monomials(n_inputs: usize, degree: u32) -> Features {
        fn extend(prefix: &mut Vec<u32>, left: usize, budget: u32, out: &mut Vec<Vec<u32>>) {
            if left == 0 {
                out.push(prefix.clone());
                return;
            }
            for p in 0..=budget {
                prefix.push(p);
                extend(prefix, left - 1, budget - p, out);
                prefix.pop();
            }
        }
        let mut powers = Vec::new();
        extend(&mut Vec::new(), n_inputs, degree, &mut powers);
        powers.sort_by_key(|p| (p.iter().sum::<u32>(), std::cmp::Reverse(p.clone())));
        let terms = powers
            .into_iter()
            .map(|p| {
                let factors: Vec<(usize, u32)> =
                    p.into_iter().enumerate().filter(|&(_, e)| e > 0).collect();
                if factors.is_empty() {
                    Term::Constant
                } else {
                    Term::Monomial { factors }
                }
            })
            .collect();
        Features::new(terms, n_inputs).unwrap()
    }

    /// Positions 500 ± 100 mm and an angle of ±40°, a degree-4 library (35 terms), and two
    /// targets of a planted model with 2e-3 noise: the equilibrated Gram's condition number is
    /// ~10¹¹, Ψ's own ~3·10⁵.
    fn ill_conditioned() -> (Features, Array2<f64>, Array2<f64>, Array2<f64>) {
        let m = 7001;
        let x = Array2::from_shape_fn((m, 3), |(i, j)| {
            let t = i as f64;
            [
                500.0 + 100.0 * (t / 97.0).sin(),
                500.0 + 100.0 * (t / 31.0 + 1.0).cos(),
                40.0 * (t / 13.0).sin(),
            ][j]
        });
        let f = monomials(3, 4);
        let psi = f.eval(x.view()).unwrap();
        let n = f.n_terms();
        let phi = Array2::from_shape_fn((n, 2), |(j, t)| {
            let scale = psi.column(j).iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            (1 + (j * 7 + t * 3) % 5) as f64 / scale * [1.0, -2.0][t]
        });
        let noise = Array2::from_shape_fn((m, 2), |(i, t)| ((i * 37 + t * 11) % 19) as f64 * 1e-4);
        let y = psi.dot(&phi) + noise;
        (f, x, psi, y)
    }

    /// Least squares on all terms from an R of `[Ψ | Y]` by back substitution.
    fn solve_from_r(r: MatRef<'_, f64>, n: usize, t: usize) -> Vec<f64> {
        let mut phi = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|j| r[(i, j)] * phi[j]).sum();
            phi[i] = (r[(i, n + t)] - s) / r[(i, i)];
        }
        phi
    }

    /// Pushes `x` and `y` in the row blocks `cuts` marks into separate accumulators and merges
    /// them in `order`.
    fn accumulate(
        f: &Features,
        x: &Array2<f64>,
        y: &Array2<f64>,
        cuts: &[usize],
        order: &[usize],
    ) -> QrFactor {
        let parts: Vec<QrAccumulator> = cuts
            .windows(2)
            .map(|w| {
                let mut acc = QrAccumulator::for_features(f, y.ncols());
                acc.push(f, x.slice(s![w[0]..w[1], ..]), y.slice(s![w[0]..w[1], ..]))
                    .unwrap();
                acc
            })
            .collect();
        let mut acc = QrAccumulator::for_features(f, y.ncols());
        for &p in order {
            acc.merge(&parts[p]).unwrap();
        }
        acc.finish().unwrap()
    }

    #[test]
    fn tsqr_solves_as_qr_on_the_materialised_design() {
        let (f, x, psi, y) = ill_conditioned();
        let (m, n) = (psi.nrows(), f.n_terms());
        // The Gram squares κ(Ψ) (~3·10⁵ equilibrated): its reciprocal condition, ~10⁻¹¹, is
        // far below the solvers' 10⁻⁸ tolerance, where Cholesky keeps ~5 digits and QR ~10.
        let full = Mat::from_fn(
            m,
            n + 2,
            |i, j| {
                if j < n { psi[(i, j)] } else { y[(i, j - n)] }
            },
        );
        let norms: Vec<f64> = (0..n).map(|j| full.col(j).norm_l2()).collect();
        let scaled = Mat::from_fn(m, n, |i, j| full[(i, j)] / norms[j]);
        let sv = scaled.singular_values().unwrap();
        let kappa = sv[0] / sv[n - 1];
        assert!(kappa * kappa > 1e10, "κ(Ψ) {kappa:e}");
        let reference_r = full.qr().R().to_owned();
        let a = full.as_ref().subcols(0, n);
        let chunkings: [(&[usize], &[usize]); 4] = [
            (&[0, m], &[0]),
            (&[0, 1000, 4500, m], &[0, 1, 2]),
            (&[0, 1000, 4500, m], &[2, 0, 1]),
            (&[0, 17, 5000, 6999, m], &[3, 1, 0, 2]),
        ];
        for (cuts, order) in chunkings {
            let qr = accumulate(&f, &x, &y, cuts, order);
            let r = qr.r_factor();
            for i in 0..n + 2 {
                let (got, want) = (r[(i, i)], reference_r[(i, i)].abs());
                assert!(got >= 0.0);
                assert!(
                    (got - want).abs() <= 1e-10 * want,
                    "{cuts:?} {order:?}: |R_{i}{i}| {got:e} vs {want:e}"
                );
            }
            for t in 0..2 {
                let b = Mat::from_fn(m, 1, |i, _| y[(i, t)]);
                let want = a.qr().solve_lstsq(b);
                let got = solve_from_r(r, n, t);
                // Normwise in the equilibrated space (each φ_j times ‖ψ_j‖): the digits a
                // backward-stable solve keeps at κ(Ψ) ≈ 3·10⁵.
                let size = (0..n).fold(0.0_f64, |a, j| a.max((want[(j, 0)] * norms[j]).abs()));
                for j in 0..n {
                    assert!(
                        (got[j] - want[(j, 0)]).abs() * norms[j] <= 1e-10 * size,
                        "{cuts:?} {order:?} target {t} φ_{j}: {} vs {}",
                        got[j],
                        want[(j, 0)]
                    );
                }
            }
        }
    }

    #[test]
    fn merged_factor_equals_one_push() {
        let (f, x, _, y) = ill_conditioned();
        let m = x.nrows();
        let once = accumulate(&f, &x, &y, &[0, m], &[0]);
        let n = f.n_terms() + 2;
        for (cuts, order) in [
            (&[0, 3000, m][..], &[1, 0][..]),
            (&[0, 5, 2048, 4097, m], &[2, 3, 0, 1]),
        ] {
            let merged = accumulate(&f, &x, &y, cuts, order);
            let (a, b) = (merged.r_factor(), once.r_factor());
            for j in 0..n {
                // Relative to the column's norm (‖R[:, j]‖ = ‖[Ψ | Y][:, j]‖).
                let norm = b.col(j).norm_l2();
                for i in 0..n {
                    assert!(
                        (a[(i, j)] - b[(i, j)]).abs() <= 1e-12 * norm,
                        "R {i},{j}: {} vs {}",
                        a[(i, j)],
                        b[(i, j)]
                    );
                }
            }
        }
    }

    #[test]
    fn normal_equations_from_r_equal_the_gram_accumulators() {
        let (f, x, _, y) = ill_conditioned();
        let qr = accumulate(&f, &x, &y, &[0, 2500, x.nrows()], &[0, 1]);
        let mut gram = GramAccumulator::for_features(&f, 2);
        gram.push(&f, x.view(), y.view()).unwrap();
        let (a, b) = (qr.normal(), &gram.finish().unwrap());
        let n = f.n_terms();
        assert_eq!(a.n_rows(), b.n_rows());
        let close = |p: f64, q: f64, scale: f64| (p - q).abs() <= 1e-9 * scale;
        for i in 0..n {
            assert!(close(a.means()[i], b.means()[i], b.means()[i].abs()));
            for j in 0..n {
                let raw = (b.gram()[(i, i)] * b.gram()[(j, j)]).sqrt();
                assert!(close(a.gram()[(i, j)], b.gram()[(i, j)], raw), "G {i},{j}");
                let spread = (b.centered_gram()[(i, i)] * b.centered_gram()[(j, j)]).sqrt();
                assert!(
                    close(a.centered_gram()[(i, j)], b.centered_gram()[(i, j)], spread),
                    "M {i},{j}: {} vs {}",
                    a.centered_gram()[(i, j)],
                    b.centered_gram()[(i, j)]
                );
            }
            for t in 0..2 {
                let raw = (b.gram()[(i, i)] * b.yty()[t]).sqrt();
                assert!(close(a.xty()[(i, t)], b.xty()[(i, t)], raw));
            }
        }
        assert!((0..n).all(|j| a.centered_gram()[(0, j)] == 0.0));
        for t in 0..2 {
            assert!(close(
                a.centered_yty()[t],
                b.centered_yty()[t],
                b.centered_yty()[t]
            ));
            assert!(close(a.target_means()[t], b.target_means()[t], 1.0));
        }
        // The residual norms are those of the reference least-squares fit on every term.
        let psi = f.eval(x.view()).unwrap();
        for (t, got) in qr.residual_norms().into_iter().enumerate() {
            let phi = solve_from_r(qr.r_factor(), n, t);
            let fitted = psi.dot(&ndarray::Array1::from(phi));
            let want = (&y.column(t) - &fitted).mapv(|v| v * v).sum().sqrt();
            assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
        }
    }

    #[test]
    fn a_library_without_a_leading_constant_gets_its_factor_in_term_order() {
        // Terms x, 1, x² (constant second) and x, x² (none): RᵀR is [Ψ | Y]ᵀ[Ψ | Y] either way.
        let x = Array2::from_shape_fn((50, 1), |(i, _)| 10.0 + (i as f64 / 3.0).sin());
        let y = x.mapv(|v| 2.0 - v + 0.5 * v * v + 0.01 * (v * 9.0).cos());
        let square = Term::Monomial {
            factors: vec![(0, 2)],
        };
        for terms in [
            vec![Term::linear(0), Term::Constant, square.clone()],
            vec![Term::linear(0), square.clone()],
        ] {
            let f = Features::new(terms, 1).unwrap();
            let qr = accumulate(&f, &x, &y, &[0, 20, 50], &[1, 0]);
            let psi = f.eval(x.view()).unwrap();
            let full = ndarray::concatenate(ndarray::Axis(1), &[psi.view(), y.view()]).unwrap();
            let gram = full.t().dot(&full);
            let r = qr.r_factor();
            let w = f.n_terms() + 1;
            assert_eq!((r.nrows(), r.ncols()), (w, w));
            let rtr = r.transpose() * r;
            for i in 0..w {
                assert!(r[(i, i)] >= 0.0);
                for j in 0..w {
                    let scale = (gram[(i, i)] * gram[(j, j)]).sqrt();
                    assert!((rtr[(i, j)] - gram[(i, j)]).abs() <= 1e-12 * scale);
                }
            }
            assert!(LinearProblem::from_qr(qr).is_ok());
        }
    }

    #[test]
    fn shapes_are_checked() {
        let f = monomials(2, 1);
        let x = Array2::<f64>::zeros((4, 2));
        let mut acc = QrAccumulator::for_features(&f, 1);
        assert!(acc.finish().is_err());
        assert!(
            acc.push(&f, x.view(), Array2::zeros((3, 1)).view())
                .is_err()
        );
        assert!(
            acc.push(&f, x.view(), Array2::zeros((4, 2)).view())
                .is_err()
        );
        assert!(
            acc.push(&monomials(2, 2), x.view(), Array2::zeros((4, 1)).view())
                .is_err()
        );
        assert!(
            acc.push_design(Array2::zeros((4, 3)).view(), Array2::zeros((4, 1)).view())
                .is_err()
        );
        assert!(acc.merge(&QrAccumulator::new(3, 1, None).unwrap()).is_err());
        assert!(QrAccumulator::new(3, 1, Some(3)).is_err());
        // Zero rows change nothing; the design path takes a constant column of ones only.
        acc.push(&f, x.slice(s![..0, ..]), Array2::zeros((0, 1)).view())
            .unwrap();
        assert_eq!(acc.n_rows(), 0);
        let psi = ndarray::array![[1.0, 2.0, 3.0], [1.0, 0.0, 1.0]];
        acc.push_design(psi.view(), ndarray::array![[1.0], [2.0]].view())
            .unwrap();
        assert_eq!(acc.finish().unwrap().n_rows(), 2);
        let bad = ndarray::array![[1.0, 2.0, 3.0], [0.5, 0.0, 1.0]];
        assert!(
            acc.push_design(bad.view(), ndarray::array![[1.0], [2.0]].view())
                .is_err()
        );
    }
}
