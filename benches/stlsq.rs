//! STLSQ on the paper's problem size: 63 551 rows × 6 inputs of the simulated experiment, the
//! 28-term degree-2 library, λ = 0.001, 10 passes, time-series splits at 30/50/70 %.
//!
//! Groups:
//! - `stlsq_fit/{30,50,70}`: library evaluation + normal equations + solve, i.e.
//!   `Features::from_library`, `LinearProblem::new` and `Stlsq::solve` on the training rows;
//! - `stlsq_parts_70/normal_equations`: the blocked Gram pass alone at the 70 % split;
//! - `stlsq_parts_70/solve`: the solve alone on those normal equations;
//! - `stlsq_fallback/{3,4}`: the whole fit with the degree-3 and degree-4 libraries (84 and 210
//!   terms) at the 70 % split with roll shifted by 170°, where the Gram matrix is too
//!   ill-conditioned for Cholesky and the QR fallback (the TSQR factor of `[Ψ | Y]`, then small
//!   pivoted QRs per support) solves every full-support step.
//!
//! Target (issue 2): the 70 % split (44 485 rows × 28 terms × 6 targets) under 3 ms on one core.
//!
//! Run: `cargo bench --bench stlsq -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ndarray::{Array2, s};
use sins_core::{Features, LinearProblem, Solver};
use sins_library::Polynomial;
use sins_solvers::Stlsq;

const ROWS: usize = sins::experiment::PAPER_SAMPLES;
const INPUTS: usize = 6;

/// The seeded stand-in for the paper's data set (camera estimates X, tracker truth Y), stored
/// column-major as faer reads it.
fn simulated_data() -> (Array2<f64>, Array2<f64>) {
    let data = sins::experiment::paper_dataset(ROWS, 2024).expect("valid size");
    (data.inputs().to_owned(), data.targets().to_owned())
}

fn bench(c: &mut Criterion) {
    let (x, y) = simulated_data();
    assert!(x.t().is_standard_layout(), "column-major inputs");
    let library = Polynomial {
        degree: 2,
        include_bias: true,
        interaction_only: false,
    };
    let solver = Stlsq::new(0.001).expect("valid threshold");

    // Report what the benchmarked fit does, so a fallback or non-convergence cannot hide.
    {
        let n_train = (0.7 * ROWS as f64).floor() as usize;
        let features = Features::from_library(&library, INPUTS).expect("28 terms");
        let (xt, yt) = (x.slice(s![..n_train, ..]), y.slice(s![..n_train, ..]));
        let problem = LinearProblem::new(&features, xt, yt).expect("valid problem");
        let sol = solver.solve(&problem).expect("solvable");
        eprintln!(
            "70 % split: {n_train} rows × {} terms; nonzeros {:?}, iterations {:?}, diagnostics {:?}",
            features.n_terms(),
            sol.nonzeros(),
            sol.iterations,
            sol.diagnostics
        );
    }

    let mut group = c.benchmark_group("stlsq_fit");
    for percent in [30usize, 50, 70] {
        let n_train = (percent as f64 / 100.0 * ROWS as f64).floor() as usize;
        let (xt, yt) = (x.slice(s![..n_train, ..]), y.slice(s![..n_train, ..]));
        group.bench_with_input(BenchmarkId::from_parameter(percent), &n_train, |b, _| {
            b.iter(|| {
                let features = Features::from_library(&library, INPUTS).expect("28 terms");
                let problem =
                    LinearProblem::new(&features, black_box(xt), black_box(yt)).expect("valid");
                black_box(solver.solve(&problem).expect("solvable"))
            })
        });
    }
    group.finish();

    let n_train = (0.7 * ROWS as f64).floor() as usize;
    let (xt, yt) = (x.slice(s![..n_train, ..]), y.slice(s![..n_train, ..]));
    let features = Features::from_library(&library, INPUTS).expect("28 terms");
    let mut group = c.benchmark_group("stlsq_parts_70");
    group.bench_function("normal_equations", |b| {
        b.iter(|| {
            black_box(LinearProblem::new(&features, black_box(xt), black_box(yt)).expect("valid"))
        })
    });
    let problem = LinearProblem::new(&features, xt, yt).expect("valid problem");
    group.bench_function("solve", |b| {
        b.iter(|| black_box(solver.solve(black_box(&problem)).expect("solvable")))
    });
    group.finish();

    // Roll near 170° (camera and tracker alike): the offset makes 1, roll, roll², … nearly
    // collinear.
    let (mut xs, mut ys) = (xt.to_owned(), yt.to_owned());
    xs.column_mut(3).mapv_inplace(|v| v + 170.0);
    ys.column_mut(3).mapv_inplace(|v| v + 170.0);
    let mut group = c.benchmark_group("stlsq_fallback");
    group.sample_size(10);
    for degree in [3u32, 4] {
        let library = Polynomial {
            degree,
            include_bias: true,
            interaction_only: false,
        };
        let features = Features::from_library(&library, INPUTS).expect("valid degree");
        let problem = LinearProblem::new(&features, xs.view(), ys.view()).expect("valid problem");
        let sol = solver.solve(&problem).expect("solvable");
        eprintln!(
            "degree {degree}, roll + 170°: {} terms; nonzeros {:?}, diagnostics {:?}",
            features.n_terms(),
            sol.nonzeros(),
            sol.diagnostics
        );
        group.bench_with_input(BenchmarkId::from_parameter(degree), &degree, |b, _| {
            b.iter(|| {
                let problem =
                    LinearProblem::new(&features, black_box(xs.view()), ys.view()).expect("valid");
                black_box(solver.solve(&problem).expect("solvable"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
