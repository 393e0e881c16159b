//! A seeded stand-in for the paper's experiment: a time series of robot poses along ISO 9283-like
//! trajectories (the laser tracker's ground truth) and a camera's estimates of them with the
//! error structure a monocular PnP shows.
//!
//! It lets every command, example and benchmark run on any machine with no data files. The error
//! model is planted, so a correction model has something real to find: a depth-proportional
//! scale error (focal length off by 0.6 %), lateral offsets growing with distance (principal
//! point off by a few pixels), a rotation-to-position coupling (registration), constant angle
//! offsets with a weak cross-coupling, and noise growing with distance. Magnitudes follow the
//! paper: about 10 mm and 1° of error before correction.

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use sins_core::{CoreError, Dataset, Result};

/// Names of the camera-estimate columns (the inputs), in mm and degrees.
pub const INPUT_NAMES: [&str; 6] = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"];
/// Names of the ground-truth columns (the targets), in mm and degrees.
pub const TARGET_NAMES: [&str; 6] = ["y_tx", "y_ty", "y_tz", "y_roll", "y_pitch", "y_yaw"];
/// The paper's number of synchronised samples.
pub const PAPER_ROWS: usize = 63_551;

/// Samples the robot dwells at each of the five test points (5 s at ~10 Hz).
const DWELL: usize = 50;
/// Workspace: the paper's 1140 × 610 × 945 mm, its near corner 1 m in front of the camera.
const CUBE_MIN: [f64; 3] = [1000.0, -305.0, -472.5];
const CUBE_SIZE: [f64; 3] = [1140.0, 610.0, 945.0];

/// Generates `rows` samples with `seed`: inputs `x_*` (camera), targets `y_*` (tracker).
///
/// Same `rows` and `seed` give bit-identical data on every machine.
///
/// # Errors
/// [`CoreError::InvalidParameter`] for `rows == 0`.
pub fn paper_like(rows: usize, seed: u64) -> Result<Dataset> {
    if rows == 0 {
        return Err(CoreError::invalid("--rows", 0, "at least one row"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let truth = trajectories(rows, &mut rng);
    let mut x = Array2::<f64>::zeros((rows, 6));
    for (i, y) in truth.iter().enumerate() {
        let est = camera_estimate(y, &mut rng);
        for j in 0..6 {
            x[(i, j)] = est[j];
        }
    }
    let y = Array2::from_shape_fn((rows, 6), |(i, j)| truth[i][j]);
    let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect();
    Dataset::new(x, y, names(&INPUT_NAMES), names(&TARGET_NAMES))
}

/// Ground-truth poses: trajectories cycling P1→P5→P4→P3→P2 on a diagonal plane of a random
/// sub-cube, dwelling at each point, with the orientation changing continuously.
fn trajectories(rows: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 6]> {
    let mut out = Vec::with_capacity(rows);
    let mut t = 0usize;
    while out.len() < rows {
        // A sub-cube covering 60–100 % of the workspace along each axis.
        let mut lo = [0.0; 3];
        let mut size = [0.0; 3];
        for a in 0..3 {
            let frac = rng.random_range(0.6..1.0);
            size[a] = CUBE_SIZE[a] * frac;
            lo[a] = CUBE_MIN[a] + rng.random_range(0.0..(CUBE_SIZE[a] - size[a]).max(1e-9));
        }
        // Diagonal plane through C1-C2-C7-C8: plane coordinates (u, v) in [0, 1]².
        let point = |u: f64, v: f64| {
            [
                lo[0] + u * size[0],
                lo[1] + v * size[1],
                lo[2] + u * size[2],
            ]
        };
        let plane = [(0.5, 0.5), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9), (0.1, 0.1)];
        let order = [0usize, 4, 3, 2, 1, 0];
        let speed = rng.random_range(15.0..40.0); // mm per sample
        for w in order.windows(2) {
            let (a, b) = (
                point(plane[w[0]].0, plane[w[0]].1),
                point(plane[w[1]].0, plane[w[1]].1),
            );
            let dist =
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
            let steps = (dist / speed).ceil().max(1.0) as usize;
            for s in 0..DWELL + steps {
                let f = s.saturating_sub(DWELL) as f64 / steps as f64;
                let p = [
                    a[0] + f * (b[0] - a[0]),
                    a[1] + f * (b[1] - a[1]),
                    a[2] + f * (b[2] - a[2]),
                ];
                out.push(with_orientation(p, t));
                t += 1;
                if out.len() == rows {
                    return out;
                }
            }
        }
    }
    out
}

/// Roll, pitch and yaw (degrees) varying continuously with the sample index, with
/// incommensurate periods of 30–170 samples so every stretch of a few thousand samples covers
/// the orientation range.
fn with_orientation(p: [f64; 3], t: usize) -> [f64; 6] {
    let s = t as f64;
    [
        p[0],
        p[1],
        p[2],
        12.0 * (s / 97.0).sin() + 4.0 * (s / 31.0).cos(),
        10.0 * (s / 131.0 + 1.0).sin(),
        15.0 * (s / 173.0 + 2.0).sin() + 3.0 * (s / 41.0).sin(),
    ]
}

/// The camera's estimate of the true pose `y`, with the planted error structure.
fn camera_estimate(y: &[f64; 6], rng: &mut ChaCha8Rng) -> [f64; 6] {
    let dist = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
    let u = dist / 1000.0; // metres from the camera
    let (roll, pitch, yaw) = (y[3], y[4], y[5]);
    let mut n = || -> f64 { rng.sample(StandardNormal) };
    let noise_mm = 1.0 + 2.5 * u;
    let noise_deg = 0.15 + 0.25 * u;
    [
        // Depth (the camera looks along x): focal length 0.6 % off, plus registration coupling.
        y[0] * 1.006 + 2.0 + 0.35 * roll + 0.02 * roll * roll + noise_mm * 2.0 * n(),
        y[1] + 4.0 * u - 0.3 * yaw + 0.012 * y[0] * roll / 100.0 + noise_mm * n(),
        y[2] - 5.0 * u + 0.25 * pitch + 0.01 * y[2] - 0.015 * roll * roll + noise_mm * 1.5 * n(),
        roll * 1.02 + 0.8 + 0.01 * pitch * yaw / 10.0 + noise_deg * n(),
        pitch - 0.6 + 0.015 * roll + noise_deg * 1.5 * n(),
        yaw * 0.98 + 0.7 + 0.02 * roll + noise_deg * 1.2 * n(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use sins_core::ErrorStats;

    #[test]
    fn deterministic_and_paper_sized_errors() {
        let a = paper_like(5000, 7).unwrap();
        let b = paper_like(5000, 7).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, paper_like(5000, 8).unwrap());
        let e = ErrorStats::compute(a.targets(), a.inputs()).unwrap();
        for (j, mae) in e.mae.iter().enumerate() {
            let (lo, hi) = if j < 3 { (2.0, 40.0) } else { (0.2, 3.0) };
            assert!((lo..hi).contains(mae), "axis {j}: baseline MAE {mae}");
        }
        assert!(paper_like(0, 1).is_err());
    }
}
