//! Prediction and `.npy` reading throughput, on the synthetic pose files of
//! `examples/stream_data.rs` (12 columns, written here in a temporary directory) and the
//! paper's 28 × 6 model (degree 2, STLSQ λ = 0.001, fitted on the 10⁵-row file).
//!
//! Groups:
//! - `predict/in_memory/{1e5,1e6}`: `SparseModel::predict` on rows already in memory
//!   (throughput in rows, criterion prints elements/s);
//! - `predict/streamed/{1e5,1e6}`: the release binary's `sins predict --stream`, from the CSV
//!   file to a CSV file in the temporary directory: read, predict, format and write, as a user
//!   runs it (rows/s; a process start and the model's load, ~ms, included);
//! - `npy_read/{dataset,stream}_1e6`: a 10⁶-row `.npy` matrix (96 MB) read whole by
//!   `Dataset::read` and in chunks by `DataStream::for_each` (bytes/s, criterion prints MB/s).
//!
//! Run: `cargo bench --bench predict` (about two minutes).

use std::ffi::OsStr;
use std::hint::black_box;
use std::ops::ControlFlow;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sins_core::angles::AngleColumns;
use sins_core::stream::DataStream;
use sins_core::{Dataset, SparseModel};
use sins_library::Polynomial;
use sins_solvers::StlsqParams;

#[path = "../examples/stream_data.rs"]
mod data;

fn names(list: &str) -> Vec<String> {
    list.split(',').map(str::to_owned).collect()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let inputs = names("x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw");
    let targets = names("y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw");
    let sizes = [("1e5", 100_000), ("1e6", 1_000_000)];
    let files: Vec<_> = sizes
        .iter()
        .map(|&(name, rows)| {
            let csv = dir.path().join(format!("poses-{name}.csv"));
            let npy = dir.path().join(format!("poses-{name}.npy"));
            data::write(rows, &csv, Some(&npy)).expect("data written");
            (name, rows, csv, npy)
        })
        .collect();
    let read = |path: &Path| Dataset::read(path, None, &inputs, &targets).expect("reads");
    let model = {
        let train = read(&files[0].2);
        let solver = StlsqParams::new(0.001).check().expect("valid");
        let library = Polynomial::new(2).expect("degree 2");
        SparseModel::fit(&train, &library, &solver).expect("fits")
    };
    assert_eq!(model.terms().len(), 28);
    let model_file = dir.path().join("model.json");
    model.save(&model_file).expect("saved");

    let mut group = c.benchmark_group("predict");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    for (name, rows, csv, _) in &files {
        group.throughput(Throughput::Elements(*rows as u64));
        let x = read(csv);
        group.bench_function(format!("in_memory/{name}"), |b| {
            b.iter(|| model.predict(black_box(x.inputs())).expect("predicts"))
        });
        let out = dir.path().join(format!("predicted-{name}.csv"));
        group.bench_function(format!("streamed/{name}"), |b| {
            b.iter(|| {
                let status = Command::new(env!("CARGO_BIN_EXE_sins"))
                    .args([
                        OsStr::new("predict"),
                        OsStr::new("--stream"),
                        OsStr::new("--model"),
                        model_file.as_os_str(),
                        OsStr::new("--data"),
                        csv.as_os_str(),
                        OsStr::new("--out"),
                        out.as_os_str(),
                    ])
                    .stdout(std::process::Stdio::null())
                    .status()
                    .expect("runs");
                assert!(status.success());
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("npy_read");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    let npy = &files[1].3;
    group.throughput(Throughput::Bytes(
        std::fs::metadata(npy).expect("written").len(),
    ));
    group.bench_function("dataset_1e6", |b| b.iter(|| read(npy)));
    group.bench_function("stream_1e6", |b| {
        b.iter(|| {
            let stream = DataStream::open(npy, None, &inputs, &targets, &AngleColumns::ByName)
                .expect("opens");
            let mut rows = 0;
            stream
                .for_each(0..usize::MAX, 0, &mut |_| {}, &mut |chunk| {
                    rows += black_box(chunk.inputs()).nrows();
                    Ok(ControlFlow::Continue(()))
                })
                .expect("reads");
            rows
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
