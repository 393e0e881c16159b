use super::*;
use approx::assert_relative_eq;
use proptest::prelude::*;

fn distorted() -> Camera {
    Camera::new(
        1480.0,
        1510.0,
        322.0,
        236.5,
        640,
        480,
        [-0.21, 0.15, 1.2e-3, -8e-4, -0.05],
    )
    .unwrap()
}

/// Central finite differences of the projection with respect to params and point.
fn check_jacobians(cam: &Camera, params: &Vector6<f64>, p: &Vector3<f64>) {
    let pr = cam.project_params(params, p).unwrap();
    let uv = |q: &Vector6<f64>, x: &Vector3<f64>| cam.project_params(q, x).unwrap().uv;
    for k in 0..6 {
        let h = if k < 3 { 1e-6 } else { 1e-4 };
        let mut e = Vector6::zeros();
        e[k] = h;
        let fd = (uv(&(params + e), p) - uv(&(params - e), p)) / (2.0 * h);
        let an = pr.d_params.column(k).into_owned();
        assert!(
            (an - fd).norm() <= 1e-6 * an.norm().max(1.0),
            "param {k}: {an} vs {fd}"
        );
    }
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = 1e-4;
        let fd = (uv(params, &(p + e)) - uv(params, &(p - e))) / 2e-4;
        let an = pr.d_point.column(k).into_owned();
        assert!(
            (an - fd).norm() <= 1e-6 * an.norm().max(1.0),
            "point {k}: {an} vs {fd}"
        );
    }
}

#[test]
fn jacobians_match_finite_differences_with_distortion() {
    let cam = distorted();
    let cases = [
        (
            Vector6::new(0.2, -0.3, 0.1, 30.0, -20.0, 1500.0),
            Vector3::new(80.0, -60.0, 40.0),
        ),
        (
            Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1000.0),
            Vector3::new(100.0, 90.0, -20.0),
        ),
        (
            Vector6::new(1e-4, 2e-4, -3e-4, -50.0, 40.0, 2500.0),
            Vector3::new(-120.0, 5.0, 0.0),
        ),
        (
            Vector6::new(2.8, 0.5, -0.4, 10.0, 10.0, 3000.0),
            Vector3::new(125.0, -117.0, 125.0),
        ),
    ];
    for (params, p) in cases {
        check_jacobians(&cam, &params, &p);
    }
}

#[test]
fn pose_jacobian_uses_pose_params() {
    let cam = distorted();
    let pose = Pose::from_rpy_deg(10.0, -5.0, 30.0, &Vector3::new(5.0, -3.0, 1200.0));
    let p = Vector3::new(10.0, 20.0, 30.0);
    let a = cam.project_with_jacobian(&pose, &p).unwrap();
    let b = cam.project_params(&pose.params(), &p).unwrap();
    assert_eq!(a, b);
    assert_relative_eq!(a.uv, cam.project(&pose, &p).unwrap(), epsilon = 1e-9);
}

#[test]
fn centre_projects_to_principal_point_and_behind_is_an_error() {
    let cam = Camera::telephoto_640x480();
    let id = Pose::identity();
    let uv = cam.project(&id, &Vector3::new(0.0, 0.0, 1000.0)).unwrap();
    assert_eq!(uv, Vector2::new(319.5, 239.5));
    let uv = cam.project(&id, &Vector3::new(100.0, 0.0, 1000.0)).unwrap();
    assert_relative_eq!(uv.x, 469.5, epsilon = 1e-12);
    assert!(matches!(
        cam.project(&id, &Vector3::new(0.0, 0.0, -1.0)),
        Err(VisionError::BehindCamera { .. })
    ));
    assert!(cam.project(&id, &Vector3::new(0.0, 0.0, 0.0)).is_err());
    assert!(cam.is_inside_image(&Vector2::new(-0.5, 479.5)));
    assert!(!cam.is_inside_image(&Vector2::new(639.6, 0.0)));
    assert!(!cam.is_inside_image(&Vector2::new(f64::NAN, 0.0)));
}

proptest! {
    #[test]
    fn undistort_inverts_distort(x in -0.4..0.4f64, y in -0.3..0.3f64) {
        let cam = distorted();
        let xn = Vector2::new(x, y);
        let back = cam.undistort_normalized(&cam.distort_normalized(&xn)).unwrap();
        prop_assert!((back - xn).norm() < 1e-11);
        let uv = cam.normalized_to_pixel(&cam.distort_normalized(&xn));
        prop_assert!((cam.undistort_pixel(&uv).unwrap() - xn).norm() < 1e-11);
    }
}

#[test]
fn undistort_reports_non_invertible_points() {
    // Strong barrel distortion folds over at r ≈ 0.82; beyond the fold no preimage exists.
    let cam = Camera::new(
        1000.0,
        1000.0,
        0.0,
        0.0,
        100,
        100,
        [-0.5, 0.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let err = cam
        .undistort_normalized(&Vector2::new(2.0, 0.0))
        .unwrap_err();
    assert!(
        matches!(err, VisionError::UndistortNotConverged { .. }),
        "{err}"
    );
    assert!(
        cam.undistort_normalized(&Vector2::new(f64::NAN, 0.0))
            .is_err()
    );
}

#[test]
fn json_round_trip_and_shape() {
    let cam = distorted();
    let s = cam.to_json_string().unwrap();
    assert_eq!(Camera::from_json_str(&s).unwrap(), cam);
    let v: serde_json::Value = serde_json::from_str(&s).unwrap();
    let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
    assert_eq!(keys.len(), 7);
    assert_eq!(v["distortion"].as_array().unwrap().len(), 5);
    let telephoto = r#"{"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640,
        "height": 480, "distortion": [0, 0, 0, 0, 0]}"#;
    assert_eq!(
        Camera::from_json_str(telephoto).unwrap(),
        Camera::telephoto_640x480()
    );
}

#[test]
fn bad_json_and_values_are_rejected_with_reasons() {
    let base = r#"{"fx": FX, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": W,
        "height": 480, "distortion": D}"#;
    let make = |fx: &str, w: &str, d: &str| base.replace("FX", fx).replace("W", w).replace("D", d);
    for (json, needle) in [
        (make("-1", "640", "[0,0,0,0,0]"), "fx"),
        (make("0", "640", "[0,0,0,0,0]"), "fx"),
        (make("1500", "0", "[0,0,0,0,0]"), "zero side"),
        (
            make("1500", "-640", "[0,0,0,0,0]"),
            "expected a whole number",
        ),
        (make("1500", "640", "[0,0,0,0]"), "5"),
        (make("1500", "640", "[0,0,0,0,0,0]"), "got 6"),
        (r#"{"fx": 1}"#.to_string(), "missing field"),
        (
            make("1500", "640", "[0,0,0,0,0]").replace("\"cx\"", "\"c_x\""),
            "c_x",
        ),
        // Finite but no camera's: the principal point far outside, a focal length beyond any
        // lens, pixels ten times as tall as wide, a distortion no lens has.
        (
            make("1500", "640", "[0,0,0,0,0]").replace("319.5", "-1e6"),
            "cx = -1e6 lies outside the image",
        ),
        (
            make("1e300", "640", "[0,0,0,0,0]"),
            "fx = 1e300 px is not a focal length",
        ),
        (make("150", "640", "[0,0,0,0,0]"), "fy / fx = 10"),
        (make("1500", "640", "[1e6,0,0,0,0]"), "k1 = 1e6 is beyond"),
        (make("1500", "640", "[0,0,0,2,0]"), "p2 = 2 is beyond ±1"),
        ("not json".to_string(), "line 1"),
    ] {
        let err = Camera::from_json_str(&json).unwrap_err().to_string();
        assert!(err.contains(needle), "{json}: {err}");
        assert!(err.starts_with("camera JSON is not valid"), "{err}");
    }
    assert!(Camera::new(f64::NAN, 1.0, 0.0, 0.0, 1, 1, [0.0; 5]).is_err());
    assert!(Camera::new(1.0, 1.0, f64::INFINITY, 0.0, 1, 1, [0.0; 5]).is_err());
    let e = Camera::new(1.0, 1.0, 0.0, 0.0, 1, 1, [0.0, f64::NAN, 0.0, 0.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("k2"), "{e}");
}

#[test]
fn malformed_camera_files_get_messages_naming_the_field() {
    let good = r#"{"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640,
        "height": 480, "distortion": [0, 0, 0, 0, 0]}"#;
    let cases = [
        // OpenCV's 8-coefficient rational model.
        (
            good.replace(
                "[0, 0, 0, 0, 0]",
                "[0.1, -0.2, 0, 0, 0.01, 0.3, -0.1, 0.02]",
            ),
            &[
                "camera field `distortion` takes 5 values [k1, k2, p1, p2, k3] (OpenCV's order), got 8",
                "k4–k6",
            ][..],
        ),
        (
            good.replace(r#""fy": 1500, "#, ""),
            &["missing field `fy`"][..],
        ),
        (
            good.replace(r#""fx": 1500"#, r#""fx": 1e400"#),
            &[
                "camera field `fx` takes a finite number of pixels",
                "out of range",
            ][..],
        ),
        (
            good.replace(r#""cy": 239.5"#, r#""cy": "centre""#),
            &[
                "camera field `cy` takes a finite number of pixels",
                "string",
            ][..],
        ),
        (
            good.replace(r#""fx": 1500"#, r#""fx": -1500"#),
            &["fx = -1500 is not a positive focal length"][..],
        ),
        (
            good.replace(r#""height": 480"#, r#""height": 480.5"#),
            &["camera field `height` takes a whole number of pixels"][..],
        ),
        (
            good.replace(r#""fy": 1500"#, r#""fy": 1500, "fx": 1400"#),
            &["camera field `fx` is given twice"][..],
        ),
        (
            good.replace(r#""fx": 1500"#, r#""f": 1500"#),
            &[
                "unknown camera field `f`",
                "fx, fy, cx, cy, width, height, distortion",
            ][..],
        ),
        ("[1500, 1500]".to_owned(), &["a camera object"][..]),
    ];
    for (json, needles) in cases {
        let err = Camera::from_json_str(&json).unwrap_err().to_string();
        for needle in needles {
            assert!(err.contains(needle), "{json}: {err} lacks {needle}");
        }
        // At most one position, at the end, from the parser (value checks after parsing
        // have none; their field names them).
        assert!(err.matches(" at line ").count() <= 1, "{err}");
        assert!(!err.contains("trailing characters"), "{err}");
    }
}

#[test]
fn camera_files_may_start_with_a_byte_order_mark() {
    let dir = std::env::temp_dir().join(format!("sins-camera-bom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("camera.json");
    let text = format!(
        "\u{feff}{}",
        Camera::telephoto_640x480().to_json_string().unwrap()
    );
    std::fs::write(&path, text).unwrap();
    let read = Camera::from_path(&path);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(read.unwrap(), Camera::telephoto_640x480());
}

#[test]
fn from_path_names_the_file() {
    let err = Camera::from_path(Path::new("/nonexistent/cam.json")).unwrap_err();
    assert!(err.to_string().contains("/nonexistent/cam.json"));
}
