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
        if angles.len() != truth.ncols() {
            return Err(CoreError::Shape(format!(
                "{} angle flags for {} columns",
                angles.len(),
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
        let m = truth.nrows();
        if m == 0 {
            return Err(CoreError::Empty("the evaluation set".into()));
        }
        let k = truth.ncols();
        let mut s = Self {
            mae: Vec::with_capacity(k),
            std: Vec::with_capacity(k),
            rmse: Vec::with_capacity(k),
            max: Vec::with_capacity(k),
        };
        let columns = truth.columns().into_iter().zip(estimate.columns());
        for ((t, e), &angle) in columns.zip(angles) {
            let abs: Vec<f64> = t
                .iter()
                .zip(e.iter())
                .map(|(a, b)| abs_error(*b, *a, angle))
                .collect();
            let mean = abs.iter().sum::<f64>() / m as f64;
            // Two-pass variance: accurate when the errors are large and nearly equal.
            let ss: f64 = abs.iter().map(|a| (a - mean).powi(2)).sum();
            let var = if m > 1 { ss / (m - 1) as f64 } else { 0.0 };
            s.mae.push(mean);
            s.std.push(var.sqrt());
            s.rmse
                .push((abs.iter().map(|a| a * a).sum::<f64>() / m as f64).sqrt());
            s.max.push(abs.iter().copied().fold(0.0, f64::max));
        }
        Ok(s)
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
