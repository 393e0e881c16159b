//! The estimate's error per axis, as the paper's tables give it: the mean absolute error and
//! the standard deviation of the absolute error (n − 1 normalisation, MATLAB's `std`).

use serde::Serialize;

/// Per-axis statistics of `|x − y|` over a set of rows, axes `[Tx, Ty, Tz, roll, pitch, yaw]`
/// (mm, degrees). Angle differences are wrapped into (−180°, 180°].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisErrors {
    /// Rows compared.
    pub n: usize,
    /// Mean absolute error per axis.
    pub mae: [f64; 6],
    /// Standard deviation of the absolute error per axis (n − 1); 0 for fewer than 2 rows.
    pub std: [f64; 6],
    /// Largest absolute error per axis.
    pub max: [f64; 6],
}

/// `a − b` on axis `k`, angles (axes 3–5) wrapped into (−180°, 180°].
fn difference(k: usize, a: f64, b: f64) -> f64 {
    let d = a - b;
    if k < 3 {
        d
    } else {
        let w = d.rem_euclid(360.0);
        if w > 180.0 { w - 360.0 } else { w }
    }
}

impl AxisErrors {
    /// Statistics of `|x − y|` over the pairs `(x, y)`; all zeros for none.
    pub fn between<'a>(pairs: impl IntoIterator<Item = (&'a [f64; 6], &'a [f64; 6])>) -> Self {
        // Welford's running mean and sum of squared deviations, per axis.
        let (mut n, mut mean, mut m2, mut max) = (0usize, [0.0; 6], [0.0; 6], [0.0f64; 6]);
        for (x, y) in pairs {
            n += 1;
            for k in 0..6 {
                let e = difference(k, x[k], y[k]).abs();
                let delta = e - mean[k];
                mean[k] += delta / n as f64;
                m2[k] += delta * (e - mean[k]);
                max[k] = max[k].max(e);
            }
        }
        let std = if n > 1 {
            m2.map(|s| (s / (n - 1) as f64).sqrt())
        } else {
            [0.0; 6]
        };
        Self {
            n,
            mae: mean,
            std,
            max,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mae_and_std_of_absolute_errors_with_wrapped_angles() {
        let y = [0.0, 0.0, 0.0, 179.0, 0.0, 0.0];
        let xs = [
            [1.0, -2.0, 3.0, -179.0, 0.5, 0.0],
            [-3.0, 2.0, 3.0, 178.0, -0.5, 0.0],
        ];
        let e = AxisErrors::between(xs.iter().map(|x| (x, &y)));
        assert_eq!(e.n, 2);
        assert_eq!(e.mae[..3], [2.0, 2.0, 3.0]);
        // −179 − 179 wraps to 2°, 178 − 179 is −1°.
        assert_relative_eq!(e.mae[3], 1.5, epsilon = 1e-12);
        assert_relative_eq!(e.std[0], 2f64.sqrt(), epsilon = 1e-12);
        assert_eq!(e.std[2], 0.0);
        assert_eq!(e.max[3], 2.0);
        assert_eq!(AxisErrors::between(std::iter::empty()).n, 0);
    }
}
