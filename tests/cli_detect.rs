//! `sins detect` on real files: a `sins marker` PNG and a rendered frame are detected with
//! their ids and corners; every bad input is refused with what is wrong, and nothing written.

mod common;
use common::{Fixture, fails, ok, read_json, s, sins, stdout};

use nalgebra::Vector3;
use pose_vision::aruco::DICT_4X4_100;
use pose_vision::render::{RenderParams, render};
use pose_vision::{Camera, Pose, Target};

/// An 8-bit or 16-bit grayscale or RGB PNG of `w × h` zero pixels.
fn png_file(path: &std::path::Path, w: u32, h: u32, color: png::ColorType, depth: png::BitDepth) {
    let mut bytes = Vec::new();
    let mut e = png::Encoder::new(&mut bytes, w, h);
    e.set_color(color);
    e.set_depth(depth);
    let samples = match color {
        png::ColorType::Rgb => 3,
        _ => 1,
    } * if depth == png::BitDepth::Sixteen {
        2
    } else {
        1
    };
    let mut writer = e.write_header().unwrap();
    writer
        .write_image_data(&vec![0; (w * h) as usize * samples])
        .unwrap();
    writer.finish().unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// The corners of marker `k` of the JSON output.
fn corners(json: &serde_json::Value, k: usize) -> Vec<[f64; 2]> {
    json["markers"][k]["corners"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn a_marker_png_is_found_with_its_corners() {
    let f = Fixture::new();
    let png = f.path("m.png");
    ok(&sins(&[
        "marker",
        "--id",
        "42",
        "--pixels",
        "120",
        "--quiet-zone",
        "1",
        "--out",
        s(&png),
    ]));
    let out = f.path("m.json");
    let o = sins(&["detect", s(&png), "--json", s(&out)]);
    ok(&o);
    assert!(stdout(&o).contains("ids 42"), "{}", stdout(&o));
    let json = read_json(&out);
    assert_eq!(json["image"]["width"], 160);
    assert_eq!(json["markers"].as_array().unwrap().len(), 1);
    assert_eq!(json["markers"][0]["id"], 42);
    assert!(json["seconds"].as_f64().unwrap() >= 0.0);
    // The black square covers pixels 20 to 139: its edges are at 19.5 and 139.5.
    let expected = [[19.5, 19.5], [139.5, 19.5], [139.5, 139.5], [19.5, 139.5]];
    for (c, e) in corners(&json, 0).iter().zip(expected) {
        assert!(
            (c[0] - e[0]).abs() < 0.05 && (c[1] - e[1]).abs() < 0.05,
            "{c:?} vs {e:?}"
        );
    }
    // Without --json: the summary and the corners on stdout.
    let o = sins(&["detect", s(&png)]);
    ok(&o);
    assert!(
        stdout(&o).contains("42: (19.500, 19.500)"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_rendered_frame_as_pgm_gives_the_rendered_markers() {
    let f = Fixture::new();
    let camera = Camera::ideal(800.0, 640, 480).unwrap();
    let pose = Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, 1000.0));
    let params = RenderParams::default();
    let r = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params).unwrap();
    let mut bytes = b"P5\n# rendered\n640 480\n255\n".to_vec();
    bytes.extend_from_slice(r.image.pixels());
    let pgm = f.path("frame.pgm");
    std::fs::write(&pgm, bytes).unwrap();
    let out = f.path("frame.json");
    let clock = std::time::Instant::now();
    ok(&sins(&["detect", s(&pgm), "--json", s(&out)]));
    let run = clock.elapsed().as_secs_f64();
    let json = read_json(&out);
    // The detection alone: inside the run, which also reads the image and writes the JSON.
    let seconds = json["seconds"].as_f64().unwrap();
    assert!(
        seconds > 0.0 && seconds < run,
        "{seconds} s of a {run} s run"
    );
    let ids: Vec<u64> = json["markers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["id"].as_u64().unwrap())
        .collect();
    // The four planar markers facing the camera are all found, each with its true corners.
    for m in r.markers.iter().filter(|m| m.id < 4) {
        let k = ids
            .iter()
            .position(|&i| i == u64::from(m.id))
            .expect("found");
        for (c, t) in corners(&json, k).iter().zip(&m.corners) {
            assert!((c[0] - t.x).hypot(c[1] - t.y) < 0.15, "{c:?} vs {t:?}");
        }
    }
    // Decimated: the same markers (under about 18 px a side they may be skipped), the four
    // planar ones among them with their true corners; one the default mode misses (id 21,
    // steep, read at its cells' centres) only if it is a marker of the target facing the
    // camera, found where it projects (within 3 px: its edges are too foreshortened for the
    // planar markers' 0.15 px, 1.8 px here), so that it is not a misread.
    let fast = f.path("fast.json");
    ok(&sins(&[
        "detect",
        s(&pgm),
        "--decimate",
        "2",
        "--json",
        s(&fast),
    ]));
    let fast = read_json(&fast);
    let fast_ids: Vec<u64> = fast["markers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["id"].as_u64().unwrap())
        .collect();
    let target = Target::paper();
    for (k, id) in fast_ids
        .iter()
        .enumerate()
        .filter(|(_, id)| !ids.contains(id))
    {
        let m = target.marker(*id as u32).expect("a marker of the target");
        let centre = pose.transform_point(&(m.corners.iter().sum::<Vector3<f64>>() / 4.0));
        assert!(
            (pose.rotation * m.normal).dot(&centre) < 0.0,
            "{id} faces away"
        );
        for (c, t) in corners(&fast, k).iter().zip(&m.corners) {
            let t = camera.project(&pose, t).unwrap();
            assert!((c[0] - t.x).hypot(c[1] - t.y) < 3.0, "{id}: {c:?} vs {t:?}");
        }
    }
    for m in r.markers.iter().filter(|m| m.id < 4) {
        let k = fast_ids.iter().position(|&i| i == u64::from(m.id));
        for (c, t) in corners(&fast, k.expect("found")).iter().zip(&m.corners) {
            assert!((c[0] - t.x).hypot(c[1] - t.y) < 0.15, "{c:?} vs {t:?}");
        }
    }
    // The factor's range, and refinement, which the decimated mode needs.
    for bad in [
        &["--decimate", "0"][..],
        &["--decimate", "9"],
        &["--decimate", "2", "--no-refine"],
    ] {
        let mut args = vec!["detect", s(&pgm)];
        args.extend_from_slice(bad);
        let o = sins(&args);
        assert!(!o.status.success(), "{bad:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--decimate"),
            "{bad:?}"
        );
    }
}

#[test]
fn bad_images_are_refused_with_the_reason_and_nothing_written() {
    let f = Fixture::new();
    let out = f.path("out.json");
    let cases: Vec<(std::path::PathBuf, &[&str])> = vec![
        (f.path("missing.png"), &["cannot open"]),
        (
            f.write("text.png", "hello"),
            &["not a PNG or PGM image", "8-bit grayscale"],
        ),
        (f.write("zero.pgm", "P5 0 4 255\n"), &["0 × 4", "zero"]),
        (
            f.write("huge.pgm", "P5 100000 100000 255\n"),
            &["100000 × 100000", "scale the image down"],
        ),
        (
            f.write("short.pgm", "P5 4 4 255\nabc"),
            &["truncated PGM", "16 pixels"],
        ),
        (
            f.write("deep.pgm", "P5 1 1 65535\nab"),
            &["16-bit PGM", "8-bit grayscale"],
        ),
        (f.write("header.pgm", "P5 4"), &["truncated PGM", "header"]),
    ];
    for (path, needles) in &cases {
        fails(&["detect", s(path), "--json", s(&out)], &out, needles);
    }
    let colour = f.path("rgb.png");
    png_file(&colour, 8, 8, png::ColorType::Rgb, png::BitDepth::Eight);
    fails(
        &["detect", s(&colour), "--json", s(&out)],
        &out,
        &["colour PNG", "8-bit grayscale"],
    );
    let deep = f.path("g16.png");
    png_file(
        &deep,
        8,
        8,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
    );
    fails(
        &["detect", s(&deep), "--json", s(&out)],
        &out,
        &["16-bit grayscale PNG"],
    );
    let truncated = f.path("cut.png");
    png_file(
        &truncated,
        64,
        64,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
    );
    let bytes = std::fs::read(&truncated).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    fails(
        &["detect", s(&truncated), "--json", s(&out)],
        &out,
        &["truncated PNG"],
    );
    // The input is not overwritten by the output.
    let png = f.path("m.png");
    ok(&sins(&[
        "marker",
        "--id",
        "1",
        "--pixels",
        "60",
        "--out",
        s(&png),
    ]));
    let before = std::fs::read(&png).unwrap();
    let o = sins(&["detect", s(&png), "--json", s(&png)]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(&png).unwrap(), before);
}

#[test]
fn an_image_without_markers_gives_an_empty_list() {
    let f = Fixture::new();
    let pgm = f.write("flat.pgm", &format!("P5 3 3 255\n{}", "\u{7f}".repeat(9)));
    let out = f.path("flat.json");
    ok(&sins(&["detect", s(&pgm), "--json", s(&out)]));
    let json = read_json(&out);
    assert_eq!(json["markers"].as_array().unwrap().len(), 0);
}

/// Two crops of scenes cv2 draws (`benches/reference/cv_warped_scenes.py`, seed 1, scenes 377
/// and 342): markers of 110–120 px on textured or noisy backgrounds whose contour runs past a
/// sharp corner, so that OpenCV's polygon fit (and ours, the same) puts that corner 10–12 px
/// off. Two passes of the refinement left it 3.7 px off; passes until the corners settle
/// bring it within a few tenths. The truth is the warp cv2 drew the marker with, less the
/// crop's origin.
#[test]
fn a_sharp_corner_the_polygon_fit_misses_is_refined_onto_the_truth() {
    let cases: [(&str, u64, [[f64; 2]; 4]); 2] = [
        (
            "cv2_sharp_corner_a.png",
            50,
            [
                [157.9579, 43.2221],
                [149.3816, 157.4678],
                [30.9767, 153.5134],
                [39.0904, 30.4866],
            ],
        ),
        (
            "cv2_sharp_corner_b.png",
            15,
            [
                [151.8865, 30.3775],
                [172.0923, 118.8755],
                [91.0994, 171.8026],
                [30.6672, 58.0883],
            ],
        ),
    ];
    let f = Fixture::new();
    let out = f.path("d.json");
    for decimate in ["1", "2"] {
        for (file, id, truth) in cases {
            let image = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
            ok(&sins(&[
                "detect",
                &image,
                "--decimate",
                decimate,
                "--json",
                s(&out),
            ]));
            let json = read_json(&out);
            assert_eq!(json["markers"].as_array().unwrap().len(), 1, "{file}");
            assert_eq!(json["markers"][0]["id"].as_u64(), Some(id), "{file}");
            for (c, t) in corners(&json, 0).iter().zip(truth) {
                let error = (c[0] - t[0]).hypot(c[1] - t[1]);
                assert!(error < 0.5, "{file}, --decimate {decimate}: {error} px");
            }
        }
    }
}
