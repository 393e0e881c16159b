//! `sins pnp` on real files: the JSON contract, exact poses from exact correspondences, and bad
//! input refused with no output written (`sins target` is in `cli_target.rs`).

mod common;
use common::{read_json, s, sins};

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
        (write("corrupt.json", "{\"camera\": "), vec!["corrupt.json"]),
        (
            write(
                "few.json",
                &format!(
                    r#"{{"camera": {camera}, "object_points": [[0,0,0],[1,0,0],[0,1,0]], "cases": [{{"image_points": [[1,1],[2,2],[3,1]]}}]}}"#
                ),
            ),
            vec!["case 0"],
        ),
        (
            write(
                "mismatch.json",
                &format!(
                    r#"{{"camera": {camera}, "object_points": [[0,0,0],[1,0,0],[0,1,0],[1,1,0]], "cases": [{{"image_points": [[1,1],[2,2]]}}]}}"#
                ),
            ),
            vec!["case 0"],
        ),
        (
            write(
                "badcam.json",
                r#"{"camera": {"fx": -1, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480, "distortion": [0,0,0,0,0]}, "object_points": [], "cases": []}"#,
            ),
            vec!["fx"],
        ),
    ];
    for (input, needles) in cases {
        let o = sins(&["pnp", "--input", s(&input), "--out", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{} accepted", input.display());
        assert!(!err.contains("panicked"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{}: {err}", input.display());
        }
        assert!(!out.exists());
    }
}
