//! The LASSO on the 63 551-row simulated data set at the paper's 70 % split, with the paper's
//! 28-term degree-2 library, 6 targets.
//!
//! - `stlsq_vs_lasso`: one fit of each solver (Gram pass included) on the raw inputs at
//!   α = 0.01, and a 50-point path of each (Gram pass, 50 solves, validation MAE of every point).
//! - `lasso_paper`: the paper's LASSO workload — the six inputs standardised (scikit-learn's
//!   `StandardScaler` fitted on the training rows), α = 0.00169 — as a whole fit (Gram pass
//!   included) and as the solve alone (normal equations built once, outside the loop), so the
//!   solver's share of `fit.seconds` is measured apart from the Gram pass; and the 50 solves of
//!   a default path (`solve_grid`, without the Gram pass and the validation).
//! - `lasso_cli`: the solve alone of `sins fit --solver lasso --alpha 0.00169 --normalize rms`
//!   (raw inputs, penalty on RMS-scaled columns), the workload whose active-set polish takes
//!   several sign-pattern steps per target.
//!
//! Run: `cargo bench --bench lasso -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Axis;
use sins_core::{Dataset, Features, LinearProblem, Solver, SparseModel, split};
use sins_library::Polynomial;
use sins_solvers::path::{Grid, PathFamily, holdout_path, lasso_family, solve_grid};
use sins_solvers::{LassoMethod, LassoParams, Normalization, StlsqParams};

const ROWS: usize = sins::experiment::PAPER_SAMPLES;

/// The LASSO's α of the paper's workload (on standardised inputs).
const PAPER_ALPHA: f64 = 0.00169;

fn lasso(alpha: f64, method: LassoMethod) -> sins_solvers::Lasso {
    LassoParams::new(alpha)
        .method(method)
        .check()
        .expect("valid α")
}

/// `data` with its inputs standardised by the mean and (population) standard deviation of the
/// rows `0..n_train`, as scikit-learn's `StandardScaler` fitted on the training rows.
fn standardised(data: &Dataset, n_train: usize) -> Dataset {
    let mut x = data.inputs().to_owned();
    let train = x.slice(ndarray::s![0..n_train, ..]);
    let mean = train.mean_axis(Axis(0)).expect("training rows");
    let sd = train.std_axis(Axis(0), 0.0);
    for (j, mut col) in x.axis_iter_mut(Axis(1)).enumerate() {
        col.mapv_inplace(|v| (v - mean[j]) / sd[j]);
    }
    Dataset::new(
        x,
        data.targets().to_owned(),
        data.input_names().to_vec(),
        data.target_names().to_vec(),
    )
    .expect("finite standardised inputs")
}

fn stlsq_vs_lasso(c: &mut Criterion) {
    let data = sins::experiment::paper_dataset(ROWS, 9283).expect("valid size");
    let n_train = split::n_train(0.7, ROWS).expect("valid fraction");
    let train = data.rows(0..n_train).expect("valid rows");
    let library = Polynomial::default();
    let stlsq = StlsqParams::default();
    let mut g = c.benchmark_group("stlsq_vs_lasso");
    g.bench_function("fit/stlsq", |b| {
        let s = stlsq.clone().check().expect("valid");
        b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
    });
    g.bench_function("fit/lasso_clarabel", |b| {
        let s = lasso(0.01, LassoMethod::Clarabel);
        b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
    });
    g.bench_function("fit/lasso_cd", |b| {
        let s = lasso(0.01, LassoMethod::CoordinateDescent);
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
        let f = PathFamily::Lasso(LassoParams::default().method(LassoMethod::Clarabel));
        b.iter(|| holdout_path(black_box(&data), &library, &f, &grid, 0.7).expect("path"))
    });
    g.finish();
}

fn lasso_paper(c: &mut Criterion) {
    let raw = sins::experiment::paper_dataset(ROWS, 9283).expect("valid size");
    let n_train = split::n_train(0.7, ROWS).expect("valid fraction");
    let train = standardised(&raw, n_train)
        .rows(0..n_train)
        .expect("valid rows");
    let library = Polynomial::default();
    let features = Features::from_library(&library, train.n_inputs()).expect("library");
    let problem =
        LinearProblem::new(&features, train.inputs(), train.targets()).expect("normal equations");
    let mut g = c.benchmark_group("lasso_paper");
    for (name, method) in [
        ("cd", LassoMethod::CoordinateDescent),
        ("clarabel", LassoMethod::Clarabel),
    ] {
        let s = lasso(PAPER_ALPHA, method);
        g.bench_function(format!("fit/{name}"), |b| {
            b.iter(|| SparseModel::fit(black_box(&train), &library, &s).expect("fit"))
        });
        g.bench_function(format!("solve/{name}"), |b| {
            b.iter(|| s.solve(black_box(&problem)).expect("solve"))
        });
        let family = PathFamily::Lasso(LassoParams::default().method(method));
        let grid = Grid::LogSpaced { n_points: 50 }
            .values(&problem, &family)
            .expect("default grid");
        g.bench_function(format!("path50_solve/{name}"), |b| {
            b.iter(|| solve_grid(black_box(&problem), &family, &grid).expect("path"))
        });
    }
    g.finish();
}

fn lasso_cli(c: &mut Criterion) {
    let raw = sins::experiment::paper_dataset(ROWS, 9283).expect("valid size");
    let n_train = split::n_train(0.7, ROWS).expect("valid fraction");
    let train = raw.rows(0..n_train).expect("valid rows");
    let library = Polynomial::default();
    let features = Features::from_library(&library, train.n_inputs()).expect("library");
    let problem =
        LinearProblem::new(&features, train.inputs(), train.targets()).expect("normal equations");
    let s = LassoParams::new(PAPER_ALPHA)
        .normalization(Normalization::Rms)
        .check()
        .expect("valid α");
    let mut g = c.benchmark_group("lasso_cli");
    g.bench_function("solve/cd_rms", |b| {
        b.iter(|| s.solve(black_box(&problem)).expect("solve"))
    });
    g.finish();
}

criterion_group!(lasso_benches, stlsq_vs_lasso, lasso_paper, lasso_cli);
criterion_main!(lasso_benches);
