//! `sins compare` streamed against in memory: the default variants on the same 10⁵ rows of
//! the synthetic pose file of `examples/stream_data.rs` (12 columns, ≈ 23 MB, written here in a
//! temporary directory), 70 % training, 5 rolling-origin folds for the cross-validated levels,
//! as `sins compare` runs them with and without `--stream`.
//!
//! Groups (throughput in bytes of the file, criterion prints MB/s):
//! - `compare/in_memory_1e5`: `Dataset::read` of the whole file, then `compare`;
//! - `compare/streamed_1e5`: `DataStream::open`, then `compare_streamed` (the rows counted,
//!   then one pass over the training rows for every variant's sums, one over the folds'
//!   validation blocks and one over the validation rows, each a chunked parse of the file).
//!
//! Run: `cargo bench --bench compare` (about half a minute).

use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sins::compare::{CompareOptions, Variant, compare, compare_streamed, default_variants};
use sins_core::Dataset;
use sins_core::angles::AngleColumns;
use sins_core::stream::DataStream;

#[path = "../examples/stream_data.rs"]
mod data;

const ROWS: usize = 100_000;

fn names(list: &str) -> Vec<String> {
    list.split(',').map(str::to_owned).collect()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("poses.csv");
    data::write(ROWS, &csv, None).expect("data written");
    let inputs = names("x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw");
    let targets = names("y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw");
    let angles = AngleColumns::ByName;
    let variants: Vec<Variant> = default_variants(&inputs, &angles)
        .iter()
        .map(|(name, spec)| Variant::parse(name, spec, &inputs, &angles).expect("valid variant"))
        .collect();
    let options = CompareOptions::default();

    let mut group = c.benchmark_group("compare");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    group.throughput(Throughput::Bytes(
        std::fs::metadata(&csv).expect("written").len(),
    ));
    group.bench_function("in_memory_1e5", |b| {
        b.iter(|| {
            let data = Dataset::read(&csv, None, &inputs, &targets)
                .and_then(|d| d.with_angles(&angles))
                .expect("reads");
            compare(&data, &variants, &options).expect("compares")
        })
    });
    group.bench_function("streamed_1e5", |b| {
        b.iter(|| {
            let stream =
                DataStream::open(Path::new(&csv), None, &inputs, &targets, &angles).expect("opens");
            compare_streamed(&stream, &variants, &options, &mut |_, _| {}).expect("compares")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
