//! The streamed fit end to end: `sins_core::stream::fit` on a 10⁶-row, 12-column CSV file
//! (≈ 226 MB, written here by `examples/stream_data.rs` in a temporary directory) and on the
//! same rows as a `.npy` matrix (96 MB), the paper's configuration (degree 2, STLSQ λ = 0.001,
//! the first 70 % of the rows): the row count, the chunked parse on both cores and the Gram
//! sums, as `sins fit --stream` runs them.
//!
//! Groups (throughput in bytes of the file, criterion prints MB/s):
//! - `stream_fit/csv_1e6`, `stream_fit/npy_1e6`.
//!
//! Peak memory and the 10⁷-row figures are measured with `/usr/bin/time -v` on the binary (see
//! the README); criterion measures time only.
//!
//! Run: `cargo bench --bench stream` (about a minute).

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sins_core::FitOptions;
use sins_core::angles::AngleColumns;
use sins_core::stream::{DataStream, TrainRows, fit};
use sins_library::Polynomial;
use sins_solvers::StlsqParams;

#[path = "../examples/stream_data.rs"]
mod data;

const ROWS: usize = 1_000_000;

fn names(list: &str) -> Vec<String> {
    list.split(',').map(str::to_owned).collect()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let (csv, npy) = (dir.path().join("poses.csv"), dir.path().join("poses.npy"));
    data::write(ROWS, &csv, Some(&npy)).expect("data written");
    let inputs = names("x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw");
    let targets = names("y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw");
    let library = Polynomial::new(2).expect("degree 2");
    let solver = StlsqParams::new(0.001).check().expect("valid");
    let mut group = c.benchmark_group("stream_fit");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(20));
    for (name, path) in [("csv_1e6", &csv), ("npy_1e6", &npy)] {
        let size = std::fs::metadata(path).expect("written").len();
        group.throughput(Throughput::Bytes(size));
        group.bench_function(name, |b| {
            b.iter(|| {
                let stream = DataStream::open(
                    Path::new(path),
                    None,
                    &inputs,
                    &targets,
                    &AngleColumns::ByName,
                )
                .expect("opens");
                fit(
                    &stream,
                    TrainRows::Fraction(0.7),
                    &library,
                    &solver,
                    &FitOptions::default(),
                    &mut [],
                    &mut |_| {},
                )
                .expect("fits")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
