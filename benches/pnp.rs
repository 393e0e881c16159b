//! PnP with 40 points at 1–3 m and 0.5 px corner noise: closed-form initialisation plus
//! Levenberg–Marquardt refinement, per solve (issue 4 target: < 15 µs on one core).
//!
//! The points are the corners of the 10 markers of the paper's target that face a camera looking
//! at it obliquely (the +z face's 8 markers, on two planes, and 2 of a side face). Cases are
//! seeded, so every run solves the same 64 problems in turn.
//!
//! `pnp_4pts_off_a_plane` and `pnp_5pts_off_a_plane` time the sets too small for the DLT, which
//! start from P3P over every triple.
//!
//! `pnp_20pts_near_head_on` times the views that need more than one start: near head-on to the
//! top face at 2–3 m through an 800 px lens, where only the 4 planar markers and one 60° facet
//! are resolved (20 points, σ3/σ2 ≈ 0.15, 0.5 px noise).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pose_vision::detectability::{DetectionRule, seen_markers};
use pose_vision::pnp::{ReprojectionProblem, initial_pose};
use pose_vision::visibility::camera_looking_at_centre;
use pose_vision::{Camera, PnpParams, Pose, Target};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sins_solvers::lm::LeastSquaresProblem;

/// The object points and `count` seeded noisy images of them. (A closure, not a function, so
/// that nalgebra's point types need not be named: the root package does not depend on nalgebra.)
fn bench(c: &mut Criterion) {
    // The markers in order of how squarely they face the view direction (in the target frame:
    // mostly along +z, tilted towards +x and +y).
    let facing_markers = || {
        let target = Target::paper();
        let view = [0.45, 0.2, 1.0];
        let facing = |n: &[f64]| -(n[0] * view[0] + n[1] * view[1] + n[2] * view[2]);
        let mut markers: Vec<_> = target.markers().to_vec();
        markers.sort_by(|a, b| facing(a.normal.as_slice()).total_cmp(&facing(b.normal.as_slice())));
        markers
    };
    let make_images = |camera: &Camera, object: &[_], count: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        let noise = Normal::new(0.0, 0.5).unwrap();
        (0..count)
            .map(|_| {
                let z = rng.random_range(1000.0..3000.0);
                // Roll 180° turns the target's +z towards the camera; small extra rotations.
                let pose = Pose::from_rpy_deg(
                    180.0 + 20.0 + rng.random_range(-10.0..10.0),
                    -25.0 + rng.random_range(-10.0..10.0),
                    rng.random_range(-30.0..30.0),
                    &[
                        rng.random_range(-0.03..0.03) * z,
                        rng.random_range(-0.02..0.02) * z,
                        z,
                    ]
                    .into(),
                );
                object
                    .iter()
                    .map(|p| {
                        let mut uv = camera.project(&pose, p).unwrap();
                        uv.x += noise.sample(&mut rng);
                        uv.y += noise.sample(&mut rng);
                        uv
                    })
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let make_cases = |camera: &Camera, count: usize| {
        let object: Vec<_> = facing_markers()
            .iter()
            .take(10)
            .flat_map(|m| m.corners)
            .collect();
        let images = make_images(camera, &object, count);
        (object, images)
    };
    let distorted = Camera::new(
        1500.0,
        1500.0,
        319.5,
        239.5,
        640,
        480,
        [-0.1, 0.05, 0.0005, -0.0005, 0.0],
    )
    .unwrap();
    let solver = PnpParams::default().check().unwrap();
    // (bench name, camera, object points, images, whether to time the parts too).
    let mut cases = Vec::new();
    for (name, camera) in [
        ("telephoto", Camera::telephoto_640x480()),
        ("distorted", distorted),
    ] {
        let (object, images) = make_cases(&camera, 64);
        cases.push((format!("pnp_40pts_{name}"), camera, object, images, true));
    }
    // Four and five points off a plane (three corners of the most squarely facing marker, and
    // one or two of the first marker on another plane): too few for the DLT, so P3P starts.
    let markers = facing_markers();
    let other = markers
        .iter()
        .find(|m| m.normal.dot(&markers[0].normal) < 0.9)
        .expect("a marker on another plane");
    for n in [4, 5] {
        let camera = Camera::telephoto_640x480();
        let mut object = markers[0].corners[..3].to_vec();
        object.extend_from_slice(&other.corners[..n - 3]);
        let images = make_images(&camera, &object, 64);
        cases.push((
            format!("pnp_{n}pts_off_a_plane"),
            camera,
            object,
            images,
            false,
        ));
    }
    for (name, camera, object, images, parts) in &cases {
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                let image = &images[i % images.len()];
                i += 1;
                black_box(solver.solve(camera, black_box(object), black_box(image)))
            })
        });
        if !parts {
            continue;
        }
        let mut i = 0;
        c.bench_function(&format!("{name}_init_only"), |b| {
            b.iter(|| {
                let image = &images[i % images.len()];
                i += 1;
                black_box(initial_pose(camera, black_box(object), black_box(image)))
            })
        });
        // One evaluation of the reprojection normal equations (JᵀJ, Jᵀr over 40 points): the
        // unit of work of each Levenberg–Marquardt iteration.
        let start = initial_pose(camera, object, &images[0]).unwrap().params();
        let problem = ReprojectionProblem::new(camera, object, &images[0]).unwrap();
        c.bench_function(&format!("{name}_one_evaluation"), |b| {
            b.iter(|| black_box(problem.normal_equations(black_box(&start))))
        });
    }
}

/// Near head-on views of the top face showing exactly 5 markers (see the module docs).
fn bench_near_head_on(c: &mut Criterion) {
    let camera = Camera::ideal(800.0, 640, 480).unwrap();
    let target = Target::paper();
    let visible = DetectionRule {
        min_cell_px: 1.0,
        max_view_angle_deg: 75.0,
        ..DetectionRule::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2025);
    let noise = Normal::new(0.0, 0.5).unwrap();
    let mut cases = Vec::new();
    while cases.len() < 64 {
        let pose = camera_looking_at_centre(
            rng.random_range(0.0..5.0_f64).to_radians(),
            rng.random_range(0.0..std::f64::consts::TAU),
            rng.random_range(2000.0..3000.0),
        );
        let object: Vec<_> = seen_markers(&target, &camera, &pose, &visible)
            .iter()
            .flat_map(|m| target.markers()[m.index].corners)
            .collect();
        if object.len() != 20 {
            continue;
        }
        let image: Vec<_> = object
            .iter()
            .map(|p| {
                let mut uv = camera.project(&pose, p).unwrap();
                uv.x += noise.sample(&mut rng);
                uv.y += noise.sample(&mut rng);
                uv
            })
            .collect();
        cases.push((object, image));
    }
    let solver = PnpParams::default().check().unwrap();
    let mut i = 0;
    c.bench_function("pnp_20pts_near_head_on", |b| {
        b.iter(|| {
            let (object, image) = &cases[i % cases.len()];
            i += 1;
            black_box(solver.solve(&camera, black_box(object), black_box(image)))
        })
    });
}

criterion_group!(benches, bench, bench_near_head_on);
criterion_main!(benches);
