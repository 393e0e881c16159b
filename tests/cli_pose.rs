//! `sins pose` on rendered images: the pose of the paper's camera target comes back from the
//! pixels (detection, then PnP), directories and globs are taken in name order, an image that
//! cannot be read or has no pose is recorded and the others go on, and `--model` corrects the
//! pose with a fitted SINS model.

mod common;
use common::{Fixture, fails, fails_with, fit_args, ok, read_json, s, sins, stdout};
use nalgebra::Vector3;
use pose_vision::render::{RenderParams, render};
use pose_vision::{Camera, DICT_4X4_100, GrayImage, Pose, Target};

fn camera() -> Camera {
    Camera::new(
        800.0,
        800.0,
        319.5,
        239.5,
        640,
        480,
        [-0.05, 0.02, 0.0, 0.0, 0.0],
    )
    .unwrap()
}

/// An oblique view of the target from about 0.65 m.
fn truth(k: f64) -> Pose {
    Pose::from_rpy_deg(
        160.0 + k,
        25.0 - k,
        15.0,
        &Vector3::new(20.0 + 5.0 * k, -15.0, 650.0),
    )
}

fn write_png(path: &std::path::Path, image: &GrayImage) {
    let file = std::fs::File::create(path).unwrap();
    let mut encoder = png::Encoder::new(file, image.width() as u32, image.height() as u32);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(image.pixels()).unwrap();
}

/// Renders the view `truth(k)` into `name`; the ids the camera sees whole.
fn frame(f: &Fixture, name: &str, k: f64) -> Vec<u64> {
    let rendered = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera(),
        &truth(k),
        &RenderParams::default(),
    )
    .unwrap();
    write_png(&f.path(name), &rendered.image);
    rendered.markers.iter().map(|m| u64::from(m.id)).collect()
}

fn camera_file(f: &Fixture) -> std::path::PathBuf {
    f.write("camera.json", &camera().to_json_string().unwrap())
}

fn position(record: &serde_json::Value) -> Vector3<f64> {
    let p = &record["pose"]["position_mm"];
    Vector3::from_fn(|i, _| p[i].as_f64().unwrap())
}

#[test]
fn one_image_gives_the_pose_it_was_rendered_at() {
    let f = Fixture::new();
    let ids = frame(&f, "a.png", 0.0);
    let cam = camera_file(&f);
    let out = f.path("poses.json");
    ok(&sins(&[
        "pose",
        s(&f.path("a.png")),
        "--camera",
        s(&cam),
        "--json",
        s(&out),
    ]));
    let j = read_json(&out);
    let frames = j["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 1);
    let r = &frames[0];
    let seen: Vec<u64> = r["markers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["id"].as_u64().unwrap())
        .collect();
    assert!(ids.iter().all(|id| seen.contains(id)), "{seen:?} {ids:?}");
    assert_eq!(r["markers"][0]["corners"].as_array().unwrap().len(), 4);
    let error_mm = (position(r) - truth(0.0).translation).norm();
    assert!(error_mm < 1.0, "{error_mm} mm");
    let rpy = &r["pose"]["rpy_deg"];
    let pose = Pose::from_rpy_deg(
        rpy[0].as_f64().unwrap(),
        rpy[1].as_f64().unwrap(),
        rpy[2].as_f64().unwrap(),
        &position(r),
    );
    let error_deg = pose.angular_distance_deg(&truth(0.0));
    assert!(error_deg < 0.2, "{error_deg}°");
    assert!(r.get("error").is_none() && r.get("corrected").is_none());
    assert!(j["seconds"].as_f64().unwrap() > 0.0);
    // The decimated detector's pose is as close to the truth.
    let fast = f.path("fast.json");
    ok(&sins(&[
        "pose",
        s(&f.path("a.png")),
        "--camera",
        s(&cam),
        "--decimate",
        "2",
        "--json",
        s(&fast),
    ]));
    let fast = &read_json(&fast)["frames"][0];
    let error_mm = (position(fast) - truth(0.0).translation).norm();
    assert!(error_mm < 1.0, "decimated: {error_mm} mm");
    // Without --json: one line for the image.
    let o = sins(&["pose", s(&f.path("a.png")), "--camera", s(&cam)]);
    ok(&o);
    assert!(
        stdout(&o).contains("a.png:") && stdout(&o).contains("RMSE"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn markers_out_of_line_are_left_out_of_the_pose_unless_kept() {
    // Head-on to the +z face from 1 m: the side faces' facets show with an edge of their
    // border behind the body's, and are read with two corners off by ~1.8 px.
    let f = Fixture::new();
    let truth = Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, 1000.0));
    let rendered = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera(),
        &truth,
        &RenderParams::default(),
    )
    .unwrap();
    let image = f.path("head-on.png");
    write_png(&image, &rendered.image);
    let cam = camera_file(&f);
    let solve = |extra: &[&str]| {
        let out = f.path("p.json");
        let mut args = vec!["pose", s(&image), "--camera", s(&cam)];
        args.extend_from_slice(extra);
        args.extend(["--json", s(&out)]);
        ok(&sins(&args));
        read_json(&out)["frames"][0].clone()
    };
    let ids = |r: &serde_json::Value, key: &str| -> Vec<u64> {
        r[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect()
    };
    let robust = solve(&[]);
    let outliers = ids(&robust, "outlier_ids");
    assert!(!outliers.is_empty(), "none left out");
    assert!(
        outliers.iter().all(|id| [13, 21, 29, 37].contains(id)),
        "{outliers:?}"
    );
    assert!(
        ids(&robust, "used_ids")
            .iter()
            .all(|id| !outliers.contains(id))
    );
    let all = solve(&["--keep-outliers"]);
    assert!(ids(&all, "outlier_ids").is_empty());
    let error = |r: &serde_json::Value| (position(r) - truth.translation).norm();
    assert!(error(&robust) < 1.0, "{} mm", error(&robust));
    assert!(
        error(&robust) < error(&all) / 2.0,
        "{} mm against {} mm with every marker",
        error(&robust),
        error(&all)
    );
}

#[test]
fn a_directory_is_taken_in_name_order_and_bad_images_are_recorded() {
    let f = Fixture::new();
    let dir = f.path("run");
    std::fs::create_dir(&dir).unwrap();
    frame(&f, "run/b.png", 1.0);
    frame(&f, "run/a.png", 0.0);
    write_png(&dir.join("c.png"), &GrayImage::filled(640, 480, 200));
    std::fs::write(dir.join("d.png"), b"not a png at all").unwrap();
    std::fs::write(dir.join("notes.txt"), b"skipped: not an image").unwrap();
    // A link to nothing is an image that cannot be read: recorded, not left out.
    #[cfg(unix)]
    std::os::unix::fs::symlink(f.path("gone.png"), dir.join("e.png")).unwrap();
    let cam = camera_file(&f);
    let out = f.path("poses.json");
    ok(&sins(&[
        "pose",
        s(&dir),
        "--camera",
        s(&cam),
        "--json",
        s(&out),
    ]));
    let frames = read_json(&out)["frames"].as_array().unwrap().clone();
    let names: Vec<&str> = frames
        .iter()
        .map(|r| r["image"].as_str().unwrap())
        .collect();
    assert_eq!(frames.len(), 4 + usize::from(cfg!(unix)), "{names:?}");
    for (name, r) in ["a.png", "b.png", "c.png", "d.png", "e.png"]
        .iter()
        .zip(&frames)
    {
        assert!(r["image"].as_str().unwrap().ends_with(name), "{names:?}");
    }
    assert!(frames[0]["pose"].is_object() && frames[1]["pose"].is_object());
    let blank = frames[2]["error"].as_str().unwrap();
    assert!(blank.contains("0 of the target's markers found"), "{blank}");
    assert!(frames[3]["pose"].is_null() && frames[3]["error"].is_string());
    // The record names the image once: its reason does not start with the path again.
    let why = frames[3]["error"].as_str().unwrap();
    assert!(!why.contains("d.png"), "{why}");
    if cfg!(unix) {
        assert!(frames[4]["pose"].is_null() && frames[4]["error"].is_string());
    }
    // The same by a glob; --strict refuses the run and writes nothing.
    let pattern = format!("{}/[ab].png", s(&dir));
    let globbed = f.path("globbed.json");
    ok(&sins(&[
        "pose",
        &pattern,
        "--camera",
        s(&cam),
        "--json",
        s(&globbed),
    ]));
    assert_eq!(read_json(&globbed)["frames"].as_array().unwrap().len(), 2);
    let strict = f.path("strict.json");
    fails(
        &[
            "pose",
            s(&dir),
            "--camera",
            s(&cam),
            "--json",
            s(&strict),
            "--strict",
        ],
        &strict,
        &["c.png", "--strict"],
    );
}

#[test]
fn a_model_corrects_the_pose() {
    let f = Fixture::new();
    frame(&f, "a.png", 0.0);
    let cam = camera_file(&f);
    let data = f.poses(400);
    let model = f.path("model.json");
    ok(&sins(&fit_args(s(&data), s(&model))));
    let out = f.path("poses.json");
    ok(&sins(&[
        "pose",
        s(&f.path("a.png")),
        "--camera",
        s(&cam),
        "--model",
        s(&model),
        "--json",
        s(&out),
    ]));
    let r = &read_json(&out)["frames"][0];
    let corrected = &r["corrected"];
    // The correction is the model's prediction on the pose vector: same as `sins predict`.
    let pose = &r["pose"];
    let row: Vec<String> = (0..3)
        .map(|i| pose["position_mm"][i].to_string())
        .chain((0..3).map(|i| pose["rpy_deg"][i].to_string()))
        .collect();
    let csv = f.write(
        "x.csv",
        &format!("x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw\n{}\n", row.join(",")),
    );
    let predicted = f.path("y.csv");
    ok(&sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        s(&csv),
        "--out",
        s(&predicted),
    ]));
    let text = std::fs::read_to_string(&predicted).unwrap();
    let values: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let ours: Vec<f64> = (0..3)
        .map(|i| corrected["position_mm"][i].as_f64().unwrap())
        .chain((0..3).map(|i| corrected["rpy_deg"][i].as_f64().unwrap()))
        .collect();
    for (a, b) in ours.iter().zip(values.iter().rev().take(6).rev()) {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{ours:?} {values:?}"
        );
    }
}

#[test]
fn bad_arguments_are_refused_before_any_work() {
    let f = Fixture::new();
    frame(&f, "a.png", 0.0);
    let cam = camera_file(&f);
    let out = f.path("poses.json");
    let image = f.path("a.png");
    fails(
        &[
            "pose",
            s(&f.path("none/*.png")),
            "--camera",
            s(&cam),
            "--json",
            s(&out),
        ],
        &out,
        &["names no image"],
    );
    fails_with(
        1,
        &[
            "pose",
            s(&f.path("missing.png")),
            "--camera",
            s(&cam),
            "--json",
            s(&out),
        ],
        &out,
        &["missing.png does not exist"],
    );
    fails(
        &[
            "pose",
            s(&image),
            "--camera",
            s(&f.path("missing.json")),
            "--json",
            s(&out),
        ],
        &out,
        &["missing.json"],
    );
    fails(
        &[
            "pose",
            s(&image),
            "--camera",
            s(&cam),
            "--min-markers",
            "0",
            "--json",
            s(&out),
        ],
        &out,
        &["--min-markers"],
    );
    for bad in ["0", "9"] {
        fails(
            &[
                "pose",
                s(&image),
                "--camera",
                s(&cam),
                "--decimate",
                bad,
                "--json",
                s(&out),
            ],
            &out,
            &["--decimate"],
        );
    }
    // A model of other than 6 inputs and 6 targets cannot correct a pose.
    let data = f.poses(300);
    let model = f.path("model.json");
    ok(&sins(&[
        "fit",
        "--data",
        s(&data),
        "--inputs",
        "x_tx,x_ty",
        "--targets",
        "y_tx",
        "--out",
        s(&model),
    ]));
    fails(
        &[
            "pose",
            s(&image),
            "--camera",
            s(&cam),
            "--model",
            s(&model),
            "--json",
            s(&out),
        ],
        &out,
        &["maps 2 inputs to 1 targets"],
    );
    // The output may not replace an input.
    let before = std::fs::read(&cam).unwrap();
    let o = sins(&["pose", s(&image), "--camera", s(&cam), "--json", s(&cam)]);
    assert!(!o.status.success());
    assert!(
        common::stderr(&o).contains("--json"),
        "{}",
        common::stderr(&o)
    );
    assert_eq!(std::fs::read(&cam).unwrap(), before);
}

/// An image taken through a strongly distorted lens, solved with a camera file that has no
/// distortion: the pose is reported, with a warning that its corners are pixels off. A camera
/// file that can be no camera's (the principal point outside the image) is refused.
#[test]
fn a_camera_file_that_is_not_the_camera_is_warned_of_or_refused() {
    let f = Fixture::new();
    let lens = Camera::new(
        400.0,
        400.0,
        319.5,
        239.5,
        640,
        480,
        [-0.8, 0.3, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let pose = Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(180.0, 120.0, 550.0));
    let rendered = render(
        &Target::paper(),
        &DICT_4X4_100,
        &lens,
        &pose,
        &RenderParams::default(),
    )
    .unwrap();
    let image = f.path("off.png");
    write_png(&image, &rendered.image);
    let plain = Camera::ideal(400.0, 640, 480).unwrap();
    let cam = f.write("plain.json", &plain.to_json_string().unwrap());
    let o = sins(&["pose", s(&image), "--camera", s(&cam)]);
    ok(&o);
    let err = common::stderr(&o);
    assert!(
        err.contains("1 of 1 poses miss their corners by more than 2 px RMS"),
        "{err}"
    );
    let good = sins(&[
        "pose",
        s(&image),
        "--camera",
        s(&f.write("lens.json", &lens.to_json_string().unwrap())),
    ]);
    ok(&good);
    assert!(!common::stderr(&good).contains("miss their corners"));
    let off = plain.to_json_string().unwrap().replace("319.5", "-640");
    let out = f.path("poses.json");
    fails_with(
        1,
        &[
            "pose",
            s(&image),
            "--camera",
            s(&f.write("off.json", &off)),
            "--json",
            s(&out),
        ],
        &out,
        &["cx = -640 lies outside the image"],
    );
}
