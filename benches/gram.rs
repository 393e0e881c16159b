//! The Gram pass (normal equations) on the paper's problem size, and the `GramAccumulator`'s
//! parts: 63 551 rows × 6 inputs of the simulated experiment, the 28-term degree-2 library,
//! 6 targets.
//!
//! Groups:
//! - `gram/{30,50,70}`: `NormalEquations::accumulate` on the training rows of each split;
//! - `gram_accumulator/push_70`: one `push` of the 70 % split into a fresh accumulator, then
//!   `finish` (the same work as `gram/70`, through the accumulator's API);
//! - `gram_accumulator/merge`: merging the sums of the second half of the 70 % split into those
//!   of the first (the pairwise update alone, no rows);
//! - `gram_accumulator/finish`: the normal equations from the sums alone;
//! - `gram_parallel/{serial,parallel}/{70,10M}`: `push` on a pool of one thread against two
//!   (its chunks of `PARALLEL_CHUNK_ROWS` rows summed on the pool's threads; the same sums) at
//!   the 70 % split and at 10⁷ synthetic rows;
//! - `gram_sharing/{moments,columns}/70`: one thread, the paper's library (each moment of ΨᵀΨ
//!   summed once, about the inputs' shift) against the same 28 terms with x_0² placed before
//!   x_0, which the pass cannot form as a product, so nothing is shared (the whole triangle,
//!   about the columns' shift): what sharing the moments gives;
//! - `qr_accumulator/push_70`: the cost of `--stable` against `gram_accumulator/push_70`: one
//!   `QrAccumulator` push of the 70 % split and `finish` (the TSQR of `[Ψ | Y]`, its normal
//!   equations and its R in term order).
//!
//! Run: `cargo bench --bench gram -- --warm-up-time 1 --measurement-time 3` (the Gram and QR
//! passes alone: append `push_70`).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ndarray::{Array2, ArrayView2, ShapeBuilder, s};
use sins_core::{Features, GramAccumulator, NormalEquations, QrAccumulator};
use sins_library::Polynomial;

const ROWS: usize = sins::experiment::PAPER_SAMPLES;
const INPUTS: usize = 6;

/// The seeded stand-in for the paper's data set, column-major as the pass reads it.
fn simulated_data() -> (Array2<f64>, Array2<f64>) {
    let data = sins::experiment::paper_dataset(ROWS, 2024).expect("valid size");
    (data.inputs().to_owned(), data.targets().to_owned())
}

/// `rows` rows of smooth synthetic poses (positions ~10³ mm, angles ~10°), column-major.
fn synthetic(rows: usize) -> (Array2<f64>, Array2<f64>) {
    let value = |r: usize, c: usize| {
        let t = r as f64 * 1e-3;
        let scale = if c < 3 { 1000.0 } else { 10.0 };
        scale * (t * (c + 1) as f64).sin() + scale
    };
    let x = Array2::from_shape_fn((rows, INPUTS).f(), |(r, c)| value(r, c));
    let y = Array2::from_shape_fn((rows, INPUTS).f(), |(r, c)| 1.001 * value(r, c) + 0.1);
    (x, y)
}

fn accumulated(f: &Features, x: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>) -> GramAccumulator {
    let mut acc = GramAccumulator::for_features(f, y.ncols()).unwrap();
    acc.push(f, x, y).expect("valid rows");
    acc
}

fn bench(c: &mut Criterion) {
    let (x, y) = simulated_data();
    assert!(x.t().is_standard_layout(), "column-major inputs");
    let library = Polynomial {
        degree: 2,
        include_bias: true,
        interaction_only: false,
    };
    let features = Features::from_library(&library, INPUTS).expect("28 terms");
    let split = |percent: usize| (percent as f64 / 100.0 * ROWS as f64).floor() as usize;

    let mut group = c.benchmark_group("gram");
    for percent in [30usize, 50, 70] {
        let n_train = split(percent);
        let (xt, yt) = (x.slice(s![..n_train, ..]), y.slice(s![..n_train, ..]));
        group.bench_with_input(BenchmarkId::from_parameter(percent), &n_train, |b, _| {
            b.iter(|| {
                black_box(
                    NormalEquations::accumulate(&features, black_box(xt), black_box(yt))
                        .expect("valid rows"),
                )
            })
        });
    }
    group.finish();

    let n_train = split(70);
    let (xt, yt) = (x.slice(s![..n_train, ..]), y.slice(s![..n_train, ..]));
    let half = n_train / 2;
    let first = accumulated(
        &features,
        xt.slice(s![..half, ..]),
        yt.slice(s![..half, ..]),
    );
    let second = accumulated(
        &features,
        xt.slice(s![half.., ..]),
        yt.slice(s![half.., ..]),
    );
    let mut group = c.benchmark_group("gram_accumulator");
    group.bench_function("push_70", |b| {
        b.iter(|| {
            black_box(
                accumulated(&features, black_box(xt), black_box(yt))
                    .finish()
                    .expect("rows"),
            )
        })
    });
    group.bench_function("merge", |b| {
        b.iter(|| {
            let mut sums = first.clone();
            sums.merge(black_box(&second)).expect("same columns");
            black_box(sums)
        })
    });
    group.bench_function("finish", |b| {
        b.iter(|| black_box(black_box(&first).finish().expect("rows")))
    });
    group.finish();

    let mut group = c.benchmark_group("qr_accumulator");
    group.bench_function("push_70", |b| {
        b.iter(|| {
            let mut acc = QrAccumulator::for_features(&features, yt.ncols());
            acc.push(&features, black_box(xt), black_box(yt))
                .expect("valid rows");
            black_box(acc.finish().expect("rows"))
        })
    });
    group.finish();

    // x_0² (term 7) before x_0 (term 1): evaluated, not a product, so no moment is shared.
    let mut reordered = features.terms().to_vec();
    reordered.swap(1, 7);
    let unshared = Features::new(reordered, INPUTS).expect("the same 28 terms");
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    let mut group = c.benchmark_group("gram_sharing");
    for (name, library) in [("moments", &features), ("columns", &unshared)] {
        group.bench_function(BenchmarkId::new(name, "70"), |b| {
            b.iter(|| {
                serial.install(|| black_box(accumulated(library, black_box(xt), black_box(yt))))
            })
        });
    }
    group.finish();

    let (xl, yl) = synthetic(10_000_000);
    let mut group = c.benchmark_group("gram_parallel");
    group.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let label = if threads == 1 { "serial" } else { "parallel" };
        for (name, xs, ys) in [("70", xt, yt), ("10M", xl.view(), yl.view())] {
            group.bench_with_input(BenchmarkId::new(label, name), &name, |b, _| {
                b.iter(|| {
                    pool.install(|| black_box(accumulated(&features, black_box(xs), black_box(ys))))
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
