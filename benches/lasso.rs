//! "STLSQ vs LASSO": one fit of each solver (all 6 targets, Gram pass included) and a 50-point
//! path of each (Gram pass, 50 solves, validation MAE of every point) on the 63 551-row
//! simulated data set at the paper's 70 % split, with the paper's 28-term degree-2 library.
//!
//! Run: `cargo bench --bench lasso -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sins_core::{SparseModel, split};
use sins_library::Polynomial;
use sins_solvers::path::{Grid, PathFamily, holdout_path, lasso_family};
use sins_solvers::{LassoMethod, LassoParams, StlsqParams};

const ROWS: usize = sins::experiment::PAPER_SAMPLES;

fn benches(c: &mut Criterion) {
    let data = sins::experiment::paper_dataset(ROWS, 9283).expect("valid size");
    let n_train = split::n_train(0.7, ROWS).expect("valid fraction");
    let train = data.rows(0..n_train).expect("valid rows");
    let library = Polynomial::default();
    let stlsq = StlsqParams::default();
    let alpha = 0.01;
    let lasso = |method| {
        LassoParams::new(alpha)
            .method(method)
            .check()
            .expect("valid α")
    };
    let mut g = c.benchmark_group("stlsq_vs_lasso");
    g.bench_function("fit/stlsq", |b| {
        let s = stlsq.clone().check().expect("valid");
        b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
    });
    g.bench_function("fit/lasso_clarabel", |b| {
        let s = lasso(LassoMethod::Clarabel);
        b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
    });
    g.bench_function("fit/lasso_cd", |b| {
        let s = lasso(LassoMethod::CoordinateDescent);
        b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
    });
    let grid = Grid::LogSpaced { n_points: 50 };
    g.bench_function("path50/stlsq", |b| {
        let f = PathFamily::Stlsq(stlsq.clone());
        b.iter(|| holdout_path(black_box(&data), &library, &f, &grid, 0.7).expect("path"))
    });
    g.bench_function("path50/lasso_cd", |b| {
        let f = lasso_family(LassoParams::default());
        b.iter(|| holdout_path(black_box(&data), &library, &f, &grid, 0.7).expect("path"))
    });
    g.bench_function("path50/lasso_clarabel", |b| {
        let f = PathFamily::Lasso(LassoParams::default());
        b.iter(|| holdout_path(black_box(&data), &library, &f, &grid, 0.7).expect("path"))
    });
    g.finish();
}

criterion_group!(lasso_benches, benches);
criterion_main!(lasso_benches);
