//! The image path of the simulated experiment on the command line: `--images` renders and
//! detects every frame, says so, and compares itself with the projected path on the same
//! frames.

mod common;
use common::{Fixture, fails, ok, read_json, s, sins, stdout};

#[test]
fn simulate_and_reproduce_say_which_path_made_the_data() {
    let f = Fixture::new();
    let data = f.path("img.csv");
    let o = sins(&["simulate", "--images", "--frames", "12", "--out", s(&data)]);
    ok(&o);
    let text = stdout(&o);
    assert!(
        text.contains("12 frames") && text.contains("rendered images"),
        "{text}"
    );
    assert!(
        text.contains("markers per frame") && text.contains("projected"),
        "{text}"
    );
    // A longer lens than the paper scenario's, whose markers are too small to read (see the
    // README): most frames then have an estimate to fit on.
    let camera = r#"{"camera": {"fx": 1000, "fy": 1000, "cx": 319.5, "cy": 239.5,
        "width": 640, "height": 480, "distortion": [0, 0, 0, 0, 0]}}"#;
    let scenario = f.write("long-lens.json", camera);
    let dir = f.path("report");
    let o = sins(&[
        "reproduce",
        "--scenario",
        s(&scenario),
        "--images",
        "--frames",
        "80",
        "--train-fractions",
        "0.7",
        "--out",
        s(&dir),
    ]);
    ok(&o);
    let tables = read_json(&dir.join("tables.json"));
    let simulation = &tables["simulation"];
    assert_eq!(simulation["path"], "images");
    assert_eq!(simulation["samples"], 80);
    assert!(simulation["projected"]["lm_errors"]["mae"].is_array());
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("the image path"), "{report}");
    // The projected path is the default, and says so.
    let projected = f.path("projected");
    ok(&sins(&[
        "reproduce",
        "--samples",
        "400",
        "--out",
        s(&projected),
    ]));
    let tables = read_json(&projected.join("tables.json"));
    assert_eq!(tables["simulation"]["path"], "projected");
    assert!(tables["simulation"]["projected"].is_null());
}

#[test]
fn frames_need_images_and_a_count() {
    let f = Fixture::new();
    let out = f.path("x.csv");
    fails(
        &["simulate", "--frames", "10", "--out", s(&out)],
        &out,
        &["--images"],
    );
    fails(
        &["simulate", "--images", "--frames", "1", "--out", s(&out)],
        &out,
        &["--frames"],
    );
    fails(
        &[
            "simulate",
            "--images",
            "--frames",
            "10",
            "--samples",
            "10",
            "--out",
            s(&out),
        ],
        &out,
        &["--samples"],
    );
}
