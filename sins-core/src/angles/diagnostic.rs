//! What the angle columns of a fit's data tell its user: crossings of ±180° and gimbal lock.

use ndarray::ArrayView1;
use serde::{Deserialize, Serialize};

use super::{GIMBAL_LOCK_MARGIN, is_pitch_name, unwrap_about, wrap};

/// A condition of the angle columns of a fit's data (not of its solver), reported beside the
/// fit's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum AngleDiagnostic {
    /// Some values lie more than 180° from the column's circular mean: the series crosses ±180°
    /// (or is given outside (−180°, 180°]). The fit uses them unwrapped about the mean.
    CrossesWrap {
        /// The column.
        column: String,
        /// Its circular mean, degrees.
        centre: f64,
        /// How many values were unwrapped (moved by a multiple of 360°).
        shifted: usize,
        /// The rows looked at.
        n_rows: usize,
        /// The smallest unwrapped value.
        low: f64,
        /// The largest unwrapped value.
        high: f64,
    },
    /// A pitch column (by name, [`is_pitch_name`]) comes within [`GIMBAL_LOCK_MARGIN`] of ±90°,
    /// where roll and yaw are not determined.
    NearGimbalLock {
        /// The column.
        column: String,
        /// The value closest to ±90°, degrees.
        closest: f64,
        /// How many values are within the margin.
        near: usize,
        /// The rows looked at.
        n_rows: usize,
    },
}

impl AngleDiagnostic {
    /// The column the diagnostic is about.
    pub fn column(&self) -> &str {
        match self {
            Self::CrossesWrap { column, .. } | Self::NearGimbalLock { column, .. } => column,
        }
    }

    /// The kind, as in the JSON's `"kind"`: `"crosses_wrap"` or `"near_gimbal_lock"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::CrossesWrap { .. } => "crosses_wrap",
            Self::NearGimbalLock { .. } => "near_gimbal_lock",
        }
    }

    /// A sentence for the user, naming the column.
    pub fn describe(&self) -> String {
        let deg = |v: f64| format!("{}°", crate::numbers::fixed(v, 3));
        match self {
            Self::CrossesWrap {
                column,
                centre,
                shifted,
                n_rows,
                low,
                high,
            } => format!(
                "{column}: {shifted} of {n_rows} values lie more than 180° from the column's \
                 circular mean {}: the angles cross ±180° (or are given outside (−180°, 180°]); \
                 the fit uses them unwrapped to {} … {} and wraps predictions back to \
                 (−180°, 180°]",
                deg(*centre),
                deg(*low),
                deg(*high)
            ),
            Self::NearGimbalLock {
                column,
                closest,
                near,
                n_rows,
            } => format!(
                "{column}: {near} of {n_rows} pitch values (a pitch by the column's name) are \
                 within {} of gimbal lock at ±90° (closest {}); there roll and yaw are not \
                 determined, and a model of them is unreliable",
                deg(GIMBAL_LOCK_MARGIN),
                deg(*closest)
            ),
        }
    }
}

pub(super) fn column_diagnostics(
    name: &str,
    centre: f64,
    values: ArrayView1<'_, f64>,
) -> Vec<AngleDiagnostic> {
    let mut out = Vec::new();
    let n_rows = values.len();
    let shifted = values
        .iter()
        .filter(|&&x| unwrap_about(x, centre) != x)
        .count();
    if shifted > 0 {
        let (low, high) = values
            .iter()
            .map(|&x| unwrap_about(x, centre))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), u| {
                (lo.min(u), hi.max(u))
            });
        out.push(AngleDiagnostic::CrossesWrap {
            column: name.to_owned(),
            centre,
            shifted,
            n_rows,
            low,
            high,
        });
    }
    if is_pitch_name(name) {
        let distance = |x: f64| (wrap(x).abs() - 90.0).abs();
        let near = values
            .iter()
            .filter(|&&x| distance(x) <= GIMBAL_LOCK_MARGIN)
            .count();
        let closest = values
            .iter()
            .copied()
            .min_by(|a, b| distance(*a).total_cmp(&distance(*b)));
        if let (true, Some(closest)) = (near > 0, closest) {
            out.push(AngleDiagnostic::NearGimbalLock {
                column: name.to_owned(),
                closest: wrap(closest),
                near,
                n_rows,
            });
        }
    }
    out
}
