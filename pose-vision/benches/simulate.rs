//! Where a simulated frame's time goes, and the whole paper run.
//!
//! `cargo bench -p pose-vision --bench simulate`. The stages are timed on 512 frames spread over
//! the paper run: the tracker's measurement (trajectory sample, frame change, noise), the
//! camera's view (trajectory sample, the detector's gates on 40 markers, projection, corner
//! noise) and the estimate (PnP), then all 63 551 frames on rayon's pool.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pose_vision::experiment::{Scenario, Simulator};

const FRAMES: usize = 512;

fn stages(c: &mut Criterion) {
    let sim = Simulator::new(&Scenario::paper(), 1).expect("paper scenario");
    let step = sim.len() / FRAMES;
    let indices: Vec<usize> = (0..FRAMES).map(|k| k * step).collect();
    let views: Vec<_> = indices
        .iter()
        .map(|&i| sim.view(i).expect("view"))
        .collect();
    let mut group = c.benchmark_group("frame stages (512 frames)");
    group.bench_function("tracker measurement", |b| {
        b.iter(|| {
            for &i in &indices {
                black_box(sim.tracker_measurement(i).expect("tracker"));
            }
        })
    });
    group.bench_function("view: visibility, projection, corner noise", |b| {
        b.iter(|| {
            for &i in &indices {
                black_box(sim.view(i).expect("view"));
            }
        })
    });
    group.bench_function("estimate: PnP", |b| {
        b.iter(|| {
            for (view, &i) in views.iter().zip(&indices) {
                let _ = black_box(sim.estimate(view, i));
            }
        })
    });
    group.bench_function("whole frame", |b| {
        b.iter(|| {
            for &i in &indices {
                black_box(sim.frame(i).expect("frame"));
            }
        })
    });
    group.finish();
}

fn paper_run(c: &mut Criterion) {
    let sim = Simulator::new(&Scenario::paper(), 1).expect("paper scenario");
    let mut group = c.benchmark_group("paper run");
    group.sample_size(10);
    group.bench_function("63 551 frames, rayon", |b| {
        b.iter(|| black_box(sim.simulate().expect("simulate")))
    });
    group.finish();
}

criterion_group!(benches, stages, paper_run);
criterion_main!(benches);
