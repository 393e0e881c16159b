use super::*;
use approx::assert_relative_eq;

#[test]
fn paper_target_has_40_markers_with_ids_0_to_39() {
    let t = Target::paper();
    assert_eq!(t.markers().len(), 40);
    for (i, m) in t.markers().iter().enumerate() {
        assert_eq!(m.id, i as u32);
        assert_eq!(m.face, Face::PAPER[i / 8]);
        assert_eq!(m.tilted, i % 8 >= 4);
    }
    assert_eq!(t.object_points().len(), 160);
    assert_eq!(t.object_points()[4 * 7 + 2], t.markers()[7].corners[2]);
    assert_eq!(t.marker(39).map(|m| m.id), Some(39));
    assert!(t.marker(40).is_none());
}

#[test]
fn every_marker_is_a_30_mm_square_in_opencv_order() {
    for m in Target::paper().markers() {
        let [tl, tr, br, bl] = m.corners;
        for (a, b) in [(tl, tr), (tr, br), (br, bl), (bl, tl)] {
            assert_relative_eq!((b - a).norm(), 30.0, epsilon = 1e-12);
        }
        assert_relative_eq!((tr - tl).dot(&(bl - tl)), 0.0, epsilon = 1e-10);
        assert_relative_eq!((tr - br).dot(&(bl - br)), 0.0, epsilon = 1e-10);
        assert_relative_eq!((br - tl).norm(), 30.0 * 2f64.sqrt(), epsilon = 1e-12);
        // OpenCV's order: (TR−TL)×(BL−TL) = −s²·n, into the marker.
        assert_relative_eq!(
            (tr - tl).cross(&(bl - tl)),
            -m.normal * 900.0,
            epsilon = 1e-9
        );
        assert_relative_eq!(m.normal.norm(), 1.0, epsilon = 1e-15);
        assert_relative_eq!((tl + br) / 2.0, m.centre, epsilon = 1e-12);
    }
}

#[test]
fn tilted_normals_are_60_degrees_from_their_face_and_face_outward() {
    let t = Target::paper();
    for m in t.markers() {
        let face_n = m.face.frame()[2];
        let angle = m.normal.dot(&face_n).clamp(-1.0, 1.0).acos().to_degrees();
        let expected = if m.tilted { 60.0 } else { 0.0 };
        assert_relative_eq!(angle, expected, epsilon = 1e-6);
        // Outward: the normal points away from the body centre.
        assert!(m.normal.dot(&m.centre) > 0.0, "marker {}", m.id);
        // On or outside the body: no corner strictly inside the box.
        let h = t.half_extents();
        for c in m.corners {
            let inside = (0..3).all(|i| c[i].abs() < h[i] - 1e-9);
            assert!(!inside, "marker {} corner {c:?} inside the body", m.id);
        }
    }
}

#[test]
fn each_face_shows_two_non_parallel_planes() {
    let t = Target::paper();
    for (fi, face) in Face::PAPER.iter().enumerate() {
        let ms: Vec<_> = t.markers().iter().filter(|m| m.face == *face).collect();
        assert_eq!(ms.len(), 8);
        let planes: std::collections::BTreeSet<_> = ms.iter().map(|m| m.plane_id).collect();
        assert_eq!(planes.len(), 5, "face {fi}");
        let (a, b) = (ms[0].normal, ms[4].normal);
        assert!(a.dot(&b).abs() < 0.9);
    }
}

#[test]
fn paper_layout_positions() {
    let t = Target::paper();
    // Top face, first planar marker: top-left of the 2×2 grid, 70 mm pitch.
    assert_relative_eq!(
        t.markers()[0].centre,
        Vector3::new(-35.0, 35.0, 125.0),
        epsilon = 1e-12
    );
    // Top face, +x facet: outer edge 15 mm in from x = 125, 26 mm high.
    let m = &t.markers()[4];
    let low = (m.corners[2] + m.corners[3]) / 2.0;
    assert_relative_eq!(low, Vector3::new(110.0, 0.0, 125.0), epsilon = 1e-12);
    assert_relative_eq!(
        m.corners[0].z - 125.0,
        30.0 * 60f64.to_radians().sin(),
        epsilon = 1e-12
    );
    // +x face sits at x = 125, the ±y faces at y = ±117.
    assert_relative_eq!(t.markers()[8].centre.x, 125.0);
    assert_relative_eq!(t.markers()[16].centre.y, 117.0);
}

#[test]
fn builder_rejects_bad_designs() {
    let cases: Vec<(TargetBuilder, &str)> = vec![
        (
            TargetBuilder {
                tilt_deg: 90.0,
                ..Default::default()
            },
            "tilt",
        ),
        (
            TargetBuilder {
                marker_mm: -1.0,
                ..Default::default()
            },
            "marker size",
        ),
        (
            TargetBuilder {
                body_mm: [250.0, f64::NAN, 250.0],
                ..Default::default()
            },
            "body",
        ),
        (
            TargetBuilder {
                tilted_per_face: 5,
                ..Default::default()
            },
            "at most 4",
        ),
        (
            TargetBuilder {
                faces: vec![],
                ..Default::default()
            },
            "no markers",
        ),
        (
            TargetBuilder {
                faces: vec![Face::PosZ, Face::PosZ],
                ..Default::default()
            },
            "twice",
        ),
        (
            TargetBuilder {
                first_id: 70,
                ..Default::default()
            },
            "DICT_4X4_100",
        ),
        (
            TargetBuilder {
                faces: Face::PAPER
                    .to_vec()
                    .into_iter()
                    .chain([Face::NegZ])
                    .collect(),
                first_id: 55,
                ..Default::default()
            },
            "exceed",
        ),
        (
            TargetBuilder {
                planar_pitch_mm: 20.0,
                ..Default::default()
            },
            "overlap",
        ),
        (
            TargetBuilder {
                planar_pitch_mm: 250.0,
                ..Default::default()
            },
            "does not fit",
        ),
        (
            TargetBuilder {
                edge_margin_mm: 55.0,
                ..Default::default()
            },
            "facet",
        ),
    ];
    for (b, needle) in cases {
        let err = b.build().unwrap_err().to_string();
        assert!(err.contains(needle), "{b:?}: {err}");
    }
    // A legal alternative: 6 faces, one planar marker each, no facets.
    let t = TargetBuilder {
        faces: Face::PAPER.into_iter().chain([Face::NegZ]).collect(),
        planar_grid: 1,
        tilted_per_face: 0,
        first_id: 10,
        ..Default::default()
    }
    .build()
    .unwrap();
    assert_eq!(t.markers().len(), 6);
    assert_eq!(t.markers()[5].id, 15);
    assert_eq!(TargetBuilder::default().build().unwrap(), Target::paper());
}

#[test]
fn json_export_lists_markers() {
    let v: serde_json::Value = serde_json::from_str(&Target::paper().to_json().unwrap()).unwrap();
    assert_eq!(v["dictionary"], "DICT_4X4_100");
    let ms = v["markers"].as_array().unwrap();
    assert_eq!(ms.len(), 40);
    assert_eq!(ms[9]["id"], 9);
    assert_eq!(ms[9]["face"], "+x");
    for (m, face) in ms.iter().step_by(8).zip(Face::PAPER) {
        assert_eq!(m["face"], face.label());
    }
    assert_eq!(ms[9]["corners"].as_array().unwrap().len(), 4);
    assert_eq!(ms[9]["corners"][0].as_array().unwrap().len(), 3);
    assert_eq!(ms[9]["normal"].as_array().unwrap().len(), 3);
}

#[test]
fn builder_json_reads_the_geometry_and_keeps_the_paper_faces() {
    let partial: TargetBuilder = serde_json::from_str(r#"{"marker_mm": 25}"#).unwrap();
    let expected = TargetBuilder {
        marker_mm: 25.0,
        ..Default::default()
    };
    assert_eq!(partial, expected);
    let written = serde_json::to_string(&expected).unwrap();
    assert!(!written.contains("faces") && !written.contains("first_id"));
    assert_eq!(
        serde_json::from_str::<TargetBuilder>(&written).unwrap(),
        expected
    );
    let unknown = serde_json::from_str::<TargetBuilder>(r#"{"faces": []}"#).unwrap_err();
    assert!(unknown.to_string().contains("unknown field `faces`"));
}

#[test]
fn scaling_multiplies_every_length_and_keeps_the_layout() {
    let design = TargetBuilder::default();
    let scaled = design.scaled(1.003);
    assert_eq!(
        (scaled.tilt_deg, scaled.planar_grid, scaled.tilted_per_face),
        (design.tilt_deg, design.planar_grid, design.tilted_per_face)
    );
    for (a, b) in design
        .build()
        .unwrap()
        .markers()
        .iter()
        .zip(scaled.build().unwrap().markers())
    {
        for (p, q) in a.corners.iter().zip(&b.corners) {
            assert_relative_eq!(p * 1.003, *q, epsilon = 1e-12);
        }
    }
}
