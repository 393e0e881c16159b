//! `sins render` on real files: the PNG and the corners file, seeded effects, and bad
//! arguments refused with the option named and nothing written.

mod common;
use common::{Fixture, fails, ok, read_gray_png, read_json, s, sins, stdout};

#[test]
fn the_top_view_and_its_corners() {
    let f = Fixture::new();
    let (out, corners) = (f.path("top.png"), f.path("top.json"));
    let o = sins(&[
        "render",
        "--pose",
        "0,0,1000,180,0,0",
        "--out",
        s(&out),
        "--corners",
        s(&corners),
    ]);
    ok(&o);
    assert!(stdout(&o).contains("8 marker(s) fully visible (ids 0, 1, 2, 3, 4, 5, 6, 7)"));
    let (w, h, pixels) = read_gray_png(&out);
    assert_eq!((w, h), (640, 480));
    // Backdrop in the corner, white and black on the markers.
    assert_eq!(pixels[0], 60);
    assert!(pixels.contains(&255) && pixels.contains(&0));
    let json = read_json(&corners);
    let markers = json["markers"].as_array().unwrap();
    assert_eq!(json.as_object().unwrap().len(), 1);
    let ids: Vec<u64> = markers.iter().map(|m| m["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [0, 1, 2, 3, 4, 5, 6, 7]);
    for m in markers {
        let c = m["corners"].as_array().unwrap();
        assert_eq!(c.len(), 4);
        assert!(c.iter().all(|p| p.as_array().unwrap().len() == 2));
    }
    // Marker 0 is the top face's top-left one, centred at (−35, 35) mm: roll 180 keeps the
    // target's +x to the right and turns its +y up in the image, so its TL corner (−50, 50)
    // mm lands 400 px · 50 mm / (1000 − 125) mm left of and above the centre (319.5, 239.5).
    let tl = &markers[0]["corners"][0];
    let (x, y) = (tl[0].as_f64().unwrap(), tl[1].as_f64().unwrap());
    assert!((x - (319.5 - 400.0 * 50.0 / 875.0)).abs() < 1e-9, "{x}");
    assert!((y - (239.5 - 400.0 * 50.0 / 875.0)).abs() < 1e-9, "{y}");
}

#[test]
fn effects_follow_the_seed() {
    let f = Fixture::new();
    let run = |name: &str, seed: &str| {
        let out = f.path(name);
        ok(&sins(&[
            "render",
            "--pose",
            "40,-30,800,160,25,15",
            "--supersampling",
            "2",
            "--blur",
            "0.8",
            "--noise",
            "4",
            "--gain",
            "0.9",
            "--offset",
            "5",
            "--gradient",
            "0.3,45",
            "--background",
            "texture",
            "--seed",
            seed,
            "--out",
            s(&out),
        ]));
        std::fs::read(out).unwrap()
    };
    let a = run("a.png", "7");
    assert_eq!(a, run("b.png", "7"));
    assert_ne!(a, run("c.png", "8"));
}

#[test]
fn an_image_file_can_be_the_backdrop() {
    let f = Fixture::new();
    // A 640 × 480 binary PGM of a horizontal ramp.
    let mut pgm = b"P5 640 480 255\n".to_vec();
    pgm.extend((0..480 * 640).map(|k| (k % 640 / 3) as u8));
    let backdrop = f.path("ramp.pgm");
    std::fs::write(&backdrop, pgm).unwrap();
    let out = f.path("over.png");
    ok(&sins(&[
        "render",
        "--pose",
        "0,0,1500,180,0,0",
        "--backdrop-image",
        s(&backdrop),
        "--out",
        s(&out),
    ]));
    let (_, _, pixels) = read_gray_png(&out);
    assert_eq!((pixels[0], pixels[600]), (0, 200));
    // The wrong size is refused, naming the option.
    let small = f.path("small.pgm");
    std::fs::write(&small, b"P5 2 2 255\n\0\0\0\0").unwrap();
    let out = f.path("none.png");
    let args = [
        "render",
        "--pose",
        "0,0,1500,180,0,0",
        "--backdrop-image",
        s(&small),
        "--out",
        s(&out),
    ];
    fails(&args, &out, &["--backdrop-image", "2 × 2", "640 × 480"]);
}

#[test]
fn bad_arguments_are_refused_and_nothing_is_written() {
    let f = Fixture::new();
    let (out, corners) = (f.path("r.png"), f.path("r.json"));
    let bad_camera = f.write("camera.json", "{\"fx\": -1}");
    let not_image = f.write("notes.txt", "hello");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--pose", "1,2,3"],
            vec!["--pose", "six finite numbers"],
        ),
        (
            vec!["--pose", "0,0,1000,nan,0,0"],
            vec!["--pose", "six finite"],
        ),
        (
            vec!["--pose", "0,0,1e20,180,0,0"],
            vec!["--pose", "1e20 mm from the camera", "at most 1e6 mm"],
        ),
        (
            vec!["--pose", "1e300,0,0,0,0,0"],
            vec!["--pose 1e300,0,0,0,0,0:", "1e300 mm from the camera"],
        ),
        (
            vec!["--pose", "0,0,1000,180,1e300,0"],
            vec!["an angle of 1e300°", "±10000°"],
        ),
        (vec!["--blur", "-1"], vec!["--blur", "0 to 20"]),
        (vec!["--noise", "300"], vec!["--noise", "0 to 255"]),
        (vec!["--gain", "20"], vec!["--gain", "0 to 16"]),
        (vec!["--offset", "-400"], vec!["--offset"]),
        (vec!["--gradient", "2"], vec!["--gradient", "0 to 1"]),
        (
            vec!["--gradient", "0.1,2,3"],
            vec!["--gradient", "strength"],
        ),
        (
            vec!["--gradient", "0.1,inf"],
            vec!["--gradient", "-360 to 360"],
        ),
        (
            vec!["--supersampling", "0"],
            vec!["--supersampling", "1 to 16"],
        ),
        (vec!["--quiet-zone", "5"], vec!["--quiet-zone", "0 to 4"]),
        (vec!["--seed", "-1"], vec!["--seed"]),
        (
            vec!["--background", "texture", "--texture-scale", "0"],
            vec!["--texture-scale", "1 to 10000"],
        ),
        (vec!["--camera", s(&bad_camera)], vec!["camera"]),
        (
            vec!["--camera", "/no/such/camera.json"],
            vec!["camera.json"],
        ),
        (
            vec!["--backdrop-image", s(&not_image)],
            vec!["not a PNG or PGM"],
        ),
        (vec!["--corners", s(&out)], vec!["--corners", "--out"]),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["render", "--pose", "0,0,1000,180,0,0"];
        if extra[0] == "--pose" {
            args.truncate(1);
        }
        args.extend(extra.iter().copied());
        args.extend(["--out", s(&out)]);
        if !extra.contains(&"--corners") {
            args.extend(["--corners", s(&corners)]);
        }
        fails(&args, &out, &needles);
        assert!(!corners.exists(), "{args:?} wrote the corners");
    }
    // An output that cannot be written: neither file appears.
    let missing = f.path("no-such-dir/r.png");
    fails(
        &[
            "render",
            "--pose",
            "0,0,1000,180,0,0",
            "--supersampling",
            "1",
            "--corners",
            s(&corners),
            "--out",
            s(&missing),
        ],
        &missing,
        &["no-such-dir"],
    );
    assert!(!corners.exists());
}

#[test]
fn help_has_examples_and_the_pose_convention() {
    let o = sins(&["render", "--help"]);
    ok(&o);
    let text = stdout(&o);
    assert!(text.contains("Examples:\n  sins render --pose"), "{text}");
    assert!(text.contains("p_cam = R*p_target + t"), "{text}");
}
