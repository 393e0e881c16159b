//! `sins target` on real files: the visibility table over distance and focal length, its JSON
//! contract, the verdicts against closed forms (a marker of side s at distance d head-on spans
//! s·f/d px), and bad parameters refused with the option named and nothing written.

mod common;
use common::{Fixture, fails_with, ok, read_json, s, sins, stdout};

/// A 640×480 camera file with fx = fy = `f` and the principal point at the centre.
fn camera_file(fx: &Fixture, f: f64) -> std::path::PathBuf {
    fx.write(
        &format!("camera-{f}.json"),
        &format!(
            r#"{{"fx": {f}, "fy": {f}, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
                "distortion": [0, 0, 0, 0, 0]}}"#
        ),
    )
}

/// The cells of a table row (columns are two spaces or more apart).
fn cells(line: &str) -> Vec<String> {
    line.split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(str::to_owned)
        .collect()
}

#[test]
fn default_sweep_is_a_table_over_distance_and_focal_length() {
    let f = Fixture::new();
    let json = f.path("vis.json");
    let export = f.path("target.json");
    let o = sins(&[
        "target",
        "--visibility",
        "--json",
        s(&json),
        "--export",
        s(&export),
    ]);
    ok(&o);
    let text = stdout(&o);
    let lines: Vec<&str> = text.lines().collect();
    let table = lines
        .iter()
        .position(|l| l.starts_with("fewest distinct planes"))
        .expect("the planes table");
    assert_eq!(
        cells(lines[table + 1]),
        ["fx 300", "fx 400", "fx 600", "fx 800", "fx 1000", "fx 1500"]
    );
    for (row, d) in lines[table + 2..table + 5]
        .iter()
        .zip(["1000", "2000", "3000"])
    {
        let row = cells(row);
        assert_eq!(row.len(), 7, "{row:?}");
        assert_eq!(row[0], format!("{d} mm"));
        assert!(
            row[1..]
                .iter()
                .all(|c| c.ends_with('✓') || c.contains("✗ (")),
            "{row:?}"
        );
    }
    // The scenario's camera (fx = 400) at 3 m: 30·400/3000 = 4.0 px < 0.03·640/4 = 4.8 px;
    // at 1 m head on, a 60° facet's 30·cos 60°·400/1000 = 6.0 px is at the cell gate's edge.
    assert!(lines.contains(&"fx 400: fails at every distance swept"));
    assert!(lines.contains(&"fx 600: holds at 1000 mm; fails at 2000, 3000 mm"));
    assert!(lines.contains(
        &"  3000 mm: nothing is detected from any direction: too small for the perimeter gate: \
          a 30 mm marker head-on spans 30·400/3000 = 4.0 px a side, under 0.03 × 640 / 4 = 4.8 px"
    ));
    assert!(text.contains("cameras: the scenario's (640×480, fx = fy = 400 px"));

    let v = read_json(&json);
    let n = 1 + 18 * 72;
    assert_eq!(v["directions"], n);
    assert_eq!(v["views"], 6 * 3 * n);
    assert_eq!(v["min_visible_markers"], 0);
    assert_eq!(v["min_distinct_planes"], 0);
    assert_eq!(v["claim_holds"], false);
    let cams = v["cameras"].as_array().expect("cameras");
    assert_eq!(cams.len(), 6);
    let fx: Vec<f64> = cams
        .iter()
        .map(|c| c["camera"]["fx"].as_f64().unwrap())
        .collect();
    assert_eq!(fx, [300.0, 400.0, 600.0, 800.0, 1000.0, 1500.0]);
    for c in cams {
        assert_eq!(c["camera"]["cx"], 319.5);
        assert_eq!(c["camera"]["width"], 640);
        for cell in c["cells"].as_array().unwrap() {
            for key in [
                "min_visible_markers",
                "min_distinct_planes",
                "failing_directions",
            ] {
                assert!(cell[key].is_u64(), "{key}");
            }
            assert!(cell["worst"].is_array());
        }
    }
    // The long focal lengths hold at 1 m; fx = 300 at 2 m sees nothing: no marker comes nearer
    // than 2000 − 212 mm, where 30·300/1788 = 5.0 px is under the cell gate's 6 px.
    for c in &cams[4..] {
        assert_eq!(c["cells"][0]["claim_holds"], true);
    }
    assert_eq!(cams[5]["claim_holds"], true);
    assert_eq!(cams[0]["cells"][1]["max_visible_markers"], 0);
    assert_eq!(cams[0]["cells"][1]["failing_directions"], n);
    let t = read_json(&export);
    assert_eq!(t["markers"].as_array().expect("markers").len(), 40);
}

#[test]
fn a_camera_file_is_swept_alone_and_keeps_the_contract_fields() {
    let f = Fixture::new();
    let json = f.path("vis.json");
    // A long lens keeps every marker large: the claim holds at every distance.
    let long = camera_file(&f, 1500.0);
    ok(&sins(&[
        "target",
        "--visibility",
        "--camera",
        s(&long),
        "--json",
        s(&json),
    ]));
    let v = read_json(&json);
    assert_eq!(v["cameras"].as_array().unwrap().len(), 1);
    assert_eq!(v["claim_holds"], true);
    assert!(v["min_distinct_planes"].as_u64().unwrap() >= 2);
    assert!(v["min_visible_markers"].as_u64().unwrap() >= 2);
    for key in ["min_visible_markers_at", "min_distinct_planes_at"] {
        for field in ["fx_px", "angle_from_axis_deg", "azimuth_deg", "distance_mm"] {
            assert!(v[key][field].is_number(), "{key}.{field}");
        }
    }
    // The scenario's lens at 3 m: nothing, and the report says so rather than passing.
    let wide = camera_file(&f, 400.0);
    let o = sins(&[
        "target",
        "--visibility",
        "--camera",
        s(&wide),
        "--distances",
        "3000",
        "--json",
        s(&json),
    ]);
    ok(&o);
    let v = read_json(&json);
    assert_eq!(v["min_visible_markers"], 0);
    assert_eq!(v["min_distinct_planes"], 0);
    assert_eq!(v["claim_holds"], false);
    assert!(stdout(&o).contains("fx 400: fails at every distance swept"));
}

#[test]
fn help_states_the_defaults() {
    let o = sins(&["target", "--help"]);
    ok(&o);
    let help = stdout(&o);
    for needle in [
        "[default: 80]",
        "[default: 1]",
        "[default: 5]",
        "[default: 1000,2000,3000]",
        "[default: 300,400,600,800,1000,1500]",
        "0.03 x the image",
        "3 px from the border",
        "4 px per cell",
    ] {
        assert!(help.contains(needle), "--help lacks {needle:?}");
    }
    assert!(!help.contains("paper's 640x480"));
}

#[test]
fn bad_parameters_are_refused_naming_the_option_with_nothing_written() {
    let f = Fixture::new();
    let json = f.path("vis.json");
    let cases: [(&str, &str); 14] = [
        ("--focal-lengths", ""),
        ("--focal-lengths", "0"),
        ("--focal-lengths", "-440"),
        ("--focal-lengths", "nan"),
        ("--focal-lengths", "440,inf"),
        ("--focal-lengths", "440,,600"),
        ("--focal-lengths", "440,wide"),
        ("--step-deg", "-5"),
        ("--step-deg", "NaN"),
        ("--step-deg", "0.1"),
        ("--distances", ""),
        ("--distances", "1000,-1"),
        ("--max-view-angle-deg", "95"),
        ("--min-cell-px", "nan"),
    ];
    for (option, value) in cases {
        let args = ["target", "--visibility", option, value, "--json", s(&json)];
        fails_with(1, &args, &json, &[option]);
    }
    // A camera file and focal lengths contradict each other: a command-line error.
    let cam = camera_file(&f, 440.0);
    let args = [
        "target",
        "--visibility",
        "--camera",
        s(&cam),
        "--focal-lengths",
        "440",
        "--json",
        s(&json),
    ];
    fails_with(2, &args, &json, &["--focal-lengths", "--camera"]);
}

#[test]
fn svg_sheets_one_per_face_every_id_once() {
    let f = Fixture::new();
    let dir = f.path("sheets/new");
    let o = sins(&["target", "--svg", s(&dir)]);
    ok(&o);
    assert!(stdout(&o).contains("wrote 5 face sheets"), "{}", stdout(&o));
    let names = [
        "face-0-pos-z.svg",
        "face-1-pos-x.svg",
        "face-2-pos-y.svg",
        "face-3-neg-x.svg",
        "face-4-neg-y.svg",
    ];
    let mut ids = Vec::new();
    for name in names {
        let svg = std::fs::read_to_string(dir.join(name)).expect("the sheet exists");
        assert!(svg.starts_with("<?xml"), "{name}");
        assert!(svg.contains(r#"viewBox="0 0 "#), "{name}");
        assert!(svg.trim_end().ends_with("</svg>"), "{name}");
        for part in svg.split(r#"class="marker-id" data-id=""#).skip(1) {
            ids.push(part.split('"').next().unwrap().parse::<u32>().unwrap());
        }
    }
    ids.sort_unstable();
    assert_eq!(ids, (0..40).collect::<Vec<u32>>());
    // The side faces are 234 or 250 mm wide and 250 mm high, plus 25 mm margins.
    let side = std::fs::read_to_string(dir.join("face-1-pos-x.svg")).unwrap();
    assert!(side.contains(r#"width="284mm" height="300mm""#));
}

#[test]
fn svg_into_a_file_is_refused() {
    let f = Fixture::new();
    let file = f.write("taken", "not a directory");
    let o = sins(&["target", "--svg", s(&file)]);
    assert_eq!(o.status.code(), Some(1));
    let err = common::stderr(&o);
    assert!(
        err.contains("--svg") && err.contains("is not a directory"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a directory");
}
