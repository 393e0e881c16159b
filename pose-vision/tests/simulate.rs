//! The simulated experiment against independent references: the ideal scenario is exact, each
//! error source alone has its first-order effect, frames are deterministic at any thread count.

use nalgebra::Vector3;
use pose_vision::experiment::errors::{ErrorSources, Registration};
use pose_vision::experiment::field_of_view::PAPER_FOCAL_PX;
use pose_vision::experiment::{
    Frame, Missing, Scenario, Simulation, Simulator, paper_camera, simulate, widest_focal_length,
};

/// Frames spread over the whole run (every trajectory, moves and stops).
const FEW: usize = 400;

fn with_errors(edit: impl FnOnce(&mut ErrorSources)) -> Scenario {
    let mut s = Scenario::ideal();
    edit(&mut s.errors);
    s
}

fn sim(scenario: &Scenario, samples: usize) -> Simulator {
    let mut scenario = scenario.clone();
    scenario.trajectory.samples = samples;
    Simulator::new(&scenario, 11).unwrap()
}

/// `x − y` of a frame's position (mm).
fn position_error(f: &Frame) -> Vector3<f64> {
    let x = f.estimate.expect("frame has an estimate");
    Vector3::new(x[0] - f.truth[0], x[1] - f.truth[1], x[2] - f.truth[2])
}

fn estimated(s: &Simulation) -> Vec<&Frame> {
    s.frames.iter().filter(|f| f.estimate.is_some()).collect()
}

#[test]
fn ideal_scenario_estimates_equal_the_truth() {
    let s = simulate(&Scenario::ideal(), FEW, 3).unwrap();
    assert_eq!(s.frames.len(), FEW);
    let rows = estimated(&s);
    assert!(rows.len() >= FEW * 9 / 10, "{:?}", s.missing_counts());
    for f in rows {
        let (x, y) = (f.estimate.unwrap(), f.truth);
        for k in 0..6 {
            assert!(
                (x[k] - y[k]).abs() < 1e-6,
                "frame {}: {x:?} vs {y:?}",
                f.index
            );
        }
        assert!(f.rmse_px.unwrap() < 1e-6);
    }
}

#[test]
fn focal_length_error_gives_a_depth_error_of_z_delta() {
    // The image is (1 + δ) larger than the nominal camera expects: the markers seen look
    // (1 + δ) nearer, a depth error of −Z·δ/(1 + δ) at their mean depth Z, and the target's
    // centre, rigidly behind them, moves with them.
    let delta = 0.01;
    let scenario = with_errors(|e| e.calibration.focal_scale = [delta, delta]);
    let sim = sim(&scenario, FEW);
    let mut ratios = Vec::new();
    for i in 0..sim.len() {
        let view = sim.view(i).unwrap();
        let Ok(estimate) = sim.estimate(&view, i) else {
            continue;
        };
        let pose = view.target_in_camera;
        let corners: Vec<_> = view
            .markers
            .iter()
            .flat_map(|m| sim.target().markers()[m.index].corners)
            .collect();
        let z = corners
            .iter()
            .map(|c| pose.transform_point(c).z)
            .sum::<f64>()
            / corners.len() as f64;
        let expected = -z * delta / (1.0 + delta);
        ratios.push((estimate.pnp.pose.translation.z - pose.translation.z) / expected);
    }
    assert!(ratios.len() > FEW * 9 / 10);
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!((0.95..1.05).contains(&mean), "mean ratio {mean}");
    assert!(ratios.iter().all(|r| (0.8..1.2).contains(r)), "{ratios:?}");
}

#[test]
fn target_scale_gives_a_depth_error_of_z_s_exactly() {
    // A target s larger than its CAD model looks like the CAD model at t/(1 + s): the estimate
    // is off by −t·s/(1 + s), at the target's depth −Z·s/(1 + s).
    let scale = 0.004;
    let scenario = with_errors(|e| e.placement.scale = scale);
    let sim = sim(&scenario, FEW);
    for i in (0..sim.len()).step_by(7) {
        let frame = sim.frame(i).unwrap();
        let Some(_) = frame.estimate else { continue };
        let t = sim.view(i).unwrap().target_in_camera.translation;
        let expected = -t.z * scale / (1.0 + scale);
        let got = position_error(&frame).z;
        assert!(
            (got - expected).abs() < 1e-6 * t.z,
            "frame {i}: {got} vs {expected}"
        );
    }
}

#[test]
fn camera_registration_rotation_gives_theta_times_range() {
    // The true camera is turned by θ about its y axis: the estimate is the truth turned back,
    // off by 2·sin(θ/2)·|ŷ × p| ≈ θ·range for a probe at p, mostly along the optical axis.
    let theta_deg = 0.3;
    let scenario = with_errors(|e| {
        e.camera_registration = Registration {
            rotation_deg: [0.0, theta_deg, 0.0],
            translation_mm: [0.0; 3],
        }
    });
    let s = simulate(&scenario, FEW, 5).unwrap();
    let theta = f64::to_radians(theta_deg);
    for f in estimated(&s) {
        let p = Vector3::new(f.truth[0], f.truth[1], f.truth[2]);
        let exact = 2.0 * (theta / 2.0).sin() * Vector3::y().cross(&p).norm();
        let got = position_error(f).norm();
        assert!((got - exact).abs() < 1e-6 * exact, "{got} vs {exact}");
        assert!(
            (got / (theta * p.norm()) - 1.0).abs() < 0.2,
            "{got} vs θ·range"
        );
        // The orientation is off by θ too.
        let angle = (f.estimate.unwrap()[3..].iter())
            .zip(&f.truth[3..])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((angle - theta_deg).abs() < 0.1 * theta_deg, "{angle}");
    }
}

#[test]
fn time_offset_gives_speed_times_offset_while_moving_and_nothing_at_stops() {
    let dt = 0.1;
    let scenario = with_errors(|e| e.time_offset_s = dt);
    let sim = sim(&scenario, 2000);
    let rig = *sim.true_rig();
    let (mut moving, mut stopped) = (0, 0);
    for i in 0..sim.len() {
        let frame = sim.frame(i).unwrap();
        let Some(_) = frame.estimate else { continue };
        let now = sim.run().sample_at(frame.t).unwrap();
        let later = sim.run().sample_at(frame.t + dt).unwrap();
        let error = position_error(&frame);
        if now.stop.is_some() && later.stop == now.stop {
            assert!(error.norm() < 1e-6, "frame {i} at a stop: {error}");
            stopped += 1;
            continue;
        }
        // The probe's velocity midway: the flange's plus ω × the lever from the flange to the
        // probe, in the tracker's frame.
        let mid = sim.run().sample_at(frame.t + dt / 2.0).unwrap();
        let flange = mid.pose();
        let probe = (flange * rig.target_in_flange * rig.probe_in_target).translation;
        let lever = probe - flange.translation;
        let velocity = mid.velocity_mm_s + mid.angular_velocity_rad_s.cross(&lever);
        let predicted = rig.tracker_in_base.rotation.inverse() * velocity * dt;
        if predicted.norm() > 0.2 {
            assert!(
                (error - predicted).norm() < 0.005 * predicted.norm(),
                "frame {i}: {error} vs {predicted}"
            );
            moving += 1;
        }
    }
    assert!(
        moving > 1000 && stopped > 50,
        "{moving} moving, {stopped} stopped"
    );
}

#[test]
fn same_seed_is_bit_identical_at_one_and_two_threads_and_seeds_differ() {
    let scenario = Scenario::paper();
    let on = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate(&scenario, 300, seed).unwrap())
    };
    let one = on(1, 42);
    let two = on(2, 42);
    assert_eq!(one, two);
    let bits = |s: &Simulation| -> Vec<u64> {
        s.frames
            .iter()
            .flat_map(|f| f.estimate.unwrap_or([0.0; 6]).into_iter().chain(f.truth))
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    let other = on(2, 43);
    assert_ne!(bits(&one), bits(&other));
    // The run and the detection do not depend on the seed, only the noises and the rig draws.
    assert!(
        one.frames
            .iter()
            .zip(&other.frames)
            .all(|(a, b)| a.t == b.t)
    );
}

#[test]
fn visible_markers_fall_with_distance() {
    let s = simulate(&Scenario::paper(), 3000, 1).unwrap();
    let mut by_depth: Vec<(f64, usize)> = s
        .frames
        .iter()
        .map(|f| (f.truth[2], f.visible_markers))
        .collect();
    by_depth.sort_by(|a, b| a.0.total_cmp(&b.0));
    let third = by_depth.len() / 3;
    let mean =
        |part: &[(f64, usize)]| part.iter().map(|p| p.1 as f64).sum::<f64>() / part.len() as f64;
    let (near, far) = (mean(&by_depth[..third]), mean(&by_depth[2 * third..]));
    assert!(near > far + 1.0, "near {near}, far {far}");
}

#[test]
fn frames_without_a_pose_are_recorded_with_their_reason() {
    let mut scenario = Scenario::paper();
    scenario.pnp.min_markers = 25;
    let s = simulate(&scenario, 200, 1).unwrap();
    assert_eq!(s.frames.len(), 200);
    let counts = s.missing_counts();
    let too_few = counts.get("too few markers").copied().unwrap_or(0);
    assert!(too_few > 150, "{counts:?}");
    for f in &s.frames {
        match &f.missing {
            Some(Missing::TooFewMarkers { seen, needed }) => {
                assert_eq!((*seen, *needed), (f.visible_markers, 25));
                assert!(f.estimate.is_none());
            }
            Some(other) => assert!(f.estimate.is_none(), "{other}"),
            None => assert!(f.visible_markers >= 25 && f.estimate.is_some()),
        }
        assert!(f.truth.iter().all(|v| v.is_finite()));
    }
    assert_eq!(s.xy().0.len(), 200 - counts.values().sum::<usize>());
}

#[test]
fn progress_is_reported_after_each_chunk_up_to_the_total() {
    let mut scenario = Scenario::paper();
    scenario.trajectory.samples = 9000;
    let sim = Simulator::new(&scenario, 2).unwrap();
    let mut calls = Vec::new();
    let s = sim
        .simulate_with_progress(|done, total| calls.push((done, total)))
        .unwrap();
    assert_eq!(calls.last(), Some(&(9000, 9000)));
    assert!(calls.len() >= 2 && calls.windows(2).all(|w| w[0].0 < w[1].0));
    assert_eq!(s, sim.simulate().unwrap());
    assert!(sim.frame(9000).is_err());
}

#[test]
fn paper_focal_length_is_just_below_the_widest_that_keeps_the_target_in_view() {
    let sim = Simulator::new(&Scenario::paper(), 0).unwrap();
    let limit =
        widest_focal_length(sim.run(), sim.nominal_rig(), sim.target(), 640, 480, 3.0).unwrap();
    assert!(
        limit.focal_px > PAPER_FOCAL_PX && limit.focal_px < PAPER_FOCAL_PX + 15.0,
        "{limit:?}"
    );
    assert_eq!(paper_camera().fx(), PAPER_FOCAL_PX);
    // Independently: at the binding sample, a camera with that focal length puts the binding
    // corner exactly on the margin, and every corner inside it.
    let cam = pose_vision::Camera::ideal(limit.focal_px, 640, 480).unwrap();
    let sample = sim.run().sample_at(limit.time_s).unwrap();
    let pose = sim.nominal_rig().target_in_camera(&sample.pose());
    let margin = sim
        .target()
        .object_points()
        .iter()
        .map(|p| {
            let uv = cam.project(&pose, p).unwrap();
            uv.x.min(639.0 - uv.x).min(uv.y).min(479.0 - uv.y)
        })
        .fold(f64::INFINITY, f64::min);
    assert!((margin - 3.0).abs() < 1e-6, "{margin}");
}
