use super::*;
use crate::aruco::DICT_4X4_100;

/// Looking down the target's axis from `distance` mm above the body centre.
fn from_above(distance: f64) -> Pose {
    Pose::from_rpy_deg(180.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, distance))
}

#[test]
fn corners_are_the_camera_projection_and_edges_sit_there() {
    let camera = Camera::ideal(800.0, 640, 480).unwrap();
    let target = Target::paper();
    let pose = from_above(725.0);
    let params = RenderParams {
        supersampling: 8,
        ..RenderParams::default()
    };
    let out = render(&target, &DICT_4X4_100, &camera, &pose, &params).unwrap();
    let ids: Vec<u32> = out.markers.iter().map(|m| m.id).collect();
    // The top face's 8. The side faces' +v facets face the camera too, but the top face's
    // edge hides their lower corners (15 mm below it) from 600 mm above.
    assert_eq!(ids, [0, 1, 2, 3, 4, 5, 6, 7]);
    for m in &out.markers {
        let marker = target.marker(m.id).unwrap();
        for (uv, c) in m.corners.iter().zip(&marker.corners) {
            assert_eq!(*uv, camera.project(&pose, c).unwrap());
        }
    }
    // The left edge of marker 0's black square, read from the image along the row through
    // its top border cell: x_edge = (last pixel + ½) − Σ darkness over a window.
    let tl = out.markers[0].corners[0];
    let cell = (out.markers[0].corners[1].x - tl.x) / 6.0;
    let row = (tl.y + cell / 2.0).round() as usize;
    let first = tl.x.floor() as usize - 3;
    let last = first + 6;
    let dark: f64 = (first..=last)
        .map(|x| f64::from(255 - out.image.get(x, row).unwrap()) / 255.0)
        .sum();
    let edge = last as f64 + 0.5 - dark;
    assert!((edge - tl.x).abs() < 0.07, "edge {edge} vs corner {}", tl.x);
}

#[test]
fn cells_land_where_the_distorted_projection_puts_them() {
    let distortion = [-0.2, 0.05, 0.001, -0.0005, 0.0];
    let camera = Camera::new(500.0, 500.0, 319.5, 239.5, 640, 480, distortion).unwrap();
    let target = Target::paper();
    let pose = Pose::from_rpy_deg(160.0, 25.0, 15.0, &Vector3::new(40.0, -30.0, 650.0));
    let out = render(
        &target,
        &DICT_4X4_100,
        &camera,
        &pose,
        &RenderParams::default(),
    )
    .unwrap();
    assert!(out.markers.len() >= 6, "{} markers", out.markers.len());
    let mut checked = 0;
    for m in &out.markers {
        let marker = target.marker(m.id).unwrap();
        let [tl, tr, _, bl] = marker.corners;
        let bits = DICT_4X4_100.bits(m.id).unwrap();
        let side_px = (0..4)
            .map(|k| (m.corners[(k + 1) % 4] - m.corners[k]).norm())
            .fold(f64::INFINITY, f64::min);
        if side_px / 6.0 < 3.5 {
            continue; // cells too small for a pixel to lie wholly inside one
        }
        // Every cell centre of the 6 × 6 grid: border black, inner cells their bits.
        for row in 0..6 {
            for col in 0..6 {
                let (a, b) = ((col as f64 + 0.5) / 6.0, (row as f64 + 0.5) / 6.0);
                let p = tl + (tr - tl) * a + (bl - tl) * b;
                let uv = camera.project(&pose, &p).unwrap();
                let px = out
                    .image
                    .get(uv.x.round() as usize, uv.y.round() as usize)
                    .unwrap();
                let inner = (1..5).contains(&row) && (1..5).contains(&col);
                let white = inner && bits.get(row - 1, col - 1);
                assert_eq!(
                    px,
                    if white { 255 } else { 0 },
                    "id {} cell {row},{col}",
                    m.id
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 6 * 36, "{checked} cells checked");
}

#[test]
fn nothing_in_view_gives_the_background() {
    let camera = Camera::ideal(400.0, 64, 48).unwrap();
    // The target 1.5 m behind the camera.
    let pose = Pose::from_rpy_deg(0.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, -1500.0));
    let params = RenderParams {
        supersampling: 1,
        ..RenderParams::default()
    };
    let out = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params).unwrap();
    assert!(out.markers.is_empty());
    assert!(out.image.pixels().iter().all(|&p| p == params.background));
}

#[test]
fn bad_parameters_are_named() {
    let camera = Camera::ideal(400.0, 64, 48).unwrap();
    let run = |camera: &Camera, params: RenderParams| {
        render(
            &Target::paper(),
            &DICT_4X4_100,
            camera,
            &from_above(1500.0),
            &params,
        )
        .unwrap_err()
        .to_string()
    };
    let d = RenderParams::default;
    let texture = |scale_px, contrast| Backdrop::Texture { scale_px, contrast };
    let gradient = |strength, angle_deg| Gradient {
        strength,
        angle_deg,
    };
    let cases = [
        (
            RenderParams {
                supersampling: 0,
                ..d()
            },
            "supersampling",
            "1 to 16",
        ),
        (
            RenderParams {
                quiet_zone_cells: f64::NAN,
                ..d()
            },
            "quiet_zone_cells",
            "0 to 4",
        ),
        (
            RenderParams {
                quiet_zone_cells: 5.0,
                ..d()
            },
            "quiet_zone_cells",
            "0 to 4",
        ),
        (
            RenderParams {
                blur_sigma_px: -0.1,
                ..d()
            },
            "blur_sigma_px",
            "0 to 20",
        ),
        (
            RenderParams {
                blur_sigma_px: f64::INFINITY,
                ..d()
            },
            "blur_sigma_px",
            "0 to 20",
        ),
        (
            RenderParams {
                noise_sigma: 256.0,
                ..d()
            },
            "noise_sigma",
            "0 to 255",
        ),
        (RenderParams { gain: 17.0, ..d() }, "gain", "0 to 16"),
        (
            RenderParams {
                offset: -300.0,
                ..d()
            },
            "offset",
            "-255 to 255",
        ),
        (
            RenderParams {
                gradient: gradient(1.5, 0.0),
                ..d()
            },
            "gradient.strength",
            "0 to 1",
        ),
        (
            RenderParams {
                gradient: gradient(0.5, f64::NAN),
                ..d()
            },
            "gradient.angle_deg",
            "-360",
        ),
        (
            RenderParams {
                backdrop: texture(0.5, 10.0),
                ..d()
            },
            "backdrop.scale_px",
            "1 to 10000",
        ),
        (
            RenderParams {
                backdrop: texture(5.0, 300.0),
                ..d()
            },
            "backdrop.contrast",
            "0 to 255",
        ),
    ];
    for (params, name, range) in cases {
        let e = run(&camera, params);
        assert!(e.contains(name) && e.contains(range), "{e}");
    }
    let small = GrayImage::filled(10, 10, 0);
    let e = run(
        &camera,
        RenderParams {
            backdrop: Backdrop::Image(small),
            ..d()
        },
    );
    assert!(e.contains("backdrop") && e.contains("64 × 48"), "{e}");
    let huge = Camera::new(400.0, 400.0, 0.0, 0.0, 100_000, 100_000, [0.0; 5]).unwrap();
    let e = run(&huge, d());
    assert!(e.contains("camera") && e.contains("67108864 pixels"), "{e}");
}

/// A `w × h` image of the backdrop alone (the target 1.5 m behind the camera).
fn backdrop_only(w: u32, h: u32, params: &RenderParams) -> GrayImage {
    let camera = Camera::new(400.0, 400.0, 0.0, 0.0, w, h, [0.0; 5]).unwrap();
    let pose = Pose::from_rpy_deg(0.0, 0.0, 0.0, &Vector3::new(0.0, 0.0, -1500.0));
    render(&Target::paper(), &DICT_4X4_100, &camera, &pose, params)
        .unwrap()
        .image
}

fn mean_and_std(pixels: &[u8]) -> (f64, f64) {
    let n = pixels.len() as f64;
    let mean = pixels.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = pixels
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean, var.sqrt())
}

#[test]
fn noise_has_its_standard_deviation_and_follows_its_seed() {
    let params = RenderParams {
        supersampling: 1,
        background: 128,
        noise_sigma: 10.0,
        seed: 5,
        ..RenderParams::default()
    };
    let a = backdrop_only(300, 200, &params);
    let (mean, std) = mean_and_std(a.pixels());
    // 60 000 samples: the std's own standard error is 10/√120 000 ≈ 0.03.
    assert!((mean - 128.0).abs() < 0.2, "mean {mean}");
    assert!((std - 10.0).abs() < 0.15, "std {std}");
    assert_eq!(a, backdrop_only(300, 200, &params));
    let b = backdrop_only(300, 200, &RenderParams { seed: 6, ..params });
    assert_ne!(a, b);
}

#[test]
fn the_gradient_is_linear_across_the_image() {
    for angle_deg in [0.0, 90.0, 30.0] {
        let params = RenderParams {
            supersampling: 1,
            background: 100,
            gain: 1.2,
            offset: 5.0,
            gradient: Gradient {
                strength: 0.5,
                angle_deg,
            },
            ..RenderParams::default()
        };
        let (w, h) = (81, 61);
        let img = backdrop_only(w, h, &params);
        let (sin, cos) = f64::to_radians(angle_deg).sin_cos();
        let (cx, cy) = (40.0, 30.0);
        let reach = cos.abs() * cx + sin.abs() * cy;
        for y in 0..h as usize {
            for x in 0..w as usize {
                let s = ((x as f64 - cx) * cos + (y as f64 - cy) * sin) / reach;
                let expected = 100.0 * 1.2 * (1.0 + 0.5 * s) + 5.0;
                let got = f64::from(img.get(x, y).unwrap());
                assert!(
                    (got - expected).abs() <= 0.5 + 1e-9,
                    "{angle_deg}° ({x}, {y})"
                );
            }
        }
    }
}

#[test]
fn a_textured_backdrop_is_clutter_around_the_background_level() {
    let params = RenderParams {
        supersampling: 2,
        background: 120,
        backdrop: Backdrop::Texture {
            scale_px: 20.0,
            contrast: 60.0,
        },
        seed: 9,
        ..RenderParams::default()
    };
    let img = backdrop_only(160, 120, &params);
    let (mean, std) = mean_and_std(img.pixels());
    assert!((mean - 120.0).abs() < 12.0 && std > 15.0, "{mean} {std}");
    assert!(img.pixels().iter().all(|&v| (60..=180).contains(&v)));
    assert_eq!(img, backdrop_only(160, 120, &params));
    assert_ne!(
        img,
        backdrop_only(160, 120, &RenderParams { seed: 10, ..params })
    );
}

#[test]
fn an_image_backdrop_shows_behind_the_target() {
    let photo = GrayImage::from_fn(40, 30, |x, y| (x * 5 + y) as u8);
    let params = RenderParams {
        supersampling: 3,
        backdrop: Backdrop::Image(photo.clone()),
        ..RenderParams::default()
    };
    assert_eq!(backdrop_only(40, 30, &params), photo);
}

#[test]
fn blur_keeps_the_mean() {
    let camera = Camera::ideal(200.0, 160, 120).unwrap();
    let pose = Pose::from_rpy_deg(160.0, 20.0, 10.0, &Vector3::new(0.0, 0.0, 1500.0));
    let image = |blur_sigma_px| {
        let params = RenderParams {
            blur_sigma_px,
            ..RenderParams::default()
        };
        render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params)
            .unwrap()
            .image
    };
    let (sharp, soft) = (image(0.0), image(2.0));
    // The border is all backdrop, so the blur's repeated border pixels change nothing.
    assert!((0..160).all(|x| sharp.get(x, 0) == Some(60) && sharp.get(x, 119) == Some(60)));
    let (m0, s0) = mean_and_std(sharp.pixels());
    let (m1, s1) = mean_and_std(soft.pixels());
    assert!((m0 - m1).abs() < 0.05, "{m0} vs {m1}");
    assert!(s1 < s0, "the blur smooths: std {s0} → {s1}");
}

#[test]
fn a_blurred_edge_crosses_half_way_at_the_true_edge() {
    let camera = Camera::ideal(800.0, 640, 480).unwrap();
    let params = RenderParams {
        supersampling: 8,
        blur_sigma_px: 1.5,
        // Two cells (11 px) of white: the body beyond is 7σ from the edge.
        quiet_zone_cells: 2.0,
        ..RenderParams::default()
    };
    let out = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera,
        &from_above(725.0),
        &params,
    )
    .unwrap();
    let m = &out.markers[0];
    let tl = m.corners[0];
    let cell = (m.corners[1].x - tl.x) / 6.0;
    // Along the row through the top border cell: white quiet zone to the left, black border
    // to the right, a step the separable blur keeps centred on the edge.
    let row = (tl.y + cell / 2.0).round() as usize;
    let level = |x: usize| f64::from(out.image.get(x, row).unwrap());
    let x0 = (tl.x - 6.0) as usize;
    let k = (x0..x0 + 12)
        .find(|&x| level(x) >= 127.5 && level(x + 1) < 127.5)
        .unwrap();
    let crossing = k as f64 + (level(k) - 127.5) / (level(k) - level(k + 1));
    assert!(
        (crossing - tl.x).abs() < 0.1,
        "crossing {crossing} vs edge {}",
        tl.x
    );
}

#[test]
fn a_wedge_side_wall_shows_as_body_against_the_backdrop() {
    // Looking along −y, level with the centroid of the +x facet's wedge's +y side wall
    // (marker 4 on the top face; a one-cell quiet zone): without the wall the ray would pass
    // over the top face and under the facet, seeing the backdrop.
    let centroid = Vector3::new((110.0 + 2.0 * 92.5) / 3.0, 20.0, 125.0 + 35.0 * 0.866 / 3.0);
    let m = nalgebra::Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0);
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(m);
    let eye = centroid + Vector3::new(0.0, 1000.0, 0.0);
    let pose = Pose::new(rotation, -(rotation * eye));
    let camera = Camera::ideal(800.0, 101, 101).unwrap();
    let uv = camera.project(&pose, &centroid).unwrap();
    assert!((uv - Vector2::new(50.0, 50.0)).norm() < 1e-9);
    let out = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera,
        &pose,
        &RenderParams::default(),
    )
    .unwrap();
    assert_eq!(out.image.get(50, 50), Some(RenderParams::default().body));
    // Just above the wall's top, still over the body's outline: the backdrop.
    assert_eq!(
        out.image.get(50, 20),
        Some(RenderParams::default().background)
    );
}

#[test]
fn pixels_outside_the_target_cone_are_what_tracing_gives() {
    // Strong barrel distortion, an oblique view, a textured backdrop: the cone test must not
    // change a single level.
    let camera = Camera::new(
        420.0,
        410.0,
        300.0,
        250.0,
        320,
        240,
        [-0.3, 0.1, 0.001, -0.001, 0.0],
    )
    .unwrap();
    let params = RenderParams {
        supersampling: 2,
        backdrop: Backdrop::Texture {
            scale_px: 9.0,
            contrast: 40.0,
        },
        ..RenderParams::default()
    };
    for (k, pose) in [
        Pose::from_rpy_deg(160.0, 25.0, 15.0, &Vector3::new(150.0, -90.0, 900.0)),
        Pose::from_rpy_deg(200.0, -30.0, 70.0, &Vector3::new(-260.0, 160.0, 700.0)),
        from_above(2500.0),
    ]
    .iter()
    .enumerate()
    {
        let rt = pose.rotation.inverse();
        let origin = -(rt * pose.translation);
        let mut scene = Scene::new(&Target::paper(), &DICT_4X4_100, 1.0).unwrap();
        scene.cull_for(&origin);
        let culled = geometry(&scene, &camera, &origin, &rt, &params, true);
        let traced = geometry(&scene, &camera, &origin, &rt, &params, false);
        assert!(culled == traced, "view {k}");
        // And the test does spare pixels: most of the far view is backdrop.
        let cone = TargetCone::new(&scene, &camera, &origin, &rt);
        let spared = (0..240)
            .flat_map(|j| (0..320).map(move |i| (i, j)))
            .filter(|&(i, j)| cone.misses(i, j))
            .count();
        assert!(spared > 0, "view {k}");
        if k == 2 {
            assert!(spared > 320 * 240 * 3 / 4, "{spared}");
        }
    }
}
