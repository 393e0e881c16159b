//! Writes a large synthetic pose data set for streaming runs and benchmarks: `rows` rows of
//! 12 columns, the camera's estimates x_tx … x_yaw and the truths y_tx … y_yaw (positions
//! ±500 mm with errors of about 10 mm that depend on the pose, angles in degrees within ±40°).
//!
//! ```text
//! cargo run --release --example stream_data -- 10000000 /tmp/poses.csv
//! ```
//!
//! The same seed and row count give the same file on any number of threads.

use std::io::Write;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The header of the file.
pub const HEADER: &str = "x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw,y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw";

/// Rows generated (and formatted) per task.
const BLOCK: usize = 1 << 16;

/// One row: the estimate and the truth.
fn row(rng: &mut ChaCha8Rng) -> [f64; 12] {
    let pos = |rng: &mut ChaCha8Rng| rng.random_range(-500.0..500.0);
    let t = [pos(rng), pos(rng), pos(rng) + 1000.0];
    let a = [
        rng.random_range(-30.0..30.0),
        rng.random_range(-20.0..20.0),
        rng.random_range(-40.0..40.0),
    ];
    let noise = |rng: &mut ChaCha8Rng, s: f64| s * (rng.random::<f64>() - 0.5);
    // Systematic errors: scale, offsets, a quadratic in depth and a coupling with the angles.
    let dz = (t[2] - 1000.0) / 500.0;
    let x = [
        t[0] * 1.004 + 3.0 + 2.0 * dz * dz + 0.05 * a[2] + noise(rng, 1.0),
        t[1] * 0.997 - 2.0 + 0.001 * t[0] * dz + noise(rng, 1.0),
        t[2] * 1.01 - 8.0 + 6.0 * dz * dz + noise(rng, 2.0),
        a[0] * 1.002 + 0.2 + 0.3 * dz + noise(rng, 0.05),
        a[1] * 0.998 - 0.1 + 0.001 * a[0] * a[2] / 10.0 + noise(rng, 0.05),
        a[2] + 0.3 + 0.002 * t[0] / 10.0 + noise(rng, 0.05),
    ];
    [
        x[0], x[1], x[2], x[3], x[4], x[5], t[0], t[1], t[2], a[0], a[1], a[2],
    ]
}

/// The rows `start..start + n`, each from its own seed, so blocks are independent.
fn block(start: usize, n: usize) -> Vec<[f64; 12]> {
    let mut rng = ChaCha8Rng::seed_from_u64(start as u64);
    (0..n).map(|_| row(&mut rng)).collect()
}

/// Writes `rows` rows as CSV to `csv`, and as a row-major float64 `.npy` matrix to `npy` when
/// given (the 12 columns, inputs then targets).
///
/// # Errors
/// The files cannot be written.
pub fn write(rows: usize, csv: &Path, npy: Option<&Path>) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(csv)?);
    writeln!(out, "{HEADER}")?;
    let mut npy = match npy {
        Some(p) => {
            let mut f = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(p)?);
            let mut header =
                format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, 12), }}");
            while (10 + header.len() + 1) % 64 != 0 {
                header.push(' ');
            }
            header.push('\n');
            f.write_all(b"\x93NUMPY\x01\x00")?;
            f.write_all(&(header.len() as u16).to_le_bytes())?;
            f.write_all(header.as_bytes())?;
            Some(f)
        }
        None => None,
    };
    let starts: Vec<usize> = (0..rows).step_by(BLOCK).collect();
    for group in starts.chunks(8) {
        let blocks: Vec<(Vec<[f64; 12]>, String)> = group
            .par_iter()
            .map(|&s| {
                let values = block(s, BLOCK.min(rows - s));
                let mut text = String::with_capacity(values.len() * 120);
                for r in &values {
                    for (j, v) in r.iter().enumerate() {
                        use std::fmt::Write as _;
                        let sep = if j == 11 { '\n' } else { ',' };
                        let _ = write!(text, "{v:?}{sep}");
                    }
                }
                (values, text)
            })
            .collect();
        for (values, text) in blocks {
            out.write_all(text.as_bytes())?;
            if let Some(f) = npy.as_mut() {
                for r in &values {
                    for v in r {
                        f.write_all(&v.to_le_bytes())?;
                    }
                }
            }
        }
    }
    out.flush()?;
    if let Some(mut f) = npy {
        f.flush()?;
    }
    Ok(())
}

#[allow(dead_code)] // the benchmark includes this file for `write` alone
fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: stream_data ROWS OUT.csv [OUT.npy]";
    let rows: usize = args
        .get(1)
        .and_then(|r| r.parse().ok())
        .ok_or_else(|| std::io::Error::other(usage))?;
    let csv = args.get(2).ok_or_else(|| std::io::Error::other(usage))?;
    write(rows, Path::new(csv), args.get(3).map(Path::new))
}
