//! Detection time on one 640 × 480 frame of the paper's target, one core: the default
//! (OpenCV's) detector, unrefined, and the decimated mode (`decimation: 2`).
//!
//! The frame is rendered once (f = 800 px, mild barrel distortion, the target about 1 m away
//! facing the camera); only `Detector::detect` is timed, with its buffers warm as in a video.
//!
//! Before criterion's figures the bench prints the minimum and median of 2000 calls, each timed
//! on its own: on a shared machine the calls another process preempts then do not blur the
//! others, as they do criterion's batches.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use pose_vision::aruco::DICT_4X4_100;
use pose_vision::detect::{Detector, DetectorParams};
use pose_vision::render::{RenderParams, render};
use pose_vision::{Camera, GrayImage, Pose, Target};

/// Calls timed one by one.
const CALLS: usize = 2000;

fn bench(c: &mut Criterion) {
    let camera = Camera::bench_640x480();
    let pose = Pose::from_rpy_deg(170.0, 12.0, 20.0, &Vector3::new(30.0, -20.0, 900.0));
    let frame = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera,
        &pose,
        &RenderParams::default(),
    )
    .unwrap();
    let mut detector = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let found = detector.detect(&frame.image).len();
    assert!((6..=16).contains(&found), "{found} markers");
    print_calls(
        &format!("detect/640x480_{found}_markers"),
        &mut detector,
        &frame.image,
    );
    c.bench_function(&format!("detect/640x480_{found}_markers"), |b| {
        b.iter(|| detector.detect(black_box(&frame.image)))
    });
    let unrefined = DetectorParams {
        refine_corners: false,
        ..DetectorParams::default()
    };
    let mut detector = Detector::new(&DICT_4X4_100, unrefined).unwrap();
    c.bench_function("detect/640x480_unrefined", |b| {
        b.iter(|| detector.detect(black_box(&frame.image)))
    });
    // The decimated mode: thresholds and contours on the 320 × 240 shrunk image, and a second
    // look at full resolution around the small candidates it could not read.
    let decimated = DetectorParams {
        decimation: 2,
        ..DetectorParams::default()
    };
    let mut detector = Detector::new(&DICT_4X4_100, decimated).unwrap();
    let found = detector.detect(&frame.image).len();
    let name = format!("detect/640x480_{found}_markers_decimated_2");
    print_calls(&name, &mut detector, &frame.image);
    c.bench_function(&name, |b| {
        b.iter(|| detector.detect(black_box(&frame.image)))
    });
}

/// Prints the minimum and median of [`CALLS`] calls of `detector` on `image`, each timed on
/// its own.
fn print_calls(name: &str, detector: &mut Detector, image: &GrayImage) {
    let mut ms: Vec<f64> = (0..CALLS)
        .map(|_| {
            let start = Instant::now();
            black_box(detector.detect(black_box(image)));
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "{name}, {CALLS} calls timed one by one: min {:.3} ms, median {:.3} ms",
        ms[0],
        ms[CALLS / 2]
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
