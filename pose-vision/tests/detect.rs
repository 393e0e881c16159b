//! The detector on rendered frames of the paper's target and on synthetic images: every
//! marker big enough is found with sub-pixel corners, nothing is misread, nothing panics.

#[path = "support/frames.rs"]
mod frames;
#[path = "support/scenes.rs"]
mod scenes;

use frames::{corner_errors, frames};
use nalgebra::Vector2;
use pose_vision::GrayImage;
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::detect::{DetectedMarker, Detector, DetectorParams};
use scenes::pasted;

fn detector() -> Detector {
    Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap()
}

#[test]
fn rendered_frames_give_every_visible_marker_with_sub_pixel_corners() {
    let mut d = detector();
    let mut errors = Vec::new();
    for (r, pose) in frames() {
        let found = d.detect(&r.image);
        assert!(found.len() >= 6, "{} markers found", found.len());
        errors.extend(corner_errors(r, pose, &found, 16.0));
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} corners: mean error {mean:.4} px, max {max:.4} px",
        errors.len()
    );
    assert!(mean < 0.1, "mean corner error {mean} px");
    assert!(max < 0.5, "max corner error {max} px");
}

#[test]
fn without_refinement_the_corners_are_the_contours() {
    let params = DetectorParams {
        refine_corners: false,
        ..DetectorParams::default()
    };
    let mut d = Detector::new(&DICT_4X4_100, params).unwrap();
    let (r, pose) = &frames()[0];
    let errors = corner_errors(r, pose, &d.detect(&r.image), 16.0);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!("unrefined: mean corner error {mean:.4} px");
    assert!((0.2..1.5).contains(&mean), "{mean}");
}

/// OpenCV 5.1's `ArucoDetector(DICT_4X4_100, DetectorParameters()).detectMarkers` on the
/// frames of [`POSES`] (cv2, run once when this test was written): id and corners.
type Cv2Marker = (u32, [[f64; 2]; 4]);
const CV2: [&[Cv2Marker]; 3] = [
    &[
        (
            0,
            [
                [277.0, 193.0],
                [303.0, 193.0],
                [303.0, 219.0],
                [277.0, 219.0],
            ],
        ),
        (
            1,
            [
                [341.0, 193.0],
                [367.0, 193.0],
                [367.0, 219.0],
                [341.0, 219.0],
            ],
        ),
        (
            2,
            [
                [277.0, 257.0],
                [303.0, 257.0],
                [303.0, 283.0],
                [277.0, 283.0],
            ],
        ),
        (
            3,
            [
                [341.0, 257.0],
                [367.0, 257.0],
                [367.0, 283.0],
                [341.0, 283.0],
            ],
        ),
        (
            5,
            [
                [336.0, 155.0],
                [309.0, 156.0],
                [309.0, 145.0],
                [335.0, 145.0],
            ],
        ),
        (
            13,
            [
                [455.0, 225.0],
                [455.0, 251.0],
                [436.0, 251.0],
                [436.0, 225.0],
            ],
        ),
        (
            21,
            [
                [309.0, 112.0],
                [335.0, 112.0],
                [335.0, 131.0],
                [309.0, 131.0],
            ],
        ),
        (
            29,
            [
                [189.0, 251.0],
                [189.0, 225.0],
                [208.0, 225.0],
                [208.0, 251.0],
            ],
        ),
        (
            37,
            [
                [335.0, 364.0],
                [309.0, 364.0],
                [309.0, 345.0],
                [335.0, 345.0],
            ],
        ),
    ],
    &[
        (
            0,
            [
                [308.0, 127.0],
                [335.0, 136.0],
                [324.0, 162.0],
                [297.0, 153.0],
            ],
        ),
        (
            1,
            [
                [373.0, 149.0],
                [402.0, 158.0],
                [391.0, 185.0],
                [363.0, 176.0],
            ],
        ),
        (
            2,
            [
                [281.0, 190.0],
                [309.0, 200.0],
                [298.0, 227.0],
                [270.0, 217.0],
            ],
        ),
        (
            3,
            [
                [347.0, 214.0],
                [376.0, 223.0],
                [365.0, 251.0],
                [336.0, 241.0],
            ],
        ),
        (
            4,
            [
                [423.0, 228.0],
                [433.0, 199.0],
                [448.0, 211.0],
                [437.0, 239.0],
            ],
        ),
        (
            7,
            [
                [283.0, 259.0],
                [312.0, 270.0],
                [310.0, 289.0],
                [282.0, 278.0],
            ],
        ),
        (
            13,
            [
                [487.0, 233.0],
                [477.0, 260.0],
                [452.0, 248.0],
                [463.0, 220.0],
            ],
        ),
        (
            37,
            [
                [299.0, 333.0],
                [272.0, 322.0],
                [279.0, 296.0],
                [307.0, 307.0],
            ],
        ),
    ],
    &[
        (
            0,
            [[292.0, 47.0], [328.0, 52.0], [312.0, 86.0], [276.0, 79.0]],
        ),
        (
            1,
            [[380.0, 60.0], [419.0, 66.0], [404.0, 102.0], [364.0, 95.0]],
        ),
        (
            2,
            [
                [253.0, 126.0],
                [289.0, 134.0],
                [272.0, 170.0],
                [236.0, 162.0],
            ],
        ),
        (
            3,
            [
                [342.0, 145.0],
                [382.0, 153.0],
                [366.0, 192.0],
                [325.0, 183.0],
            ],
        ),
        (
            4,
            [
                [445.0, 138.0],
                [461.0, 97.0],
                [489.0, 125.0],
                [474.0, 164.0],
            ],
        ),
        (
            7,
            [
                [241.0, 201.0],
                [281.0, 212.0],
                [285.0, 250.0],
                [247.0, 240.0],
            ],
        ),
        (
            8,
            [
                [494.0, 267.0],
                [507.0, 231.0],
                [510.0, 251.0],
                [498.0, 286.0],
            ],
        ),
        (
            10,
            [
                [504.0, 306.0],
                [516.0, 272.0],
                [518.0, 289.0],
                [507.0, 320.0],
            ],
        ),
        (
            13,
            [
                [556.0, 162.0],
                [542.0, 201.0],
                [500.0, 181.0],
                [515.0, 142.0],
            ],
        ),
        (
            14,
            [
                [518.0, 347.0],
                [521.0, 360.0],
                [480.0, 368.0],
                [474.0, 355.0],
            ],
        ),
        (
            33,
            [
                [320.0, 316.0],
                [357.0, 328.0],
                [367.0, 341.0],
                [332.0, 330.0],
            ],
        ),
        (
            35,
            [
                [346.0, 348.0],
                [380.0, 359.0],
                [389.0, 370.0],
                [356.0, 359.0],
            ],
        ),
        (
            36,
            [
                [422.0, 407.0],
                [415.0, 397.0],
                [448.0, 370.0],
                [453.0, 382.0],
            ],
        ),
        (
            37,
            [
                [276.0, 325.0],
                [238.0, 312.0],
                [246.0, 270.0],
                [284.0, 281.0],
            ],
        ),
    ],
];

#[test]
fn every_marker_opencv_finds_is_found_with_its_corners() {
    let unrefined = DetectorParams {
        refine_corners: false,
        ..DetectorParams::default()
    };
    let mut raw = Detector::new(&DICT_4X4_100, unrefined).unwrap();
    let mut refined = detector();
    let (mut ours, mut theirs, mut diff) = (Vec::new(), Vec::new(), 0.0f64);
    for ((r, _), cv2) in frames().iter().zip(CV2) {
        let (raw, found) = (raw.detect(&r.image), refined.detect(&r.image));
        for (id, corners) in cv2 {
            let get = |v: &[DetectedMarker]| v.iter().find(|m| m.id == *id).cloned();
            let a = get(&raw).unwrap_or_else(|| panic!("OpenCV's marker {id} missed"));
            let b = get(&found).unwrap();
            for (k, &[x, y]) in corners.iter().enumerate() {
                let c = Vector2::new(x, y);
                // The same contour corners as OpenCV's, up to a pixel of polygon fitting.
                diff = diff.max((a.corners[k] - c).norm());
                if let Some(t) = r.markers.iter().find(|m| m.id == *id) {
                    ours.push((b.corners[k] - t.corners[k]).norm());
                    theirs.push((c - t.corners[k]).norm());
                }
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "vs OpenCV: largest unrefined corner difference {diff:.2} px; mean error on {} corners: \
         ours {:.3} px, OpenCV's {:.3} px",
        ours.len(),
        mean(&ours),
        mean(&theirs)
    );
    assert!(diff <= 1.5, "{diff}");
    assert!(mean(&ours) < 0.25 * mean(&theirs));
}

/// `image` turned `r` quarter turns clockwise on screen.
fn turned(image: &GrayImage, r: usize) -> GrayImage {
    (0..r % 4).fold(image.clone(), |img, _| {
        let n = img.width();
        GrayImage::from_fn(n, n, |x, y| img.get(y, n - 1 - x).unwrap())
    })
}

#[test]
fn all_ids_in_all_rotations_with_corner_zero_at_the_markers_top_left() {
    let mut d = detector();
    let side = 36;
    for id in 0..100 {
        let marker = marker_image(&DICT_4X4_100, id, side, 1)
            .unwrap()
            .with_margin(6, 255);
        for r in 0..4 {
            let image = pasted(&turned(&marker, r), 80, 72, 90, 17, 13);
            let found = d.detect(&image);
            assert_eq!(found.len(), 1, "id {id}, {r} turns: {found:?}");
            assert_eq!(found[0].id, id, "{r} turns");
            // Screen corners of the black square, clockwise from top-left.
            let (lo_x, lo_y) = (17.0 + 6.0 - 0.5, 13.0 + 6.0 - 0.5);
            let (hi_x, hi_y) = (lo_x + side as f64, lo_y + side as f64);
            let screen = [[lo_x, lo_y], [hi_x, lo_y], [hi_x, hi_y], [lo_x, hi_y]];
            for k in 0..4 {
                let e = screen[(k + r) % 4];
                let c = found[0].corners[k];
                assert!(
                    (c - Vector2::new(e[0], e[1])).norm() < 0.05,
                    "id {id}, {r} turns, corner {k}: {c:?} vs {e:?}"
                );
            }
        }
    }
}

#[test]
fn cut_occluded_and_tiny_markers_are_skipped_not_misread() {
    let mut d = detector();
    for id in [0, 17, 42, 99] {
        let marker = marker_image(&DICT_4X4_100, id, 48, 1)
            .unwrap()
            .with_margin(8, 255);
        // A third of the marker outside the image, on each side.
        for (x0, y0) in [(-20, 30), (100, 30), (40, -20), (40, 70)] {
            let image = pasted(&marker, 128, 96, 80, x0, y0);
            assert!(d.detect(&image).is_empty(), "id {id} cut at ({x0}, {y0})");
        }
        // A gray rectangle over a corner of the black frame, or over inner cells only.
        let whole = pasted(&marker, 128, 96, 80, 30, 16);
        for (rx, ry, rw, rh) in [
            (36, 22, 20, 20),
            (60, 50, 30, 30),
            (52, 36, 8, 8),
            (60, 44, 10, 6),
        ] {
            let image = GrayImage::from_fn(128, 96, |x, y| {
                let inside = (rx..rx + rw).contains(&x) && (ry..ry + rh).contains(&y);
                if inside {
                    128
                } else {
                    whole.get(x, y).unwrap()
                }
            });
            let found = d.detect(&image);
            assert!(
                found.iter().all(|m| m.id == id),
                "id {id} occluded at ({rx}, {ry}): {found:?}"
            );
        }
    }
    // A 6-pixel marker (a 20-pixel border) in an 800 × 600 image is below OpenCV's perimeter
    // gate (0.03 × 800 = 24 pixels); in a 100 × 100 image it is found.
    let tiny = marker_image(&DICT_4X4_100, 5, 6, 1)
        .unwrap()
        .with_margin(2, 255);
    assert!(d.detect(&pasted(&tiny, 800, 600, 80, 300, 200)).is_empty());
    assert_eq!(d.detect(&pasted(&tiny, 100, 100, 80, 40, 40)).len(), 1);
}

#[test]
fn no_marker_in_a_thousand_noise_and_texture_images() {
    let mut d = detector();
    let images = scenes::noise_and_texture_images();
    for (k, image) in images.iter().enumerate() {
        let found = d.detect(image);
        assert!(found.is_empty(), "image {k}: {found:?}");
    }
}

#[test]
fn degenerate_images_give_nothing_and_do_not_panic() {
    let mut d = detector();
    for (w, h) in [
        (0, 0),
        (0, 5),
        (5, 0),
        (1, 1),
        (1, 40),
        (40, 1),
        (2, 2),
        (3, 3),
        (7, 5),
    ] {
        for v in [0, 128, 255] {
            assert!(
                d.detect(&GrayImage::filled(w, h, v)).is_empty(),
                "{w} x {h}"
            );
        }
    }
    assert!(d.detect(&GrayImage::filled(640, 480, 0)).is_empty());
    assert!(d.detect(&GrayImage::filled(640, 480, 255)).is_empty());
    let tiny = marker_image(&DICT_4X4_100, 3, 6, 1).unwrap();
    assert!(d.detect(&tiny).is_empty());
    // Strips narrower than the border gate allows a corner in: nothing, whatever their length
    // (a marker's 6-pixel image, cut to 6 columns, too).
    let strip = |w: usize, h: usize| {
        let pixels = (0..w * h).map(|i| ((i * 7919) % 251) as u8).collect();
        GrayImage::from_pixels(w, h, pixels).unwrap()
    };
    assert!(d.detect(&strip(1, 1 << 20)).is_empty());
    assert!(d.detect(&strip(1 << 20, 6)).is_empty());
    let marker = marker_image(&DICT_4X4_100, 3, 8, 1).unwrap();
    let cut: Vec<u8> = (0..8)
        .flat_map(|y| (0..6).map(move |x| (x, y)))
        .map(|(x, y)| marker.get(x, y).unwrap())
        .collect();
    assert!(
        d.detect(&GrayImage::from_pixels(6, 8, cut).unwrap())
            .is_empty()
    );
}

#[test]
fn parameters_out_of_range_are_named() {
    let bad = [
        DetectorParams {
            adaptive_thresh_win_size_min: 2,
            ..DetectorParams::default()
        },
        DetectorParams {
            adaptive_thresh_win_size_max: 1000,
            ..DetectorParams::default()
        },
        DetectorParams {
            adaptive_thresh_win_size_step: 0,
            ..DetectorParams::default()
        },
        DetectorParams {
            error_correction_rate: f64::NAN,
            ..DetectorParams::default()
        },
        DetectorParams {
            max_marker_perimeter_rate: 0.01,
            ..DetectorParams::default()
        },
        DetectorParams {
            perspective_remove_pixel_per_cell: 0,
            ..DetectorParams::default()
        },
        DetectorParams {
            valid_bit_id_threshold: 1.5,
            ..DetectorParams::default()
        },
        DetectorParams {
            min_group_distance: -0.1,
            ..DetectorParams::default()
        },
    ];
    let names = [
        "adaptive_thresh_win_size_min",
        "adaptive_thresh_win_size_max",
        "adaptive_thresh_win_size_step",
        "error_correction_rate",
        "max_marker_perimeter_rate",
        "perspective_remove_pixel_per_cell",
        "valid_bit_id_threshold",
        "min_group_distance",
    ];
    for (p, name) in bad.into_iter().zip(names) {
        let e = Detector::new(&DICT_4X4_100, p).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    let windows: Vec<usize> = DetectorParams::default().window_sizes().collect();
    assert_eq!(windows, [3, 13, 23]);
}
