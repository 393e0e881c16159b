//! Every id of the dictionary, in all four rotations, seen through perspective warps, with
//! its true corners: a reference independent of the renderer. Each marker image (OpenCV's
//! bits, from `marker_image`) is mapped onto a quadrilateral by the homography of its four
//! corners and sampled 4 × 4 per pixel, so the true corners are the quadrilateral's vertices
//! exactly.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use pose_vision::GrayImage;
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::detect::Detector;

/// Marker side in the marker image (px) and its white margin (px).
const SIDE: usize = 36;
const MARGIN: usize = 6;
/// Canvas size and its gray background.
const CANVAS: (usize, usize) = (128, 112);
const BACKGROUND: u8 = 90;

/// The homography taking `from[k]` to `to[k]` (k = 0..4), by the direct linear transform with
/// h₃₃ = 1.
fn homography(from: &[Vector2<f64>; 4], to: &[Vector2<f64>; 4]) -> Matrix3<f64> {
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for k in 0..4 {
        let (u, v, x, y) = (from[k].x, from[k].y, to[k].x, to[k].y);
        let rows = [
            [u, v, 1.0, 0.0, 0.0, 0.0, -u * x, -v * x],
            [0.0, 0.0, 0.0, u, v, 1.0, -u * y, -v * y],
        ];
        for (r, (row, rhs)) in rows.iter().zip([x, y]).enumerate() {
            for (c, &value) in row.iter().enumerate() {
                a[(2 * k + r, c)] = value;
            }
            b[2 * k + r] = rhs;
        }
    }
    let h = a.lu().solve(&b).expect("four points in general position");
    Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0)
}

fn apply(h: &Matrix3<f64>, p: Vector2<f64>) -> Vector2<f64> {
    let q = h * Vector3::new(p.x, p.y, 1.0);
    Vector2::new(q.x / q.z, q.y / q.z)
}

/// Marker `id` mapped so that its black square's corners, clockwise from its top-left, land
/// on `quad` of the canvas; anti-aliased by 4 × 4 samples per pixel.
#[allow(dead_code)] // Not every test file that includes this module uses it.
pub fn view(id: u32, quad: &[Vector2<f64>; 4]) -> GrayImage {
    let marker = marker_image(&DICT_4X4_100, id, SIDE, 1)
        .unwrap()
        .with_margin(MARGIN, 255);
    warped(&marker, quad)
}

/// The marker image (with its margin) mapped so that the black square's corners, clockwise
/// from the marker's top-left, land on `quad`; anti-aliased by 4 × 4 samples per pixel.
fn warped(marker: &GrayImage, quad: &[Vector2<f64>; 4]) -> GrayImage {
    // The black square's corners in the marker image, pixel-centre coordinates.
    let (lo, hi) = (MARGIN as f64 - 0.5, (MARGIN + SIDE) as f64 - 0.5);
    let square = [
        Vector2::new(lo, lo),
        Vector2::new(hi, lo),
        Vector2::new(hi, hi),
        Vector2::new(lo, hi),
    ];
    let back = homography(quad, &square);
    GrayImage::from_fn(CANVAS.0, CANVAS.1, |x, y| {
        let mut sum = 0u32;
        for sy in 0..4 {
            for sx in 0..4 {
                let offset = |s: usize| (s as f64 - 1.5) / 4.0;
                let p = apply(
                    &back,
                    Vector2::new(x as f64 + offset(sx), y as f64 + offset(sy)),
                );
                let (u, v) = ((p.x + 0.5).floor(), (p.y + 0.5).floor());
                let inside = u >= 0.0 && v >= 0.0;
                let value = if inside {
                    marker.get(u as usize, v as usize).unwrap_or(BACKGROUND)
                } else {
                    BACKGROUND
                };
                sum += u32::from(value);
            }
        }
        ((sum + 8) / 16) as u8
    })
}

/// Convex views of the marker: foreshortened to either side, tilted, and one seen steeply.
fn quads() -> Vec<[Vector2<f64>; 4]> {
    let q = |p: [[f64; 2]; 4]| p.map(|[x, y]| Vector2::new(x, y));
    vec![
        q([[22.0, 20.0], [96.0, 28.0], [100.0, 92.0], [18.0, 86.0]]),
        q([[30.0, 16.0], [104.0, 22.0], [86.0, 96.0], [24.0, 84.0]]),
        q([[40.0, 12.0], [110.0, 40.0], [84.0, 100.0], [14.0, 70.0]]),
        q([[26.0, 30.0], [102.0, 18.0], [108.0, 98.0], [32.0, 78.0]]),
    ]
}

/// The corner errors of `detector` on all 100 ids in all 4 rotations through each of
/// [`quads`], after checking that each view gives exactly its marker.
pub fn corner_errors_through_warps(detector: &mut Detector) -> Vec<f64> {
    let mut errors = Vec::new();
    for id in 0..100 {
        let marker = marker_image(&DICT_4X4_100, id, SIDE, 1)
            .unwrap()
            .with_margin(MARGIN, 255);
        for quad in quads() {
            for r in 0..4 {
                // The marker's corner k goes to the quadrilateral's vertex k + r: the marker
                // turned r quarter turns on screen.
                let turned: [Vector2<f64>; 4] = std::array::from_fn(|k| quad[(k + r) % 4]);
                let found = detector.detect(&warped(&marker, &turned));
                assert_eq!(
                    found.len(),
                    1,
                    "id {id}, quad {quad:?}, {r} turns: {found:?}"
                );
                assert_eq!(found[0].id, id, "quad {quad:?}, {r} turns");
                errors.extend((0..4).map(|k| (found[0].corners[k] - turned[k]).norm()));
            }
        }
    }
    errors
}
