//! The decimated mode (`DetectorParams::decimation`, OpenCV's "Aruco3" idea): thresholds and
//! contours on the image shrunk by 2, bits and sub-pixel corners at full resolution. Scored
//! by the same references as the default mode: rendered frames of the paper's target, every id
//! through perspective warps, and the noise and texture images.

#[path = "support/frames.rs"]
mod frames;
#[path = "support/scenes.rs"]
mod scenes;
#[path = "support/warp.rs"]
mod warp;

use pose_vision::GrayImage;
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::detect::{Detector, DetectorParams};

fn decimated(factor: usize) -> Detector {
    let params = DetectorParams {
        decimation: factor,
        ..DetectorParams::default()
    };
    Detector::new(&DICT_4X4_100, params).unwrap()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The shortest side of the rendered markers that must be found: 12 shrunk pixels (the
/// default mode's tests ask for 16 px; a 16–20 px marker seen at a slant, 8–10 shrunk pixels
/// across, may be skipped).
const MIN_SIDE: f64 = 24.0;

#[test]
fn rendered_frames_give_every_visible_marker_with_sub_pixel_corners() {
    let mut d = decimated(2);
    let mut errors = Vec::new();
    for (r, pose) in frames::frames() {
        let found = d.detect(&r.image);
        assert!(found.len() >= 6, "{} markers found", found.len());
        errors.extend(frames::corner_errors(r, pose, &found, MIN_SIDE));
    }
    let max = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "decimated by 2: {} corners, mean error {:.4} px, max {max:.4} px",
        errors.len(),
        mean(&errors)
    );
    assert!(
        mean(&errors) < 0.1,
        "mean corner error {} px",
        mean(&errors)
    );
    assert!(max < 0.5, "max corner error {max} px");
}

#[test]
fn rendered_frames_give_the_default_modes_markers() {
    // Every marker of the three frames, the small and slanted ones too: until the shrunk
    // borders got their least Douglas–Peucker tolerance (module `quad`), a 13.7 px marker of
    // the steepest frame was found by the default mode only.
    let mut default = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let mut d = decimated(2);
    for (k, (r, _)) in frames::frames().iter().enumerate() {
        let ids = |found: Vec<pose_vision::detect::DetectedMarker>| {
            found.into_iter().map(|m| m.id).collect::<Vec<_>>()
        };
        let (by_default, by_decimated) = (ids(default.detect(&r.image)), ids(d.detect(&r.image)));
        assert_eq!(by_decimated, by_default, "frame {k}");
    }
}

#[test]
fn all_ids_in_all_rotations_through_a_perspective_warp() {
    let errors = warp::corner_errors_through_warps(&mut decimated(2));
    let worst = errors.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "decimated by 2: {} corners, mean error {:.3} px, largest {worst:.3} px",
        errors.len(),
        mean(&errors)
    );
    assert!(mean(&errors) < 0.1, "mean corner error {}", mean(&errors));
    assert!(worst < 0.5, "largest corner error {worst}");
}

#[test]
fn no_marker_in_a_thousand_noise_and_texture_images() {
    let mut d = decimated(2);
    for (k, image) in scenes::noise_and_texture_images().iter().enumerate() {
        let found = d.detect(image);
        assert!(found.is_empty(), "image {k}: {found:?}");
    }
}

/// The markers of `side` px that `detector` reads right, and the views: every id, pasted at
/// both parities of its position against the 2 × 2 blocks, after checking that no view gives
/// another marker.
fn recall_at(detector: &mut Detector, side: usize) -> (usize, usize) {
    let (mut found_right, mut views) = (0, 0);
    for id in 0..100 {
        let marker = marker_image(&DICT_4X4_100, id, side, 1)
            .unwrap()
            .with_margin(side / 3, 255);
        for offset in 0..2 {
            let image = scenes::pasted(&marker, 160, 120, 80, 61 + offset, 47 + offset);
            let found = detector.detect(&image);
            assert!(
                found.iter().all(|m| m.id == id),
                "{side} px id {id}: {found:?}"
            );
            found_right += found.len();
            views += 1;
        }
    }
    (found_right, views)
}

#[test]
fn small_markers_are_found_as_by_the_default_mode_never_misread() {
    // The reference is the default mode on the same images: the decimated mode's second look
    // traces a small candidate's crop as the default mode traces the whole image.
    let mut default = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let mut d = decimated(2);
    for (lo, hi) in [(6, 9), (10, 17), (18, 31), (32, 40)] {
        let (mut by_default, mut by_decimated, mut views) = (0, 0, 0);
        for side in lo..=hi {
            let (right, n) = recall_at(&mut d, side);
            let (reference, _) = recall_at(&mut default, side);
            // Each size on its own, from 9 px (4 shrunk pixels) on: under that the shrunk
            // contour of the marker or of its margin may not be a candidate at all.
            if side >= 9 {
                assert!(
                    right >= reference,
                    "{side} px: {right} against {reference} of {n}"
                );
            }
            (by_default, by_decimated, views) =
                (by_default + reference, by_decimated + right, views + n);
        }
        let percent = |k: usize| 100.0 * k as f64 / views as f64;
        eprintln!(
            "{lo}-{hi} px: decimated by 2 {:.1} %, default {:.1} % of {views}",
            percent(by_decimated),
            percent(by_default)
        );
        if lo >= 18 {
            assert_eq!(by_decimated, views, "{lo}-{hi} px");
        }
    }
}

#[test]
fn images_smaller_than_the_factor_give_nothing() {
    for factor in [2, 3, 8] {
        let mut d = decimated(factor);
        for (w, h) in [(0, 0), (1, 1), (1, 40), (40, 1), (7, 5), (9, 9)] {
            for v in [0, 128, 255] {
                assert!(
                    d.detect(&GrayImage::filled(w, h, v)).is_empty(),
                    "{w} x {h}"
                );
            }
        }
    }
}

#[test]
fn the_factor_is_one_by_default_and_at_most_eight() {
    assert_eq!(DetectorParams::default().decimation, 1);
    for bad in [0, 9] {
        let params = DetectorParams {
            decimation: bad,
            ..DetectorParams::default()
        };
        let e = Detector::new(&DICT_4X4_100, params)
            .unwrap_err()
            .to_string();
        assert!(e.contains("decimation"), "{e}");
    }
}

#[test]
fn small_markers_turned_in_the_image_are_read_as_by_the_default_mode() {
    // Markers of 18–24 px at every 5° from upright to 85°, at sub-pixel shifts: the shrunk
    // contour of a turned marker has its corners rounded off by the shrinking.
    let mut d = decimated(2);
    let mut default = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let (mut read, mut read_by_default, mut views) = (0, 0, 0);
    for side in [18.0, 20.0, 22.0, 24.0] {
        for degrees in (0..18).map(|k| 5.0 * f64::from(k)) {
            for id in (0..100).step_by(7) {
                let shift = 0.37 * f64::from(id) % 2.0;
                let (s, c) = f64::to_radians(degrees).sin_cos();
                let half = 0.5 * side;
                let quad =
                    [[-half, -half], [half, -half], [half, half], [-half, half]].map(|[x, y]| {
                        let (u, v) = (c * x - s * y, s * x + c * y);
                        nalgebra::Vector2::new(63.0 + shift + u, 55.0 + 0.7 * shift + v)
                    });
                let image = warp::view(id, &quad);
                let found = d.detect(&image);
                let by_default = default.detect(&image).len();
                let at = format!("{side} px, {degrees}°, id {id}");
                assert!(found.iter().all(|m| m.id == id), "{at}: {found:?}");
                assert!(found.len() >= by_default, "{at}: missed");
                if let Some(m) = found.first() {
                    let worst = (0..4)
                        .map(|k| (m.corners[k] - quad[k]).norm())
                        .fold(0.0, f64::max);
                    assert!(worst < 0.25, "{at}: a corner {worst} px off");
                }
                (read, read_by_default, views) =
                    (read + found.len(), read_by_default + by_default, views + 1);
            }
        }
    }
    eprintln!("turned 18-24 px: decimated by 2 read {read}, default {read_by_default} of {views}");
    // One view is missed by both modes: 18 px at 85°, id 0.
    assert!(read + 1 >= views, "{read} of {views}");
}
