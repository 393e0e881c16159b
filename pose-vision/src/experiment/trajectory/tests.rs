use std::collections::HashSet;

use approx::assert_relative_eq;

use super::*;
use crate::pose::{
    angular_distance, rodrigues_from_rotation, rotation_from_rpy_deg, rpy_deg_from_rotation,
};

/// A facing orientation with no special axes, so that frame mix-ups show.
fn facing() -> Rotation3<f64> {
    rotation_from_rpy_deg(30.0, -40.0, 120.0)
}

fn paper_run() -> Run {
    Run::new(&TrajectoryParams::default(), &facing()).unwrap()
}

/// Path lengths of the four shapes on the paper's box, from the box's dimensions alone: on a
/// plane with edges `e_s` (the box edge) and `e_t` (the slant), P2–P5 at 80 % of the
/// half-widths, arcs of sagitta `min(0.4·L − d, h − d)`.
fn closed_form_lengths() -> [[f64; 4]; 4] {
    let (a, b, c) = (1140.0f64, 610.0f64, 945.0f64);
    let l = (a * a + b * b + c * c).sqrt();
    // An arc whose chord is 2w at distance d from P1, bulging out where the plane is h wide.
    let arc = |w: f64, d: f64, h: f64| {
        let sag = ((w * w + d * d).sqrt() - d).min(h - d);
        let r = (w * w + sag * sag) / (2.0 * sag);
        2.0 * r * (w / r).asin()
    };
    let per_plane = |e_s: f64, e_t: f64| {
        let (hs, ht) = (e_s / 2.0, e_t / 2.0);
        let circle = 0.8 * l + 2.0 * arc(0.8 * ht, 0.8 * hs, hs) + arc(0.8 * hs, 0.8 * ht, ht);
        [
            0.8 * l + 0.8 * e_s + 1.6 * e_t,
            2.4 * l + 0.8 * e_s,
            circle,
            circle,
        ]
    };
    let along_y = per_plane(b, (a * a + c * c).sqrt());
    let along_x = per_plane(a, (b * b + c * c).sqrt());
    [along_y, along_x, along_y, along_x]
}

#[test]
fn every_trajectory_passes_through_p1_to_p5_and_stops_there_for_5_s() {
    let run = paper_run();
    let samples: Vec<Sample> = run.samples().collect();
    let times: Vec<f64> = (0..samples.len()).map(|i| run.sample_time(i)).collect();
    for info in run.trajectories() {
        let plane = run.test_box().plane(info.id.plane);
        assert_eq!(info.stops.map(|s| s.point), info.id.shape.stops());
        for stop in &info.stops {
            assert_relative_eq!(stop.end_s - stop.start_s, 5.0, epsilon = 1e-9);
            assert_eq!(stop.position_mm, plane.point(stop.point));
            let held: Vec<&Sample> = samples
                .iter()
                .filter(|s| s.trajectory == info.index && s.stop == Some(stop.point))
                .collect();
            let expected = times
                .iter()
                .filter(|t| **t >= stop.start_s && **t < stop.end_s)
                .count();
            assert_eq!(held.len(), expected);
            assert!((50..=51).contains(&held.len()), "{} samples", held.len());
            for s in &held {
                assert!(s.time_s >= stop.start_s && s.time_s < stop.end_s);
                assert_eq!(s.position_mm, stop.position_mm);
                assert_eq!(s.orientation, held[0].orientation);
                assert_eq!(s.velocity_mm_s, Vector3::zeros());
                assert_eq!(s.angular_velocity_rad_s, Vector3::zeros());
            }
            // The whole 5 s, not only at the sample instants.
            for t in [stop.start_s, stop.start_s + 2.5, stop.end_s - 1e-9] {
                let s = run.sample_at(t).unwrap();
                assert_eq!(s.stop, Some(stop.point));
                assert_eq!(
                    (s.position_mm, s.orientation),
                    (stop.position_mm, held[0].orientation)
                );
            }
            if stop.start_s > 0.0 {
                assert_eq!(run.sample_at(stop.start_s - 0.1).unwrap().stop, None);
            }
            assert_eq!(run.sample_at(stop.end_s + 0.1).unwrap().stop, None);
        }
    }
}

/// With the box's minimum corner at the origin, the first trajectory (the pose cycle on
/// C1-C2-C7-C8) stops at the domain notes' coordinates.
#[test]
fn the_first_cycle_stops_at_the_domain_notes_points() {
    let params = TrajectoryParams {
        box_min_mm: [0.0; 3],
        ..TrajectoryParams::default()
    };
    let run = Run::new(&params, &facing()).unwrap();
    let got = run.trajectories()[0].stops.map(|s| s.position_mm);
    let want = [
        [570.0, 305.0, 472.5],
        [114.0, 549.0, 94.5],
        [1026.0, 549.0, 850.5],
        [1026.0, 61.0, 850.5],
        [114.0, 61.0, 94.5],
    ];
    for (g, w) in got.iter().zip(want) {
        assert_relative_eq!(*g, Vector3::from(w), epsilon = 1e-12);
    }
}

#[test]
fn durations_and_sample_counts_match_the_parameters() {
    let custom = TrajectoryParams {
        box_size_mm: [800.0, 500.0, 700.0],
        dwell_s: 2.5,
        duration_s: 2000.0,
        samples: 1001,
        ..TrajectoryParams::default()
    };
    for params in [TrajectoryParams::default(), custom] {
        let run = Run::new(&params, &facing()).unwrap();
        let samples: Vec<Sample> = run.samples().collect();
        assert_eq!(samples.len(), params.samples);
        assert_eq!(samples[0].time_s, 0.0);
        assert_eq!(samples[samples.len() - 1].time_s, params.duration_s);
        let dt = params.duration_s / (params.samples - 1) as f64;
        for (i, w) in samples.windows(2).enumerate() {
            assert_relative_eq!(w[1].time_s - w[0].time_s, dt, epsilon = 1e-9);
            assert!(
                w[1].trajectory == w[0].trajectory || w[1].trajectory == w[0].trajectory + 1,
                "{i}"
            );
        }
        assert_eq!(samples[samples.len() - 1].trajectory, TRAJECTORIES - 1);
        let infos = run.trajectories();
        assert_eq!(infos.len(), TRAJECTORIES);
        assert_eq!(infos[0].start_s, 0.0);
        assert_eq!(infos[TRAJECTORIES - 1].end_s, params.duration_s);
        for w in infos.windows(2) {
            assert_eq!(w[0].end_s, w[1].start_s);
        }
        let summary = run.summary();
        let stops: f64 = infos
            .iter()
            .flat_map(|i| i.stops.iter().map(|s| s.end_s - s.start_s))
            .sum();
        assert_relative_eq!(stops, 80.0 * params.dwell_s, epsilon = 1e-9);
        assert_relative_eq!(summary.stops_s, 80.0 * params.dwell_s, epsilon = 1e-12);
        assert_relative_eq!(
            summary.motion_s + summary.stops_s,
            params.duration_s,
            epsilon = 1e-9
        );
        assert_relative_eq!(summary.sample_interval_s, dt, epsilon = 1e-15);
    }
}

#[test]
fn position_velocity_and_orientation_are_continuous() {
    let run = paper_run();
    let at = |t: f64| run.sample_at(t).unwrap();
    // Every phase boundary: the stops' ends and starts (a trajectory's end is the next one's
    // first stop).
    let boundaries = run
        .trajectories()
        .iter()
        .flat_map(|i| i.stops.iter().flat_map(|s| [s.start_s, s.end_s]))
        .chain([run.duration_s()]);
    let eps = 1e-6;
    for tb in boundaries {
        let (a, b) = (at(tb - eps), at(tb + eps));
        assert!(
            (a.position_mm - b.position_mm).norm() < 1e-9,
            "position jumps at {tb}"
        );
        assert!(a.velocity_mm_s.norm() < 1e-9 && b.velocity_mm_s.norm() < 1e-9);
        assert!(angular_distance(&a.orientation, &b.orientation) < 1e-12);
        assert!(a.angular_velocity_rad_s.norm() < 1e-12 && b.angular_velocity_rad_s.norm() < 1e-12);
        // C²: the acceleration is zero there too (central difference of the velocity).
        let h = 1e-3;
        let acc = (at(tb + h).velocity_mm_s - at(tb - h).velocity_mm_s) / (2.0 * h);
        assert!(acc.norm() < 1e-4, "acceleration {acc:?} at {tb}");
    }
    // Velocity and angular velocity are the derivatives of position and orientation,
    // everywhere (central differences, step 1 ms).
    let h = 1e-3;
    for i in 1..2000 {
        let t = run.duration_s() * i as f64 / 2000.0;
        let s = at(t);
        let (next, prev) = (at(t + h), at(t - h));
        let v = (next.position_mm - prev.position_mm) / (2.0 * h);
        assert!(
            (v - s.velocity_mm_s).norm() < 1e-6,
            "velocity at {t}: {v:?} vs {:?}",
            s.velocity_mm_s
        );
        let w =
            rodrigues_from_rotation(&(next.orientation * prev.orientation.inverse())) / (2.0 * h);
        assert!(
            (w - s.angular_velocity_rad_s).norm() < 1e-9,
            "angular velocity at {t}"
        );
    }
}

#[test]
fn speeds_follow_from_the_paper_totals() {
    let run = paper_run();
    let summary = run.summary();
    let lengths = closed_form_lengths();
    for info in run.trajectories() {
        let (p, s) = (info.index % 4, info.index / 4);
        assert_relative_eq!(info.length_mm, lengths[p][s], max_relative = 1e-12);
    }
    let total: f64 = lengths.iter().flatten().sum();
    assert_relative_eq!(summary.total_length_mm, total, max_relative = 1e-12);
    assert_relative_eq!(summary.motion_s, 6354.0 - 400.0, epsilon = 1e-9);
    let average = total / 5954.0;
    assert_relative_eq!(summary.average_speed_mm_s, average, max_relative = 1e-12);
    assert_relative_eq!(
        summary.peak_speed_mm_s,
        1.875 * average,
        max_relative = 1e-12
    );
    // Every move's time is its length over the one average speed.
    for info in run.trajectories() {
        for (i, stop) in info.stops.iter().enumerate() {
            let next = info.stops.get(i + 1).map_or(info.end_s, |s| s.start_s);
            let seg = info.id.shape.segments(&run.test_box().plane(info.id.plane))[i];
            assert_relative_eq!(
                next - stop.end_s,
                seg.path.length() / average,
                max_relative = 1e-9
            );
        }
    }
    // From the samples alone: the distance travelled (trapezoid rule on |v|) is the total
    // length, and the rotation rates agree with the summary's.
    let samples: Vec<Sample> = run.samples().collect();
    let dt = summary.sample_interval_s;
    let speed: Vec<f64> = samples.iter().map(|s| s.velocity_mm_s.norm()).collect();
    let spin: Vec<f64> = samples
        .iter()
        .map(|s| s.angular_velocity_rad_s.norm())
        .collect();
    let trapezoid = |v: &[f64]| v.windows(2).map(|w| (w[0] + w[1]) / 2.0 * dt).sum::<f64>();
    assert_relative_eq!(trapezoid(&speed), total, max_relative = 1e-4);
    let angle = trapezoid(&spin).to_degrees();
    assert_relative_eq!(
        angle / summary.motion_s,
        summary.average_angular_speed_deg_s,
        max_relative = 1e-3
    );
    let peak_spin = spin.iter().cloned().fold(0.0, f64::max).to_degrees();
    assert!(peak_spin <= summary.peak_angular_speed_deg_s * (1.0 + 1e-3));
    assert!(peak_spin >= summary.peak_angular_speed_deg_s * 0.999);
    let peak_speed = speed.iter().cloned().fold(0.0, f64::max);
    assert!(peak_speed <= summary.peak_speed_mm_s && peak_speed > 0.999 * summary.peak_speed_mm_s);
    // The figures the module docs state.
    assert!(
        (summary.average_speed_mm_s - 11.34).abs() < 0.005,
        "{summary:?}"
    );
    assert!((summary.peak_speed_mm_s - 21.27).abs() < 0.005);
    assert!(summary.peak_acceleration_mm_s2 > 0.0 && summary.average_angular_speed_deg_s > 0.0);
}

#[test]
fn orientation_stays_within_the_amplitudes_and_far_from_gimbal_lock() {
    let run = paper_run();
    let amplitude = run.params().orientation.amplitude_deg;
    let mut reached = [0.0f64; 3];
    for s in run.samples() {
        let offset = facing().inverse() * s.orientation;
        // A tolerance of 60° from ±90° pitch: the offset must stay much farther away than that.
        let rpy = rpy_deg_from_rotation(&offset, 60.0).unwrap();
        for a in 0..3 {
            assert!(
                rpy[a].abs() <= amplitude[a] + 1e-9,
                "{rpy:?} at {}",
                s.time_s
            );
            reached[a] = reached[a].max(rpy[a].abs());
        }
    }
    // The program uses its range.
    for a in 0..3 {
        assert!(reached[a] > 0.99 * amplitude[a], "{reached:?}");
    }
}

#[test]
fn the_run_stays_in_the_box_and_spans_it() {
    let run = paper_run();
    let b = *run.test_box();
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for s in run.samples() {
        assert!(
            b.contains(&s.position_mm, 1e-9),
            "{:?} at {}",
            s.position_mm,
            s.time_s
        );
        lo = lo.inf(&s.position_mm);
        hi = hi.sup(&s.position_mm);
    }
    // The arcs that touch the faces reach all six of them: the data cover the workspace.
    assert!(
        (lo - b.min_mm()).amax() < 0.01 && (b.max_mm() - hi).amax() < 0.01,
        "{lo:?} {hi:?}"
    );
}

#[test]
fn the_16_trajectories_are_distinct() {
    let run = paper_run();
    let ids: HashSet<TrajectoryId> = run.trajectories().iter().map(|i| i.id).collect();
    assert_eq!(ids.len(), TRAJECTORIES);
    // Positions at the same fraction of each trajectory's time.
    let track = |k: usize| -> Vec<Vector3<f64>> {
        let info = &run.trajectories()[k];
        (0..=200)
            .map(|j| {
                let t = info.start_s + (info.end_s - info.start_s) * j as f64 / 200.0;
                run.sample_at(t).unwrap().position_mm
            })
            .collect()
    };
    let tracks: Vec<_> = (0..TRAJECTORIES).map(track).collect();
    for i in 0..TRAJECTORIES {
        for j in i + 1..TRAJECTORIES {
            let apart = tracks[i]
                .iter()
                .zip(&tracks[j])
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(
                apart > 50.0,
                "trajectories {i} and {j} are at most {apart} mm apart"
            );
        }
    }
}

#[test]
fn samples_are_a_pure_function_of_time() {
    let run = paper_run();
    let again = paper_run();
    assert_eq!(run, again);
    for (i, s) in run.samples().enumerate().step_by(997) {
        assert_eq!(run.sample_at(run.sample_time(i)).unwrap(), s);
    }
    assert_eq!(
        run.samples().collect::<Vec<_>>(),
        again.samples().collect::<Vec<_>>()
    );
    // Outside the run the flange rests where the run starts and ends.
    let before = run.sample_at(-3.0).unwrap();
    let start = run.sample_at(0.0).unwrap();
    assert_eq!(before.time_s, -3.0);
    assert_eq!(
        (before.position_mm, before.orientation, before.stop),
        (start.position_mm, start.orientation, start.stop)
    );
    let after = run.sample_at(run.duration_s() + 7.0).unwrap();
    let end = run.sample_at(run.duration_s()).unwrap();
    assert_eq!(
        (after.position_mm, after.velocity_mm_s),
        (end.position_mm, Vector3::zeros())
    );
    assert_relative_eq!(
        end.position_mm,
        run.trajectories()[0].stops[0].position_mm,
        epsilon = 1e-9
    );
    assert_eq!((start.trajectory, start.stop), (0, Some(TestPoint::P1)));
    // The run starts at the facing orientation (all phases 0).
    assert_relative_eq!(
        start.orientation.matrix(),
        facing().matrix(),
        epsilon = 1e-15
    );
    assert_eq!(
        start.pose().transform_point(&Vector3::zeros()),
        start.position_mm
    );
}

#[test]
fn invalid_parameters_name_the_field() {
    let name = |p: TrajectoryParams, f: Rotation3<f64>| match Run::new(&p, &f) {
        Err(e @ VisionError::InvalidParameter { .. }) => {
            let VisionError::InvalidParameter { name, .. } = &e else {
                unreachable!()
            };
            assert!(e.to_string().contains(name.as_str()), "{e}");
            name.clone()
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    let with = |edit: fn(&mut TrajectoryParams)| {
        let mut p = TrajectoryParams::default();
        edit(&mut p);
        p
    };
    let f = facing();
    assert_eq!(
        name(with(|p| p.box_min_mm[2] = f64::NAN), f),
        "box_min_mm[2]"
    );
    assert_eq!(name(with(|p| p.box_size_mm[1] = 0.0), f), "box_size_mm[1]");
    assert_eq!(name(with(|p| p.dwell_s = -1.0), f), "dwell_s");
    assert_eq!(name(with(|p| p.dwell_s = f64::INFINITY), f), "dwell_s");
    assert_eq!(name(with(|p| p.samples = 1), f), "samples");
    assert_eq!(name(with(|p| p.duration_s = 400.0), f), "duration_s");
    // 400 s of stops leave 5 s for 67.5 m of path: faster than any robot.
    assert_eq!(name(with(|p| p.duration_s = 405.0), f), "duration_s");
    let fastest = 400.0 + paper_run().summary().total_length_mm / MAX_AVERAGE_SPEED_MM_S;
    let quick = Run::new(&with(|p| p.duration_s = 410.0), &f).unwrap();
    assert!(fastest < 410.0 && quick.summary().average_speed_mm_s <= MAX_AVERAGE_SPEED_MM_S);
    assert!(Run::new(&with(|p| p.duration_s = 1e12), &f).is_ok());
    assert_eq!(name(with(|p| p.duration_s = f64::NAN), f), "duration_s");
    assert_eq!(name(with(|p| p.dwell_s = 1e308), f), "duration_s");
    assert_eq!(
        name(with(|p| p.orientation.amplitude_deg[1] = 50.0), f),
        "orientation.amplitude_deg[1]"
    );
    let flat = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::zeros());
    assert_eq!(name(TrajectoryParams::default(), flat), "facing");
    let run = paper_run();
    match run.sample_at(f64::NAN) {
        Err(VisionError::InvalidParameter { name, .. }) => assert_eq!(name, "t_s"),
        other => panic!("{other:?}"),
    }
    // Zero stops are allowed: the robot never rests, and no sample is a stop.
    let no_stops = Run::new(&with(|p| p.dwell_s = 0.0), &f).unwrap();
    assert!(no_stops.samples().all(|s| s.stop.is_none()));
    // A huge sample count costs nothing until the samples are drawn.
    let many = Run::new(&with(|p| p.samples = usize::MAX), &f).unwrap();
    assert_eq!(many.samples().len(), usize::MAX);
    assert_eq!(many.sample_time(usize::MAX - 1), 6354.0);
}

#[test]
fn params_round_trip_through_json_with_defaults() {
    let p = TrajectoryParams::default();
    let json = serde_json::to_string(&p).unwrap();
    assert_eq!(serde_json::from_str::<TrajectoryParams>(&json).unwrap(), p);
    let partial: TrajectoryParams =
        serde_json::from_str(r#"{"dwell_s": 3, "orientation": {"amplitude_deg": [10, 10, 10]}}"#)
            .unwrap();
    assert_eq!(partial.dwell_s, 3.0);
    assert_eq!(partial.orientation.amplitude_deg, [10.0; 3]);
    assert_eq!(
        partial.orientation.cycles_per_trajectory,
        OrientationParams::default().cycles_per_trajectory
    );
    assert_eq!(partial.samples, PAPER_SAMPLES);
    let unknown = serde_json::from_str::<TrajectoryParams>(r#"{"duration": 10}"#);
    assert!(
        unknown
            .unwrap_err()
            .to_string()
            .contains("unknown field `duration`")
    );
    let summary = serde_json::to_value(paper_run().trajectories()[5].clone()).unwrap();
    assert_eq!(summary["id"]["plane"], "C2-C3-C8-C5");
    assert_eq!(summary["id"]["shape"], "diagonals");
}
