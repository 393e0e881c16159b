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
    let mut sums = ColumnSums::new(name, Some(centre));
    sums.push(values);
    sums.finish()
}

/// What [`AngleDiagnostic`]s are made of for one angle column, summed over rows pushed a run at
/// a time (a streamed fit pushes its chunks): the values unwrapped about the centre, when it is
/// known, and the pitch values near gimbal lock. Pushing the rows in order in any number of
/// runs gives the same diagnostics as pushing them at once.
#[derive(Debug, Clone)]
pub struct ColumnSums {
    name: String,
    /// The centre, and the values it moves with the smallest and largest unwrapped value.
    crossing: Option<(f64, usize, f64, f64)>,
    /// Whether the column is a pitch, checked for gimbal lock.
    pitch: bool,
    near: usize,
    /// The value closest to ±90° so far (the first of equals), with its distance.
    closest: Option<(f64, f64)>,
    n_rows: usize,
}

impl ColumnSums {
    /// Empty sums for the angle column `name`; `centre` is the circular mean its values are
    /// unwrapped about, or `None` to check only the gimbal lock (a crossing is then not seen).
    pub fn new(name: &str, centre: Option<f64>) -> Self {
        Self {
            name: name.to_owned(),
            crossing: centre.map(|c| (c, 0, f64::INFINITY, f64::NEG_INFINITY)),
            pitch: is_pitch_name(name),
            near: 0,
            closest: None,
            n_rows: 0,
        }
    }

    /// Adds the column's next values.
    pub fn push(&mut self, values: ArrayView1<'_, f64>) {
        self.n_rows += values.len();
        if let Some((centre, shifted, low, high)) = &mut self.crossing {
            // Four running extremes and counts, merged at the end: the same smallest and largest
            // value and the same count as one pass (minimum, maximum and sum of integers do not
            // depend on the order), without one chain of dependent comparisons through every row.
            let (mut lows, mut highs, mut moved) = ([*low; 4], [*high; 4], [0usize; 4]);
            let mut add = |lane: usize, x: f64| {
                let u = unwrap_about(x, *centre);
                moved[lane] += usize::from(u != x);
                (lows[lane], highs[lane]) = (lows[lane].min(u), highs[lane].max(u));
            };
            match values.as_slice() {
                Some(values) => {
                    let mut chunks = values.chunks_exact(4);
                    for chunk in &mut chunks {
                        chunk.iter().enumerate().for_each(|(lane, &x)| add(lane, x));
                    }
                    chunks.remainder().iter().for_each(|&x| add(0, x));
                }
                None => values.iter().for_each(|&x| add(0, x)),
            }
            *shifted += moved.iter().sum::<usize>();
            *low = lows.into_iter().fold(*low, f64::min);
            *high = highs.into_iter().fold(*high, f64::max);
        }
        if self.pitch {
            let distance = |x: f64| (wrap(x).abs() - 90.0).abs();
            for &x in values {
                let d = distance(x);
                if d <= GIMBAL_LOCK_MARGIN {
                    self.near += 1;
                }
                if self
                    .closest
                    .is_none_or(|(_, best)| d.total_cmp(&best).is_lt())
                {
                    self.closest = Some((x, d));
                }
            }
        }
    }

    /// The diagnostics of the values pushed: a crossing when the centre moved some, gimbal
    /// lock when a pitch came near it.
    pub fn finish(&self) -> Vec<AngleDiagnostic> {
        let mut out = Vec::new();
        if let Some((centre, shifted, low, high)) = self.crossing
            && shifted > 0
        {
            out.push(AngleDiagnostic::CrossesWrap {
                column: self.name.clone(),
                centre,
                shifted,
                n_rows: self.n_rows,
                low,
                high,
            });
        }
        if let (true, Some((closest, _))) = (self.near > 0, self.closest) {
            out.push(AngleDiagnostic::NearGimbalLock {
                column: self.name.clone(),
                closest: wrap(closest),
                near: self.near,
                n_rows: self.n_rows,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, s};

    #[test]
    fn contiguous_and_strided_columns_give_the_same_diagnostics() {
        // A pitch near gimbal lock crossing ±180° now and then: both checks, both paths (a
        // contiguous column is read four lanes at a time, a strided one value by value), and
        // lengths that leave every remainder.
        let m = Array2::from_shape_fn((1003, 2), |(i, j)| {
            let t = i as f64 * 0.37;
            if j == 0 {
                wrap(175.0 + 20.0 * t.sin())
            } else {
                89.0 + t.cos()
            }
        });
        for rows in [0, 1, 2, 3, 4, 5, 998, 1003] {
            for j in 0..2 {
                let strided = m.slice(s![..rows, j]);
                let contiguous = strided.to_owned();
                let mut a = ColumnSums::new("x_pitch", Some(170.0));
                a.push(strided);
                let mut b = ColumnSums::new("x_pitch", Some(170.0));
                b.push(contiguous.view());
                assert_eq!(a.finish(), b.finish(), "{rows} rows of column {j}");
                assert_eq!(
                    (a.crossing, a.near, a.closest),
                    (b.crossing, b.near, b.closest)
                );
            }
        }
        // Non-vacuous: the full columns cross and come near the lock.
        let mut full = ColumnSums::new("x_pitch", Some(170.0));
        full.push(m.column(0));
        assert!(matches!(
            full.finish()[0],
            AngleDiagnostic::CrossesWrap { .. }
        ));
    }
}
