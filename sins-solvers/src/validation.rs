//! The validation error of a path's solutions: the mean absolute error of every point and
//! target, summed over validation rows that arrive whole or a chunk at a time.

use std::ops::Range;

use faer::{Accum, Mat, Par};
use ndarray::{ArrayView2, s};
use sins_core::angles::wrap;
use sins_core::{CoreError, Dataset, Features, Result, Solution};

use crate::path::rows;

/// Rows per block of the validation pass: the block of Ψ and its predictions for every distinct
/// coefficient column (up to 50 points × 6 targets) stay in L2 cache.
const VALIDATION_BLOCK_ROWS: usize = 256;

/// Mean absolute validation error of every solution on the rows `validation` of `data`, per
/// target: `[point][target]`. Errors on angle targets ([`Dataset::target_angles`]) are wrapped
/// differences; the inputs are used as they are in `data` (unwrap them first, with
/// [`sins_core::angles::unwrap_angles`] on the training rows, as the fit did).
///
/// # Errors
/// [`CoreError::Shape`] when the rows or the solutions do not fit `features` or `data`;
/// [`CoreError::NonFinitePrediction`] naming the data row, target and term when a prediction
/// overflows (an error that is not finite would otherwise rank the grid points by NaN).
pub fn validation_mae(
    features: &Features,
    data: &Dataset,
    validation: Range<usize>,
    solutions: &[Solution],
) -> Result<Vec<Vec<f64>>> {
    if validation.is_empty() || validation.end > data.n_rows() {
        return Err(CoreError::Shape(format!(
            "validation rows {}..{} are empty or outside the {} rows of the data",
            validation.start,
            validation.end,
            data.n_rows()
        )));
    }
    let first = validation.start;
    let (x, y) = rows(data, validation);
    let mut sums = ValidationSums::new(
        features,
        solutions,
        data.input_names(),
        data.target_names(),
        data.target_angles(),
    )?;
    sums.push(x, y, first)?;
    Ok(sums.finish())
}

/// The sums behind [`validation_mae`], over rows pushed in runs.
///
/// Each block of Ψ is evaluated once and multiplied, in one matrix product, by the
/// coefficients of every point and target at once. A target whose coefficients did not change
/// from the previous point (common at both ends of a path) shares that point's column and
/// error.
#[derive(Debug)]
pub struct ValidationSums<'a> {
    features: &'a Features,
    solutions: &'a [Solution],
    inputs: &'a [String],
    targets: &'a [String],
    angles: &'a [bool],
    /// The distinct coefficient columns, (point, target).
    columns: Vec<(usize, usize)>,
    /// `slot[point][target]` indexes `columns`.
    slot: Vec<Vec<usize>>,
    coef: Mat<f64>,
    sums: Vec<f64>,
    rows: usize,
}

impl<'a> ValidationSums<'a> {
    /// Empty sums for `solutions` of `features` on data with the columns `inputs` and
    /// `targets` (`angles` flags the angle targets).
    ///
    /// # Errors
    /// [`CoreError::Shape`] when a solution has other terms or targets.
    pub fn new(
        features: &'a Features,
        solutions: &'a [Solution],
        inputs: &'a [String],
        targets: &'a [String],
        angles: &'a [bool],
    ) -> Result<Self> {
        let (n, k) = (features.n_terms(), targets.len());
        if let Some(bad) = solutions.iter().find(|s| s.coefficients.dim() != (n, k)) {
            return Err(CoreError::Shape(format!(
                "coefficients are {:?}, expected {n} terms × {k} targets",
                bad.coefficients.dim()
            )));
        }
        let mut columns: Vec<(usize, usize)> = Vec::new();
        let mut slot: Vec<Vec<usize>> = Vec::with_capacity(solutions.len());
        for (i, s) in solutions.iter().enumerate() {
            let point = (0..k)
                .map(|t| match slot.last() {
                    Some(prev)
                        if solutions[i - 1].coefficients.column(t) == s.coefficients.column(t) =>
                    {
                        prev[t]
                    }
                    _ => {
                        columns.push((i, t));
                        columns.len() - 1
                    }
                })
                .collect();
            slot.push(point);
        }
        let coef = Mat::<f64>::from_fn(n, columns.len(), |j, c| {
            let (i, t) = columns[c];
            solutions[i].coefficients[(j, t)]
        });
        Ok(Self {
            features,
            solutions,
            inputs,
            targets,
            angles,
            sums: vec![0.0; columns.len()],
            columns,
            slot,
            coef,
            rows: 0,
        })
    }

    /// Adds validation rows: inputs `x` and targets `y` (as the solutions fit them), the first
    /// of them row `first` of the data (for messages).
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` does not fit the features or `y` the targets;
    /// [`CoreError::NonFinitePrediction`] naming the data row, target and term when a
    /// prediction overflows.
    pub fn push(
        &mut self,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
        first: usize,
    ) -> Result<()> {
        self.features.check_inputs(x)?;
        if y.dim() != (x.nrows(), self.targets.len()) {
            return Err(CoreError::Shape(format!(
                "validation targets are {:?} for {} rows of {} targets",
                y.dim(),
                x.nrows(),
                self.targets.len()
            )));
        }
        let (m, n) = (x.nrows(), self.features.n_terms());
        let targets: Vec<Vec<f64>> = (0..y.ncols()).map(|t| y.column(t).to_vec()).collect();
        let rows_per_block = VALIDATION_BLOCK_ROWS.min(m);
        let mut psi = Mat::<f64>::zeros(rows_per_block, n);
        let mut pred = Mat::<f64>::zeros(rows_per_block, self.columns.len());
        let mut start = 0;
        while start < m {
            let rows = rows_per_block.min(m - start);
            let xb = x.slice(s![start..start + rows, ..]);
            for (j, term) in self.features.terms().iter().enumerate() {
                term.eval_into(xb, &mut psi.col_as_slice_mut(j)[..rows]);
            }
            faer::linalg::matmul::matmul(
                pred.as_mut().subrows_mut(0, rows),
                Accum::Replace,
                psi.as_ref().subrows(0, rows),
                self.coef.as_ref(),
                1.0,
                Par::Seq,
            );
            for (c, &(_, t)) in self.columns.iter().enumerate() {
                let (p, v) = (
                    &pred.col_as_slice(c)[..rows],
                    &targets[t][start..start + rows],
                );
                self.sums[c] += if self.angles[t] {
                    abs_diff_sum(p, v, |d| wrap(d).abs())
                } else {
                    abs_diff_sum(p, v, f64::abs)
                };
            }
            start += rows;
        }
        self.rows += m;
        // Checked run by run, so the row named is in the rows at hand.
        if let Some(c) = self.sums.iter().position(|v| !v.is_finite()) {
            let (point, t) = self.columns[c];
            let coef = self.solutions[point].coefficients.column(t);
            let (row, value, cause) = self
                .features
                .first_non_finite(x, coef, self.inputs)
                .unwrap_or((0, f64::NAN, "the sum of its terms overflows".into()));
            return Err(CoreError::NonFinitePrediction {
                location: format!("data row {} (a validation row)", first + row + 1),
                target: self.targets[t].clone(),
                value,
                cause,
            });
        }
        Ok(())
    }

    /// The mean absolute error `[point][target]` of the rows pushed.
    pub fn finish(&self) -> Vec<Vec<f64>> {
        let m = self.rows.max(1) as f64;
        self.slot
            .iter()
            .map(|point| point.iter().map(|&c| self.sums[c] / m).collect())
            .collect()
    }
}

/// Σ size(a_i − b_i) with eight independent partial sums, so the loop vectorises (for
/// `size = f64::abs`).
fn abs_diff_sum(a: &[f64], b: &[f64], size: impl Fn(f64) -> f64) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(p, v)| size(p - v))
        .sum();
    for (pa, pb) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += size(pa[l] - pb[l]);
        }
    }
    acc.iter().sum::<f64>() + tail
}
