//! Error statistics per target, as the paper's tables report them.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use crate::angles::abs_error;
use crate::error::{CoreError, Result};

/// Per-target statistics of the absolute error |estimate − truth|.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Mean absolute error.
    pub mae: Vec<f64>,
    /// Standard deviation of the absolute error, with the n − 1 (sample) normalisation, as
    /// MATLAB's `std` that produced the paper's tables.
    pub std: Vec<f64>,
    /// Root-mean-square error.
    pub rmse: Vec<f64>,
    /// Largest absolute error.
    pub max: Vec<f64>,
}

impl ErrorStats {
    /// Statistics of `estimate − truth`, column by column.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the shapes differ; [`CoreError::Empty`] for zero rows.
    pub fn compute(truth: ArrayView2<'_, f64>, estimate: ArrayView2<'_, f64>) -> Result<Self> {
        Self::compute_with(truth, estimate, &vec![false; truth.ncols()])
    }

    /// [`ErrorStats::compute`] with the columns flagged in `angles` compared as angles in
    /// degrees: their error is the wrapped difference ([`crate::angles::angle_difference`]), so
    /// 179° against −179° is 2°, not 358°.
    ///
    /// # Errors
    /// As [`ErrorStats::compute`]; [`CoreError::Shape`] when `angles` has not one flag per
    /// column.
    pub fn compute_with(
        truth: ArrayView2<'_, f64>,
        estimate: ArrayView2<'_, f64>,
        angles: &[bool],
    ) -> Result<Self> {
        let mut sums = ErrorSums::new(angles.to_vec());
        sums.push(truth, estimate)?;
        sums.finish()
    }
}

/// [`ErrorStats`] summed over rows that arrive in runs (the chunks of a streamed file), in
/// order: the mean, RMS and largest error are the sums [`ErrorStats::compute_with`] forms on
/// the same rows, in the same order, bit for bit; the standard deviation merges each run's
/// two-pass moments by Chan's update (equal to rounding, and exactly equal for one run).
#[derive(Debug, Clone)]
pub struct ErrorSums {
    angles: Vec<bool>,
    rows: usize,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    max: Vec<f64>,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl ErrorSums {
    /// Empty sums for one column per flag of `angles` (`true`: an angle in degrees, compared
    /// wrapped).
    pub fn new(angles: Vec<bool>) -> Self {
        let k = angles.len();
        Self {
            angles,
            rows: 0,
            sum: vec![0.0; k],
            sum_sq: vec![0.0; k],
            max: vec![0.0; k],
            mean: vec![0.0; k],
            m2: vec![0.0; k],
        }
    }

    /// Adds the errors of the next rows, `estimate − truth`, column by column.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the shapes differ from each other or from the angle flags.
    pub fn push(
        &mut self,
        truth: ArrayView2<'_, f64>,
        estimate: ArrayView2<'_, f64>,
    ) -> Result<()> {
        if self.angles.len() != truth.ncols() {
            return Err(CoreError::Shape(format!(
                "{} angle flags for {} columns",
                self.angles.len(),
                truth.ncols()
            )));
        }
        if truth.dim() != estimate.dim() {
            return Err(CoreError::Shape(format!(
                "truth is {:?} but the estimate is {:?}",
                truth.dim(),
                estimate.dim()
            )));
        }
        let c = truth.nrows();
        if c == 0 {
            return Ok(());
        }
        let before = self.rows;
        self.rows += c;
        let columns = truth.columns().into_iter().zip(estimate.columns());
        for (j, ((t, e), &angle)) in columns.zip(&self.angles).enumerate() {
            let abs: Vec<f64> = t
                .iter()
                .zip(e.iter())
                .map(|(a, b)| abs_error(*b, *a, angle))
                .collect();
            // Added one by one to the running sums: the order of a single pass over all rows.
            let mut run = 0.0;
            for &a in &abs {
                self.sum[j] += a;
                self.sum_sq[j] += a * a;
                self.max[j] = self.max[j].max(a);
                run += a;
            }
            // Two-pass moments of the run: accurate when the errors are large and nearly
            // equal; then Chan's update onto the earlier runs'.
            let run_mean = run / c as f64;
            let run_m2: f64 = abs.iter().map(|a| (a - run_mean).powi(2)).sum();
            let delta = run_mean - self.mean[j];
            let (n_a, n) = (before as f64, self.rows as f64);
            self.mean[j] += delta * (c as f64 / n);
            self.m2[j] += run_m2 + delta * delta * (n_a * c as f64 / n);
        }
        Ok(())
    }

    /// The statistics of every row pushed.
    ///
    /// # Errors
    /// [`CoreError::Empty`] for zero rows.
    pub fn finish(&self) -> Result<ErrorStats> {
        let m = self.rows;
        if m == 0 {
            return Err(CoreError::Empty("the evaluation set".into()));
        }
        let var = |m2: f64| if m > 1 { m2 / (m - 1) as f64 } else { 0.0 };
        Ok(ErrorStats {
            mae: self.sum.iter().map(|s| s / m as f64).collect(),
            std: self.m2.iter().map(|&v| var(v).sqrt()).collect(),
            rmse: self.sum_sq.iter().map(|s| (s / m as f64).sqrt()).collect(),
            max: self.max.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn closed_form_values() {
        let truth = array![[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [0.0, 1.0]];
        let est = array![[1.0, 1.0], [-1.0, 1.0], [3.0, 1.0], [-3.0, 1.0]];
        let s = ErrorStats::compute(truth.view(), est.view()).unwrap();
        // |e| = 1, 1, 3, 3: mean 2, sample variance 4/3.
        assert_eq!(s.mae, vec![2.0, 0.0]);
        assert!((s.std[0] - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.rmse[0] - 5.0f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.max, vec![3.0, 0.0]);
        assert!(ErrorStats::compute(truth.view(), est.t()).is_err());
    }

    #[test]
    fn sums_over_runs_equal_the_statistics_of_all_rows() {
        let truth = ndarray::Array2::from_shape_fn((1000, 2), |(i, j)| {
            (i as f64 * 0.37 + j as f64).sin() * 170.0
        });
        let est = truth.mapv(|v| v + 1e3 + (v * 7.0).cos());
        let whole = ErrorStats::compute_with(truth.view(), est.view(), &[false, true]).unwrap();
        let mut sums = ErrorSums::new(vec![false, true]);
        for (a, b) in [(0, 1), (1, 300), (300, 301), (301, 1000)] {
            let rows = ndarray::s![a..b, ..];
            sums.push(truth.slice(rows), est.slice(rows)).unwrap();
        }
        let runs = sums.finish().unwrap();
        // The sums are taken row by row in order: the same bits; the spread to rounding.
        assert_eq!(
            (&runs.mae, &runs.rmse, &runs.max),
            (&whole.mae, &whole.rmse, &whole.max)
        );
        for (a, b) in runs.std.iter().zip(&whole.std) {
            assert!((a - b).abs() <= 1e-12 * b, "{a} {b}");
        }
        assert!(ErrorSums::new(vec![false]).finish().is_err());
    }

    #[test]
    fn angle_columns_are_compared_wrapped() {
        let truth = array![[-179.0, -179.0], [10.0, 10.0], [180.0, 180.0]];
        let est = array![[179.0, 179.0], [20.0, 20.0], [-170.0, -170.0]];
        let s = ErrorStats::compute_with(truth.view(), est.view(), &[true, false]).unwrap();
        // Wrapped: |179 − (−179)| is 2, |20 − 10| is 10, |−170 − 180| is 10.
        assert!((s.mae[0] - 22.0 / 3.0).abs() < 1e-12, "{:?}", s.mae);
        assert!((s.max[0] - 10.0).abs() < 1e-12);
        // Unwrapped: 358, 10 and 350.
        assert!((s.mae[1] - 718.0 / 3.0).abs() < 1e-12);
        assert!(ErrorStats::compute_with(truth.view(), est.view(), &[true]).is_err());
    }
}
