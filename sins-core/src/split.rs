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
            "train_fraction",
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

/// Checks a fraction that splits the rows into training and validation parts: it must lie in
/// (0, 1), since both parts need rows. `option` names it in the error.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `option`.
pub fn check_holdout_fraction(option: &'static str, p: f64) -> Result<f64> {
    if p.is_finite() && p > 0.0 && p < 1.0 {
        Ok(p)
    } else {
        Err(CoreError::invalid(
            option,
            p,
            "must be a number in (0, 1): train on the first part of the rows, validate on the \
             rest (e.g. 0.7)",
        ))
    }
}

/// The fewest validation rows a holdout evaluation takes: an error's spread needs two, and a
/// single row's error is no estimate of a model's (every holdout of the toolkit asks for it:
/// paths, evaluations, comparisons, the report's figures).
pub const MIN_VALIDATION_ROWS: usize = 2;

/// The training and validation row ranges for fraction `p` of `m` rows; `option` is the
/// option that gave `p` (`--train-fraction`, `--train-fractions`), named in errors.
///
/// # Errors
/// A fraction outside (0, 1) — a holdout needs rows on both sides — or one that leaves fewer
/// than `min_validation` validation rows or no training rows.
pub fn train_validation(
    option: &'static str,
    p: f64,
    m: usize,
    min_validation: usize,
) -> Result<(Range<usize>, Range<usize>)> {
    let n = n_train(check_holdout_fraction(option, p)?, m)?;
    if n == 0 {
        return Err(CoreError::invalid(
            option,
            p,
            format!("⌊{p}·{m}⌋ = 0 leaves no training rows; use a larger fraction"),
        ));
    }
    let min_validation = min_validation.max(1);
    if m - n < min_validation {
        return Err(CoreError::invalid(
            option,
            p,
            format!(
                "leaves {} validation row(s) of the {m}, fewer than the {min_validation} the \
                 evaluation needs; use a smaller fraction",
                m - n
            ),
        ));
    }
    Ok((0..n, n..m))
}

/// Rolling-origin (expanding-window) folds for time-series cross-validation, in the convention
/// of scikit-learn's `TimeSeriesSplit`: the last `n_folds·v` rows, `v = ⌊m/(n_folds + 1)⌋`, are
/// cut into `n_folds` consecutive validation blocks of `v` rows; fold i trains on every row
/// before its block except the `gap` rows just before it (so that slowly varying errors do not
/// leak from training into validation). Rows are never shuffled.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `--folds` when `n_folds < 2` or the blocks would be
/// empty, and `--gap` when the gap leaves the first fold no training rows.
pub fn rolling_origin(
    m: usize,
    n_folds: usize,
    gap: usize,
) -> Result<Vec<(Range<usize>, Range<usize>)>> {
    if n_folds < 2 {
        return Err(CoreError::invalid(
            "folds",
            n_folds,
            "must be at least 2 (the one-standard-error rule needs a spread over folds)",
        ));
    }
    let v = m / (n_folds + 1);
    if v == 0 {
        return Err(CoreError::invalid(
            "folds",
            n_folds,
            format!("{m} rows cannot make {n_folds} validation blocks after a training block"),
        ));
    }
    let first = m - n_folds * v;
    if gap >= first {
        return Err(CoreError::invalid(
            "gap",
            gap,
            format!(
                "leaves the first fold no training rows (it has {first} rows before its validation block)"
            ),
        ));
    }
    Ok((0..n_folds)
        .map(|i| {
            let start = first + i * v;
            (0..start - gap, start..start + v)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_splits() {
        assert_eq!(n_train(0.3, 63551).unwrap(), 19065);
        assert_eq!(n_train(0.5, 63551).unwrap(), 31775);
        assert_eq!(n_train(0.7, 63551).unwrap(), 44485);
        assert_eq!(
            train_validation("train_fraction", 0.7, 10, 1).unwrap(),
            (0..7, 7..10)
        );
        assert_eq!(n_train(1.0, 10).unwrap(), 10);
    }

    #[test]
    fn rolling_origin_folds() {
        // scikit-learn: TimeSeriesSplit(n_splits=3, gap=1) on 10 rows.
        let folds = rolling_origin(10, 3, 1).unwrap();
        assert_eq!(folds, vec![(0..3, 4..6), (0..5, 6..8), (0..7, 8..10)]);
        assert_eq!(rolling_origin(10, 3, 0).unwrap()[0], (0..4, 4..6));
        assert!(rolling_origin(10, 1, 0).is_err());
        assert!(rolling_origin(3, 5, 0).is_err());
        assert!(rolling_origin(10, 3, 4).is_err());
    }

    #[test]
    fn rejects_bad_fractions() {
        for p in [0.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
            assert!(check_train_fraction(p).is_err());
        }
        for (p, min) in [(1.0, 1), (0.05, 1), (0.0, 1), (0.9, 2)] {
            let e = train_validation("train_fractions", p, 10, min).unwrap_err();
            assert!(e.to_string().contains("`train_fractions`"), "{e}");
        }
        let e = train_validation("train_fraction", 1.0, 10, 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("(0, 1)"), "{e}");
        assert_eq!(
            train_validation("train_fraction", 0.8, 10, 2).unwrap(),
            (0..8, 8..10)
        );
    }
}
