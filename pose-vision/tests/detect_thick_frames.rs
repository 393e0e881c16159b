//! Large markers with thick frames in noise, the case where a frame gives two candidates of
//! nearly one size: its outer border, and the border of the dark band inside it that the
//! adaptive threshold leaves (the band's middle is as dark as its window's mean, so it is not
//! "dark"). Noise makes that inner border jagged, so it has more pixels than the straight
//! outer one, though it encloses less. Candidates must be sorted by their outlines, as
//! OpenCV sorts them: sorted by pixel count, the inner border was read first and the marker
//! reported about half a cell inside its true corners (17 of 3084 markers in the scenes of
//! `benches/reference/cv_warped_scenes.py` came out 7–11 px off; cv2 reads them through the
//! outer border).

use nalgebra::{Rotation2, Vector2};
use pose_vision::GrayImage;
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::detect::{Detector, DetectorParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Marker `id`, `side` px across without a quiet zone, turned by `degrees` about the centre
/// of a 320 × 240 image of gray 80 with pixel noise of `sd` gray levels; 4 × 4 samples per
/// pixel. Returns the image and the true corners (TL, TR, BR, BL of the marker).
fn view(id: u32, side: f64, degrees: f64, sd: f64, seed: u64) -> (GrayImage, [Vector2<f64>; 4]) {
    const CELLS: usize = 6;
    let bits = marker_image(&DICT_4X4_100, id, CELLS, 1).unwrap();
    let centre = Vector2::new(160.0, 120.0);
    let turn = Rotation2::new(degrees.to_radians());
    let back = turn.inverse();
    let half = side / 2.0;
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(x, y)| centre + turn * Vector2::new(x * half, y * half));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sd).unwrap();
    let image = GrayImage::from_fn(320, 240, |x, y| {
        let mut sum = 0.0;
        for s in 0..16 {
            let offset = Vector2::new(f64::from(s % 4) - 1.5, f64::from(s / 4) - 1.5) / 4.0;
            let p = Vector2::new(x as f64, y as f64) + offset;
            // Marker coordinates in cells, 0 to 6 across.
            let m = (back * (p - centre) + Vector2::new(half, half)) * (CELLS as f64 / side);
            let inside = (0.0..CELLS as f64).contains(&m.x) && (0.0..CELLS as f64).contains(&m.y);
            sum += if inside {
                let cell = bits.get(m.x as usize, m.y as usize).unwrap_or(0);
                if cell > 127 { 200.0 } else { 8.0 }
            } else {
                80.0
            };
        }
        (sum / 16.0 + noise.sample(&mut rng))
            .round()
            .clamp(0.0, 255.0) as u8
    });
    (image, corners)
}

#[test]
fn a_thick_frame_is_read_through_its_outer_border() {
    for decimation in [1, 2] {
        let params = DetectorParams {
            decimation,
            ..DetectorParams::default()
        };
        let mut detector = Detector::new(&DICT_4X4_100, params).unwrap();
        let mut worst: f64 = 0.0;
        let mut views = 0;
        for (k, side) in [104.0, 118.0, 132.0].into_iter().enumerate() {
            for degrees in [8.0, 21.0, 33.0, 41.0] {
                for seed in 0..3 {
                    let id = (7 + 13 * k as u32 + seed as u32) % 100;
                    let (image, truth) = view(id, side, degrees, 6.0, seed);
                    let found = detector.detect(&image);
                    let at =
                        format!("{side} px at {degrees}°, seed {seed}, decimation {decimation}");
                    assert_eq!(found.len(), 1, "{at}: {found:?}");
                    assert_eq!(found[0].id, id, "{at}");
                    for (c, t) in found[0].corners.iter().zip(&truth) {
                        worst = worst.max((c - t).norm());
                    }
                    views += 1;
                }
            }
        }
        assert_eq!(views, 36);
        assert!(
            worst < 0.5,
            "decimation {decimation}: worst corner error {worst} px"
        );
    }
}
