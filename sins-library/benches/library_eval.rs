//! Evaluation throughput of candidate libraries: Ψ(X) for 63 551 pose-like rows × 6 inputs
//! (the paper's data set size), reported as rows per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sins_core::{CustomRegistry, Features};
use sins_library::spec;

const ROWS: usize = 63_551;

fn bench(c: &mut Criterion) {
    let names: Vec<String> = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let centre = [1500.0, 0.0, 800.0, 0.0, 0.0, 0.0];
    let half = [500.0, 300.0, 450.0, 30.0, 30.0, 30.0];
    // Column-major, as the data sets are held.
    let x = Array2::from_shape_fn((ROWS, 6), |(_, c)| {
        centre[c] + half[c] * rng.random_range(-1.0..1.0)
    })
    .reversed_axes()
    .as_standard_layout()
    .reversed_axes()
    .to_owned();
    let mut group = c.benchmark_group("library_eval");
    group.throughput(Throughput::Elements(ROWS as u64));
    group.sample_size(20);
    for s in ["poly:2", "poly:3", "poly:2+trig:1", "poly:2*trig:1"] {
        let library = spec::parse(s, &names)
            .map_err(|e| e.to_string())
            .and_then(|c| c.build(&CustomRegistry::new()).map_err(|e| e.to_string()))
            .unwrap_or_else(|e| panic!("{e}"));
        let features =
            Features::from_library(library.as_ref(), 6).unwrap_or_else(|e| panic!("{e}"));
        group.bench_function(s, |b| b.iter(|| features.eval(x.view())));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
