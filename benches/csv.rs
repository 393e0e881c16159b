//! Reading numeric CSV: the chunked reader's parse throughput and `Table` on the paper's file.
//!
//! The files are written here, seeded, in the shape of `sins simulate`'s output: a time, a
//! trajectory number, a text stop label (`P1`), a marker count, the 12 pose columns printed in
//! Rust's shortest round-trip form, and an empty last column. Only the 12 pose columns are read.
//!
//! Groups (throughput in bytes of the file, criterion prints MB/s):
//! - `csv_stream/{1,2}_threads`: `CsvSource::chunks` over a 200 000-row file (≈ 51 MB), chunks
//!   of 16 384 rows, on a rayon pool of 1 and of 2 threads;
//! - `csv_stream/count_rows`: the row count pass alone;
//! - `csv_parse/one_core`: `CsvSource::chunks` on a pool of 1 thread over a file of the 12 pose
//!   columns only (200 000 rows, ≈ 45 MB), every column read: the per-core parse rate;
//! - `csv_table/read_columns`: `Table::read` + `Table::columns` on a 63 551-row file (the
//!   paper's size, ≈ 16 MB), as `sins fit` reads its data;
//! - `csv_table/string_records`: the path `Table` took before, for reference: the `csv` crate's
//!   trimmed `StringRecord`s, then `str::parse` of the 12 columns.
//!
//! Target (issue 10): at least 400 MB/s on one core.
//!
//! Run: `cargo bench --bench csv -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;
use std::io::Write;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sins_core::{CsvSource, Table};

const POSE_COLUMNS: [&str; 12] = [
    "x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw", "y_tx", "y_ty", "y_tz", "y_roll",
    "y_pitch", "y_yaw",
];

/// Writes `rows` rows shaped like the simulated experiment to `path`; returns its size.
fn write_file(path: &Path, rows: usize, seed: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).expect("writable"));
    write!(out, "t,trajectory,stop,visible_markers,").expect("written");
    writeln!(out, "{},missing", POSE_COLUMNS.join(",")).expect("written");
    let scales = [200.0, 60.0, 2000.0, 1.0, 10.0, 10.0];
    for i in 0..rows {
        write!(out, "{},{},P{},4", i as f64 * 0.1, i / 5000, i % 9 + 1).expect("written");
        for k in 0..12 {
            let v: f64 = scales[k % 6] * (rng.random::<f64>() - 0.3);
            write!(out, ",{v}").expect("written");
        }
        writeln!(out, ",").expect("written");
    }
    out.flush().expect("written");
    std::fs::metadata(path).expect("written").len()
}

/// Writes `rows` rows of the 12 pose columns alone to `path`; returns its size.
fn write_numeric(path: &Path, rows: usize, seed: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).expect("writable"));
    writeln!(out, "{}", POSE_COLUMNS.join(",")).expect("written");
    let scales = [200.0, 60.0, 2000.0, 1.0, 10.0, 10.0];
    for _ in 0..rows {
        for k in 0..12 {
            let v: f64 = scales[k % 6] * (rng.random::<f64>() - 0.3);
            let sep = if k == 11 { '\n' } else { ',' };
            write!(out, "{v}{sep}").expect("written");
        }
    }
    out.flush().expect("written");
    std::fs::metadata(path).expect("written").len()
}

fn pose_names() -> Vec<String> {
    POSE_COLUMNS.map(String::from).to_vec()
}

/// Reads every chunk and sums its values, so that nothing is optimised away.
fn stream(source: &CsvSource, names: &[String]) -> f64 {
    source
        .chunks(names, 16_384)
        .expect("columns exist")
        .map(|chunk| chunk.expect("valid rows").data().sum())
        .sum()
}

/// The old `Table` path: string records, trimmed, then `str::parse` column by column.
fn string_records(path: &Path, names: &[String]) -> f64 {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .expect("readable");
    let headers = rdr.headers().expect("header").clone();
    let index: Vec<usize> = names
        .iter()
        .map(|n| headers.iter().position(|h| h == n).expect("column"))
        .collect();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.expect("valid")).collect();
    let mut sum = 0.0;
    for &i in &index {
        for row in &rows {
            sum += row[i].parse::<f64>().expect("number");
        }
    }
    sum
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let names = pose_names();

    let big = dir.path().join("big.csv");
    let big_len = write_file(&big, 200_000, 1);
    let source = CsvSource::open(&big).expect("valid file");
    let mut group = c.benchmark_group("csv_stream");
    group.throughput(Throughput::Bytes(big_len));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| pool.install(|| black_box(stream(&source, &names))))
        });
    }
    group.bench_function("count_rows", |b| {
        b.iter(|| black_box(source.count_rows().expect("readable")))
    });
    group.finish();

    let numeric = dir.path().join("numeric.csv");
    let numeric_len = write_numeric(&numeric, 200_000, 3);
    let source = CsvSource::open(&numeric).expect("valid file");
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("csv_parse");
    group.throughput(Throughput::Bytes(numeric_len));
    group.bench_function("one_core", |b| {
        b.iter(|| one.install(|| black_box(stream(&source, &names))))
    });
    group.finish();

    let paper = dir.path().join("paper.csv");
    let paper_len = write_file(&paper, sins::experiment::PAPER_SAMPLES, 2);
    let mut group = c.benchmark_group("csv_table");
    group.throughput(Throughput::Bytes(paper_len));
    group.bench_function("read_columns", |b| {
        b.iter(|| {
            let table = Table::read(&paper).expect("valid file");
            black_box(table.columns(&names).expect("columns exist"))
        })
    });
    group.bench_function("string_records", |b| {
        b.iter(|| black_box(string_records(&paper, &names)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
