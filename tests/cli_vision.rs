//! `sins pnp` on real files: the JSON contract, exact poses from exact correspondences, and bad
//! input refused with no output written (`sins target` is in `cli_target.rs`).

mod common;
use common::{ok, read_json, s, sins, stderr};

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use sins::vision::visibility::camera_looking_at_centre;
use sins::vision::{Camera, Pose, Target};

/// A `sins pnp` input: the paper's target seen from three directions with exact projections.
fn pnp_cases(camera: &Camera, poses: &[Pose]) -> String {
    let points: Vec<Vector3<f64>> = Target::paper().object_points();
    // Face 0's eight markers: planar and tilted, so the points are not coplanar.
    let points = &points[..32];
    let cases: Vec<serde_json::Value> = poses
        .iter()
        .map(|pose| {
            let uv: Vec<[f64; 2]> = points
                .iter()
                .map(|p| {
                    let q = camera.project(pose, p).expect("in front of the camera");
                    [q.x, q.y]
                })
                .collect();
            serde_json::json!({ "image_points": uv })
        })
        .collect();
    serde_json::json!({
        "camera": serde_json::from_str::<serde_json::Value>(&camera.to_json_string().unwrap()).unwrap(),
        "object_points": points.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
        "cases": cases,
    })
    .to_string()
}

#[test]
fn pnp_recovers_exact_poses_and_writes_the_documented_fields() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::new(
        1500.0,
        1490.0,
        320.2,
        241.7,
        640,
        480,
        [-0.1, 0.05, 1e-3, -5e-4, 0.0],
    )
    .unwrap();
    let poses = [
        camera_looking_at_centre(0.2, 0.4, 1200.0),
        camera_looking_at_centre(0.6, 2.0, 2000.0),
        camera_looking_at_centre(0.9, -1.0, 2900.0),
    ];
    let input = dir.path().join("cases.json");
    std::fs::write(&input, pnp_cases(&camera, &poses)).unwrap();
    let out = dir.path().join("poses.json");
    let o = sins(&["pnp", "--input", s(&input), "--out", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = read_json(&out);
    assert!(v["seconds"].as_f64().unwrap() >= 0.0);
    let got = v["poses"].as_array().unwrap();
    assert_eq!(got.len(), 3);
    for (g, truth) in got.iter().zip(&poses) {
        let rvec = truth.rodrigues();
        for k in 0..3 {
            assert!(
                (g["rvec"][k].as_f64().unwrap() - rvec[k]).abs() < 1e-9,
                "{g}"
            );
            assert!(
                (g["tvec"][k].as_f64().unwrap() - truth.translation[k]).abs() < 1e-6,
                "{g}"
            );
        }
        assert!(g["rmse_px"].as_f64().unwrap() < 1e-6);
        assert!(g["iterations"].is_u64());
        assert_eq!(g["converged"], true);
    }
}

/// Runs `sins pnp` on `input` with extra arguments.
fn pnp(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["pnp", "--input", s(input), "--out", s(out)];
    args.extend_from_slice(extra);
    sins(&args)
}

/// No file the atomic writer leaves while writing (`.sins-*.tmp`) is in `dir`.
fn assert_no_temporaries(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(".sins-") && name.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// Exit status 1, no panic, every needle in stderr, no output file, no temporary file.
fn assert_refused(o: &std::process::Output, out: &Path, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
    assert!(!out.exists(), "an output file was written");
    assert_no_temporaries(out.parent().unwrap());
}

/// The three exact views of [`pnp_recovers_exact_poses_and_writes_the_documented_fields`]'
/// kind, with a case of too few points and a degenerate case between them.
fn batch_with_failures(dir: &Path) -> (PathBuf, [Pose; 2]) {
    let camera = Camera::telephoto_640x480();
    let poses = [
        camera_looking_at_centre(0.3, 0.5, 1500.0),
        camera_looking_at_centre(0.7, 2.5, 2500.0),
    ];
    let mut input: serde_json::Value = serde_json::from_str(&pnp_cases(&camera, &poses)).unwrap();
    let cases = input["cases"].as_array_mut().unwrap();
    let few =
        serde_json::json!({"image_points": cases[0]["image_points"].as_array().unwrap()[..5]});
    let same = serde_json::json!({"image_points": vec![[320.0, 240.0]; 32]});
    cases.insert(1, few);
    cases.insert(2, same);
    let path = dir.join("cases.json");
    std::fs::write(&path, input.to_string()).unwrap();
    (path, poses)
}

/// The fields of a solved case's record, as before failed cases were recorded.
const SOLVED_FIELDS: [&str; 7] = [
    "rvec",
    "tvec",
    "rmse_px",
    "iterations",
    "converged",
    "termination",
    "covariance",
];

fn keys(record: &serde_json::Value) -> BTreeSet<&str> {
    record
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect()
}

#[test]
fn pnp_records_failed_cases_in_place_and_solves_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let (input, poses) = batch_with_failures(dir.path());
    let out = dir.path().join("poses.json");
    let o = pnp(&input, &out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("warning: 2 of 4 case(s) failed: case 1: 32 object points but 5 image points"),
        "{err}"
    );
    assert!(
        err.contains("; case 2: degenerate correspondences: the image points are collinear"),
        "{err}"
    );
    let v = read_json(&out);
    let got = v["poses"].as_array().unwrap();
    assert_eq!(got.len(), 4);
    for (record, truth) in [(&got[0], &poses[0]), (&got[3], &poses[1])] {
        assert_eq!(
            keys(record),
            SOLVED_FIELDS.into(),
            "a solved record keeps its fields"
        );
        for k in 0..3 {
            let t = record["tvec"][k].as_f64().unwrap();
            assert!((t - truth.translation[k]).abs() < 1e-6, "{record}");
        }
        assert_eq!(record["converged"], true);
    }
    for (record, reason) in [
        (&got[1], "32 object points but 5 image points"),
        (&got[2], "collinear"),
    ] {
        assert!(
            record["error"].as_str().unwrap().contains(reason),
            "{record}"
        );
        assert_eq!(record["converged"], false);
        for key in [
            "rvec",
            "tvec",
            "rmse_px",
            "iterations",
            "termination",
            "covariance",
        ] {
            assert!(record[key].is_null(), "{key} in {record}");
        }
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains("solved 2 of 4 case(s)"));
    assert_no_temporaries(dir.path());
}

#[test]
fn pnp_strict_fails_on_the_first_failed_case_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let (input, _) = batch_with_failures(dir.path());
    let out = dir.path().join("poses.json");
    let o = pnp(&input, &out, &["--strict"]);
    assert_refused(
        &o,
        &out,
        &[
            "2 of 4 case(s) failed: case 1: 32 object points but 5 image points",
            "case 2:",
            "--strict",
        ],
    );
}

#[test]
fn pnp_reads_a_file_with_a_byte_order_mark() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::telephoto_640x480();
    let pose = camera_looking_at_centre(0.4, 1.0, 2000.0);
    let input = dir.path().join("bom.json");
    std::fs::write(&input, format!("\u{feff}{}", pnp_cases(&camera, &[pose]))).unwrap();
    let out = dir.path().join("poses.json");
    ok(&pnp(&input, &out, &[]));
    assert_eq!(read_json(&out)["poses"][0]["converged"], true);
}

#[test]
fn pnp_solves_object_points_in_any_unit_within_the_range_and_names_the_range_beyond() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::telephoto_640x480();
    let pose = camera_looking_at_centre(0.4, 1.0, 2000.0);
    let text = pnp_cases(&camera, &[pose]);
    let scaled = |factor: f64| {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for p in v["object_points"].as_array_mut().unwrap() {
            for c in p.as_array_mut().unwrap() {
                *c = serde_json::json!(c.as_f64().unwrap() * factor);
            }
        }
        v.to_string()
    };
    let out = dir.path().join("poses.json");
    // Millimetres to nanometres and to light years: the same rotation, a scaled translation.
    for factor in [1e6, 1e-19] {
        let input = dir.path().join("scaled.json");
        std::fs::write(&input, scaled(factor)).unwrap();
        ok(&pnp(&input, &out, &[]));
        let record = &read_json(&out)["poses"][0];
        let rvec = pose.rodrigues();
        for k in 0..3 {
            assert!(
                (record["rvec"][k].as_f64().unwrap() - rvec[k]).abs() < 1e-9,
                "{record}"
            );
            let t = record["tvec"][k].as_f64().unwrap() / factor;
            assert!(
                (t - pose.translation[k]).abs() < 1e-6,
                "{factor:e}: {record}"
            );
        }
        std::fs::remove_file(&out).unwrap();
    }
    for (factor, needles) in [
        (1e200, ["outside the supported range", "1e100"]),
        (1e-200, ["below the supported magnitude", "1e-100"]),
    ] {
        let input = dir.path().join("beyond.json");
        std::fs::write(&input, scaled(factor)).unwrap();
        let o = pnp(&input, &out, &[]);
        assert_refused(&o, &out, &needles);
        assert!(!stderr(&o).contains("coincide"), "{}", stderr(&o));
    }
}

#[test]
fn pnp_names_the_distortion_layout_for_an_eight_value_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let camera = Camera::telephoto_640x480();
    let text = pnp_cases(&camera, &[camera_looking_at_centre(0.4, 1.0, 2000.0)]);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["camera"]["distortion"] = serde_json::json!([0.1, -0.2, 0.0, 0.0, 0.01, 0.3, -0.1, 0.02]);
    let input = dir.path().join("cases.json");
    std::fs::write(&input, v.to_string()).unwrap();
    let out = dir.path().join("poses.json");
    let o = pnp(&input, &out, &[]);
    assert_refused(
        &o,
        &out,
        &[
            "cases.json",
            "camera field `distortion` takes 5 values [k1, k2, p1, p2, k3] (OpenCV's order), got 8",
        ],
    );
    assert!(
        !stderr(&o).contains("trailing characters"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn pnp_refuses_bad_input_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("poses.json");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let camera = r#"{"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "distortion": [0, 0, 0, 0, 0]}"#;
    let cases = [
        (
            write("corrupt.json", "{\"camera\": "),
            vec!["corrupt.json", "EOF"],
        ),
        (
            write(
                "few.json",
                &format!(
                    r#"{{"camera": {camera}, "object_points": [[0,0,0],[1,0,0],[0,1,0]], "cases": [{{"image_points": [[1,1],[2,2],[3,1]]}}]}}"#
                ),
            ),
            vec![
                "few.json",
                "object_points",
                "at least 4 point correspondences, got 3",
            ],
        ),
        (
            write(
                "coincident.json",
                &format!(
                    r#"{{"camera": {camera}, "object_points": [[5,5,5],[5,5,5],[5,5,5],[5,5,5]], "cases": []}}"#
                ),
            ),
            vec!["object_points", "coincide"],
        ),
        (
            write(
                "badcam.json",
                r#"{"camera": {"fx": -1, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "distortion": [0,0,0,0,0]}, "object_points": [], "cases": []}"#,
            ),
            vec!["fx = -1 is not a positive focal length"],
        ),
        (
            write(
                "nocam.json",
                r#"{"camera": {"fx": 1500, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "distortion": [0,0,0,0,0]}, "object_points": [], "cases": []}"#,
            ),
            vec!["missing field `fy`"],
        ),
    ];
    for (input, needles) in cases {
        let o = pnp(&input, &out, &[]);
        assert_refused(&o, &out, &needles);
    }
    let o = pnp(&dir.path().join("absent.json"), &out, &[]);
    assert_refused(&o, &out, &["cannot read", "absent.json"]);
}
