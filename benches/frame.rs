//! The whole per-frame path of a rig, one core: detection on a 640 × 480 frame of the paper's
//! target, PnP against the target's corners, and the SINS correction of the pose by the
//! paper's 28 × 6 model — the paper's 2.16 ms (463 frames/s) measured end to end.
//!
//! The frame is rendered once (the detection bench's view: f = 800 px, mild barrel distortion,
//! about 1 m away) and the model is fitted once on simulated paper data; only the frame's work
//! is timed:
//! - `frame/detect_pnp_sins`: `FrameSolver::solve` (detection, matching, PnP) and
//!   `SparseModel::predict` on the pose vector;
//! - `frame/detect_pnp_sins_decimated_2`: the same with the decimated detector
//!   (`DetectorParams::decimation` 2);
//! - `frame/pnp_sins`: the same without detection (the detected corners given), which shows
//!   what detection costs.
//!
//! Before criterion's figures of each, the bench prints the minimum and median of 2000 frames
//! each timed on its own.
//!
//! Run: `cargo bench --bench frame`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use ndarray::Array2;
use pose_vision::frame::FrameSolver;
use pose_vision::render::{RenderParams, render};
use pose_vision::{
    Camera, DICT_4X4_100, Detector, DetectorParams, PnpParams, PnpSolver, Pose, Target,
};
use sins_core::SparseModel;
use sins_library::Polynomial;
use sins_solvers::StlsqParams;

/// The pose vector `[tx, ty, tz, roll, pitch, yaw]` the model corrects.
fn pose_vector(pose: &Pose) -> Array2<f64> {
    let t = pose.translation;
    let [r, p, y] = pose.rpy_deg().expect("no gimbal lock");
    Array2::from_shape_vec((1, 6), vec![t.x, t.y, t.z, r, p, y]).expect("1 × 6")
}

fn bench(c: &mut Criterion) {
    let camera = Camera::bench_640x480();
    let truth = Pose::from_rpy_deg(170.0, 12.0, 20.0, &Vector3::new(30.0, -20.0, 900.0));
    let image = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera,
        &truth,
        &RenderParams::default(),
    )
    .expect("rendered")
    .image;
    let data = sins::experiment::paper_dataset(4000, 1).expect("simulated data");
    let model = SparseModel::fit(
        &data,
        &Polynomial::new(2).expect("degree 2"),
        &StlsqParams::new(0.001).check().expect("valid"),
    )
    .expect("fits");
    assert_eq!(model.terms().len(), 28);
    let solver = || -> PnpSolver { PnpParams::default().check().expect("valid") };
    let detector = Detector::new(&DICT_4X4_100, DetectorParams::default()).expect("valid");
    let mut frames =
        FrameSolver::new(detector, Target::paper(), camera, solver(), 1).expect("a pipeline");
    let first = frames.solve(&image).expect("the camera's size");
    let markers = first.correspondences.markers.len();
    assert!(markers >= 6, "{markers} markers");
    assert!(first.pose.is_ok());
    let whole_frame = |frames: &mut FrameSolver| {
        let result = frames.solve(black_box(&image)).expect("solved");
        let pose = result.pose.expect("a pose").pose;
        model.predict(pose_vector(&pose).view()).expect("corrected")
    };
    let name = format!("frame/detect_pnp_sins/{markers}_markers");
    print_calls(&name, || whole_frame(&mut frames));
    c.bench_function(&name, |b| b.iter(|| whole_frame(&mut frames)));
    // The same with the decimated detector (thresholds and contours on the shrunk image, a
    // second look at full resolution around small candidates it could not read).
    let decimated = DetectorParams {
        decimation: 2,
        ..DetectorParams::default()
    };
    let detector = Detector::new(&DICT_4X4_100, decimated).expect("valid");
    let mut fast =
        FrameSolver::new(detector, Target::paper(), camera, solver(), 1).expect("a pipeline");
    let fast_markers = fast
        .solve(&image)
        .expect("solved")
        .correspondences
        .markers
        .len();
    assert!(fast_markers >= 6, "{fast_markers} markers");
    let name = format!("frame/detect_pnp_sins_decimated_2/{fast_markers}_markers");
    print_calls(&name, || whole_frame(&mut fast));
    c.bench_function(&name, |b| b.iter(|| whole_frame(&mut fast)));
    let pnp = solver();
    let pairs = first.correspondences;
    c.bench_function(&format!("frame/pnp_sins/{markers}_markers"), |b| {
        b.iter(|| {
            let pose = pnp
                .solve(&camera, black_box(&pairs.object), black_box(&pairs.image))
                .expect("a pose")
                .pose;
            model.predict(pose_vector(&pose).view()).expect("corrected")
        })
    });
}

/// Prints the minimum and median of 2000 calls of `frame`, each timed on its own: on a shared
/// machine the calls another process preempts then do not blur the others.
fn print_calls<T>(name: &str, mut frame: impl FnMut() -> T) {
    let mut ms: Vec<f64> = (0..2000)
        .map(|_| {
            let start = std::time::Instant::now();
            black_box(frame());
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let (min, median) = (ms[0], ms[ms.len() / 2]);
    println!("{name}, 2000 calls timed one by one: min {min:.3} ms, median {median:.3} ms");
}

criterion_group!(benches, bench);
criterion_main!(benches);
