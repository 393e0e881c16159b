//! Time-ordered train/validation splits.
//!
//! The data are a time series: a split never shuffles, it trains on the first ⌊p·m⌋ rows and
//! validates on the rest, as the paper's time-series cross-validation does.

use std::ops::Range;

use crate::error::{CoreError, Result};

/// Checks a training fraction: it must lie in (0, 1].
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `--train-fraction`.
pub fn check_train_fraction(p: f64) -> Result<f64> {
    if p.is_finite() && p > 0.0 && p <= 1.0 {
        Ok(p)
    } else {
        Err(CoreError::invalid(
            "--train-fraction",
            p,
            "must be a number in (0, 1], e.g. 0.7 to train on the first 70 % of the rows",
        ))
    }
}

/// Number of training rows for fraction `p` of `m` rows: ⌊p·m⌋, computed as `floor(p * m)` in
/// f64 exactly as NumPy and MATLAB users would.
///
/// # Errors
/// As [`check_train_fraction`].
pub fn n_train(p: f64, m: usize) -> Result<usize> {
    let p = check_train_fraction(p)?;
    Ok(((p * m as f64).floor() as usize).min(m))
}

/// The training and validation row ranges for fraction `p` of `m` rows.
///
/// # Errors
/// An invalid fraction, or one that leaves no training or no validation rows.
pub fn train_validation(p: f64, m: usize) -> Result<(Range<usize>, Range<usize>)> {
    let n = n_train(p, m)?;
    if n == 0 {
        return Err(CoreError::invalid(
            "--train-fraction",
            p,
            format!("⌊{p}·{m}⌋ = 0 leaves no training rows; use a larger fraction"),
        ));
    }
    if n == m {
        return Err(CoreError::invalid(
            "--train-fractions",
            p,
            format!("leaves no validation rows of the {m}; use a fraction below 1"),
        ));
    }
    Ok((0..n, n..m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_splits() {
        assert_eq!(n_train(0.3, 63551).unwrap(), 19065);
        assert_eq!(n_train(0.5, 63551).unwrap(), 31775);
        assert_eq!(n_train(0.7, 63551).unwrap(), 44485);
        assert_eq!(train_validation(0.7, 10).unwrap(), (0..7, 7..10));
        assert_eq!(n_train(1.0, 10).unwrap(), 10);
    }

    #[test]
    fn rejects_bad_fractions() {
        for p in [0.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
            assert!(check_train_fraction(p).is_err());
        }
        assert!(train_validation(1.0, 10).is_err());
        assert!(train_validation(0.05, 10).is_err());
    }
}
