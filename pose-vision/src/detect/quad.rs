//! From a border to a marker candidate: OpenCV's geometric gates (perimeter, a convex
//! four-vertex Douglas–Peucker approximation, corner spacing, distance to the image border)
//! and its corner order.
//!
//! A border traced on a shrunk image (the decimated mode) is approximated and its corners
//! spaced in the shrunk image's pixels; its perimeter, corners and distance to the border are
//! then those of the full image, so the size gates keep their meaning and the candidates of
//! both modes are grouped and read alike. Its corners are moved out by `(factor − 1) / 2`
//! pixels, so that they sit half a full pixel inside the edge, as a full-resolution contour's
//! do (the shrunk contour runs half a shrunk pixel, `factor / 2` full pixels, inside it):
//! without that the cells are read off by up to a pixel, enough to misread small markers.

use nalgebra::Vector2;

use super::decimate::to_full;
use super::farthest::{Measure, farthest, later};

/// Shortest side of a candidate in contour pixels, whatever the image size (our gate).
pub(crate) const MIN_SIDE_PX: f64 = 5.0;

/// The least Douglas–Peucker tolerance for a border traced on a shrunk image, in its pixels.
/// OpenCV's tolerance, 3 % of the border, is under a pixel for a border of fewer than 34
/// pixels; on an image shrunk by 2 that is a marker of up to some 17 px at full resolution, or
/// 24 px at 45° (a diagonal border has a pixel per √2 of its length), whose corners the
/// shrinking has rounded off by about a shrunk pixel, so the approximation kept
/// five or six vertices and the marker was never a candidate (at 45° to the image axes, 18–22
/// px markers were missed; 1.25 px is the least tolerance that made them quadrilaterals).
/// Full-resolution borders keep OpenCV's tolerance, so the default mode is unchanged.
const MIN_SHRUNK_TOLERANCE_PX: f64 = 1.25;

/// Shrunk borders shorter than this (shapes under 6 px a side) keep OpenCV's tolerance: 1.25
/// px is a fifth of their side, enough to make quadrilaterals of blobs whose reads then fail
/// and send them to the second look at full resolution (with every border, the bench frame's
/// detection went 0.42 → 0.54 ms; from 24 pixels up it stays at 0.42 ms, and the markers of
/// 18 px and more are found as with every border).
const MIN_SHRUNK_TOLERANCE_BORDER: usize = 24;

/// A convex quadrilateral found in a thresholded image.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Candidate {
    /// Corners clockwise on screen (y down), as OpenCV orders them before decoding.
    pub corners: [Vector2<f64>; 4],
    /// The length of its outline, as OpenCV measures it to sort and group candidates (the sum
    /// of its sides in `f32`, in full-image pixels). Not the border's pixel count, which the
    /// perimeter gate uses: a jagged border has more pixels than a straight one around the
    /// same square, so sorting by that count read a noisy inner border of a marker's frame
    /// before its outer one, and the marker's corners came out half a cell inside.
    pub perimeter: f32,
}

/// OpenCV's `MarkerCandidateTree::perimeter` of clockwise corners: `f32` sides summed from
/// side 0 → 1 on, so that candidates sort and tie as OpenCV's do.
fn outline(corners: &[Vector2<f64>; 4]) -> f32 {
    (0..4)
        .map(|k| {
            let d = corners[k].cast::<f32>() - corners[(k + 1) % 4].cast::<f32>();
            (d.x * d.x + d.y * d.y).sqrt()
        })
        .sum()
}

/// The thresholds of the gates, in full-image pixels, for one image size.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gates {
    /// Fewest border pixels.
    pub min_perimeter: usize,
    /// Most border pixels.
    pub max_perimeter: usize,
    /// Douglas–Peucker tolerance per border pixel.
    pub approx_rate: f64,
    /// Shortest side per border pixel.
    pub min_corner_distance_rate: f64,
    /// Closest a corner may be to the image edge, pixels.
    pub min_distance_to_border: f64,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// The decimation factor of the image the borders are traced on (1: the image itself).
    pub factor: usize,
}

/// The candidate a border makes, or `None` when a gate refuses it: the border's pixels are
/// coordinates in a zone of the traced image whose pixel (0, 0) is the image's `origin`.
pub(crate) fn candidate(
    border: &[[i32; 2]],
    origin: [usize; 2],
    gates: &Gates,
) -> Option<Candidate> {
    let n = border.len();
    let perimeter = n * gates.factor;
    if perimeter < gates.min_perimeter || perimeter > gates.max_perimeter {
        return None;
    }
    let eps = n as f64 * gates.approx_rate;
    let eps = if gates.factor > 1 && n >= MIN_SHRUNK_TOLERANCE_BORDER {
        eps.max(MIN_SHRUNK_TOLERANCE_PX)
    } else {
        eps
    };
    let quad = approximate_quad(border, eps)?;
    // The zone's shapes are the image's, shifted: the gates before the border's are the same.
    let at = |p: i32, o: usize| f64::from(p) + o as f64;
    let corners = quad.map(|p| Vector2::new(at(p[0], origin[0]), at(p[1], origin[1])));
    if !is_convex(&corners) {
        return None;
    }
    // OpenCV's gate, and ours: at least a pixel per cell (the contour's corners are pixel
    // centres, so a 6-pixel square has sides of 5). On small images OpenCV's perimeter gate
    // lets through quadrilaterals of a pixel or two a side, whose "cells" are read from noise.
    // A shrunk contour is held to the same full-image length (its corners are then found again
    // at full resolution), but to at least 2 of its own pixels: below that a blob has no shape.
    let min_side = (n as f64 * gates.min_corner_distance_rate)
        .max((MIN_SIDE_PX / gates.factor as f64).max(2.0));
    let shortest = (0..4)
        .map(|k| (corners[k] - corners[(k + 1) % 4]).norm_squared())
        .fold(f64::INFINITY, f64::min);
    if shortest < min_side * min_side {
        return None;
    }
    let corners = corners.map(|c| c.map(|u| to_full(u, gates.factor)));
    let d = gates.min_distance_to_border;
    let (xmax, ymax) = (gates.width as f64 - 1.0 - d, gates.height as f64 - 1.0 - d);
    if corners
        .iter()
        .any(|c| c.x < d || c.y < d || c.x > xmax || c.y > ymax)
    {
        return None;
    }
    let corners = clockwise(corners);
    let corners = if gates.factor > 1 {
        grown(&corners, 0.5 * (gates.factor as f64 - 1.0))?
    } else {
        corners
    };
    Some(Candidate {
        perimeter: outline(&corners),
        corners,
    })
}

/// The quadrilateral (clockwise on screen) whose sides are `delta` outside `c`'s, or `None`
/// for a corner sharper than 18°, which would move out too far to be a marker's.
fn grown(c: &[Vector2<f64>; 4], delta: f64) -> Option<[Vector2<f64>; 4]> {
    // Outward unit normal of side k → k + 1 for clockwise corners (y down).
    let normal = |k: usize| {
        let d = (c[(k + 1) % 4] - c[k]).normalize();
        Vector2::new(d.y, -d.x)
    };
    let mut out = *c;
    for (k, corner) in out.iter_mut().enumerate() {
        let (n1, n2) = (normal((k + 3) % 4), normal(k));
        // The point `delta` from both offset sides: δ (n₁ + n₂) / (1 + n₁·n₂).
        let denominator = 1.0 + n1.dot(&n2);
        if denominator < 0.05 {
            return None;
        }
        *corner += (n1 + n2) * (delta / denominator);
    }
    Some(out)
}

/// OpenCV's corner order: if the turn 0 → 1 → 2 is counter-clockwise on screen, corners 1
/// and 3 swap, so every candidate runs clockwise (y down).
fn clockwise(mut c: [Vector2<f64>; 4]) -> [Vector2<f64>; 4] {
    let (d1, d2) = (c[1] - c[0], c[2] - c[0]);
    if d1.x * d2.y - d1.y * d2.x < 0.0 {
        c.swap(1, 3);
    }
    c
}

/// Whether the quadrilateral turns the same way, strictly, at every corner.
fn is_convex(c: &[Vector2<f64>; 4]) -> bool {
    let turn = |k: usize| {
        let (a, b, p) = (c[k], c[(k + 1) % 4], c[(k + 2) % 4]);
        let (u, v) = (b - a, p - b);
        u.x * v.y - u.y * v.x
    };
    let t = [turn(0), turn(1), turn(2), turn(3)];
    t.iter().all(|&x| x > 0.0) || t.iter().all(|&x| x < 0.0)
}

/// OpenCV's `approxPolyDP(points, eps, closed = true)` (imgproc's `approxPolyDP_`), when it
/// gives exactly four vertices: those, in the order OpenCV returns them.
///
/// Its steps, each as OpenCV takes them, because ties and rounding decide which border pixels
/// become a candidate's corners:
/// 1. three rounds of "the farthest point from the last one", from point 0, scanning on
///    cyclically from the last one (the first of equally far points); the curve is split at
///    the last two, `b` and `c`, unless all of it lies within `eps` of `b`;
/// 2. Douglas–Peucker on `b → c` and `c → b`: a part is split at its point farthest from the
///    chord's line (the first of ties) unless `max² ≤ eps²·|chord|²` in `f64`; a chord of no
///    length is never split;
/// 3. the vertices written from `b` on in curve order, then one pass that drops a vertex lying
///    within `eps/√2` of the line through its neighbours, between them, when that line is
///    neither horizontal nor vertical.
///
/// That pass removes at most every other vertex, so no more than nine vertices can end as
/// four: the split stops at the tenth.
fn approximate_quad(points: &[[i32; 2]], eps: f64) -> Option<[[i32; 2]; 4]> {
    if points.is_empty() {
        return None;
    }
    let eps2 = eps * eps;
    // Step 1: from point 0, three times the farthest point from the last one; only the last
    // round's distance is compared with `eps`, as OpenCV does.
    let (mut b, mut c, mut distance) = (0, 0, 0);
    for _ in 0..3 {
        b = c;
        let (far, d) = farthest_after(points, b, points.len() - 1, points[b], Measure::Distance)?;
        if d == 0 {
            // Every point is `b`'s pixel.
            return None;
        }
        (c, distance) = (far, d);
    }
    if distance as f64 <= eps2 {
        return None;
    }
    let mut vertices = Vertices::default();
    vertices.push(points[b])?;
    split(points, b, c, eps2, &mut vertices)?;
    vertices.push(points[c])?;
    split(points, c, b, eps2, &mut vertices)?;
    let kept = remove_straight_vertices(&mut vertices.at[..vertices.len], eps2);
    (kept == 4).then(|| std::array::from_fn(|k| vertices.at[k]))
}

/// The farthest from `origin` by `measure` of the `count` points that follow point `from` of
/// the closed curve `points` (cyclically, `count` below the curve's length): its index and
/// measure, the first of equally far points in that order; `None` when `count` is 0.
fn farthest_after(
    points: &[[i32; 2]],
    from: usize,
    count: usize,
    origin: [i32; 2],
    measure: Measure,
) -> Option<(usize, i64)> {
    let (n, end) = (points.len(), from + 1 + count);
    let on = farthest(points, from + 1..end.min(n), origin, measure);
    let wrapped = farthest(points, 0..end.saturating_sub(n), origin, measure);
    later(on, wrapped)
}

/// The most vertices Douglas–Peucker may find for the approximation to end with four (the
/// last pass removes at most every other one).
const MAX_VERTICES: usize = 9;

/// Douglas–Peucker's vertices so far, on the stack (a `Vec` was an allocation per border).
#[derive(Default)]
struct Vertices {
    at: [[i32; 2]; MAX_VERTICES],
    len: usize,
}

impl Vertices {
    /// Appends `p`; `None`, and nothing kept, beyond [`MAX_VERTICES`].
    fn push(&mut self, p: [i32; 2]) -> Option<()> {
        *self.at.get_mut(self.len)? = p;
        self.len += 1;
        Some(())
    }
}

/// The vertices Douglas–Peucker keeps strictly between `from` and `to` (cyclically), in order,
/// appended to `out`; `None` once `out` would exceed [`MAX_VERTICES`].
fn split(points: &[[i32; 2]], from: usize, to: usize, eps2: f64, out: &mut Vertices) -> Option<()> {
    let n = points.len();
    let len = (to + n - from) % n;
    let (p, q) = (points[from], points[to]);
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    // A chord of no length measures every point at 0: OpenCV keeps it whole.
    if len < 2 || (dx == 0 && dy == 0) {
        return Some(());
    }
    // The points strictly between the ends, cyclically; the cross products are exact
    // integers, as OpenCV's doubles are.
    let (best, best_m) = farthest_after(points, from, len - 1, p, Measure::Line { dx, dy })?;
    let (dx, dy) = (f64::from(dx), f64::from(dy));
    let best_m = best_m as f64;
    if best_m * best_m <= eps2 * (dx * dx + dy * dy) {
        return Some(());
    }
    split(points, from, best, eps2, out)?;
    out.push(points[best])?;
    split(points, best, to, eps2, out)
}

/// OpenCV's last pass over the closed approximation `v` (in place): from the last vertex on,
/// a vertex within `eps/√2` of the line through its neighbours (`dist² ≤ ½·eps²·|chord|²`),
/// between them, on a chord neither horizontal nor vertical, is dropped and the next one
/// skipped. Returns how many vertices are left, in `v`'s first places.
fn remove_straight_vertices(v: &mut [[i32; 2]], eps2: f64) -> usize {
    let count = v.len();
    if count == 0 {
        return 0;
    }
    let next = |i: usize| if i + 1 >= count { 0 } else { i + 1 };
    let mut left = count;
    let mut read = count - 1;
    let mut start = v[read];
    read = next(read);
    let mut write = read;
    let mut pt = v[read];
    read = next(read);
    let mut i = 0;
    while i < count && left > 2 {
        let end = v[read];
        read = next(read);
        let (dx, dy) = (f64::from(end[0] - start[0]), f64::from(end[1] - start[1]));
        let (rx, ry) = (pt[0] - start[0], pt[1] - start[1]);
        let dist = (f64::from(rx) * dy - f64::from(ry) * dx).abs();
        let ahead =
            i64::from(rx) * i64::from(end[0] - pt[0]) + i64::from(ry) * i64::from(end[1] - pt[1]);
        if dist * dist <= 0.5 * eps2 * (dx * dx + dy * dy) && dx != 0.0 && dy != 0.0 && ahead >= 0 {
            left -= 1;
            start = end;
            v[write] = end;
            write = next(write);
            pt = v[read];
            read = next(read);
            i += 2;
        } else {
            start = pt;
            v[write] = pt;
            write = next(write);
            pt = end;
            i += 1;
        }
    }
    left
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::DICT_4X4_100;
    use crate::detect::contour::BorderFollower;
    use crate::detect::region::Region;
    use crate::detect::threshold::Thresholder;
    use crate::render::{RenderParams, render};
    use crate::{Camera, Pose, Target};
    use nalgebra::Vector3;

    /// The borders OpenCV's gates would approximate (19 to 2 560 pixels) on four rendered
    /// 640 × 480 frames of the paper's target (the last one noisy), at the default windows, in
    /// the order the border follower finds them.
    fn rendered_borders() -> Vec<Vec<[i32; 2]>> {
        let camera = Camera::bench_640x480();
        let poses = [
            (170.0, 12.0, 20.0, [30.0, -20.0, 900.0]),
            (160.0, -20.0, 40.0, [-50.0, 20.0, 1200.0]),
            (180.0, 30.0, -10.0, [0.0, 0.0, 700.0]),
            (150.0, 35.0, 60.0, [80.0, 40.0, 1500.0]),
        ];
        let mut borders = Vec::new();
        for (k, (r, p, y, t)) in poses.into_iter().enumerate() {
            let pose = Pose::from_rpy_deg(r, p, y, &Vector3::from(t));
            let params = RenderParams {
                noise_sigma: if k == 3 {
                    6.0
                } else {
                    RenderParams::default().noise_sigma
                },
                ..RenderParams::default()
            };
            let image = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params)
                .unwrap()
                .image;
            let (w, h) = (image.width(), image.height());
            let mut binary = vec![0u8; (w + 2) * (h + 2)];
            let whole = Region::whole(w, h);
            Thresholder::default().threshold(&image, &whole, &[3, 13, 23], 7, &mut binary);
            BorderFollower::default().for_each_border(&mut binary, w, h, 3, |_, border| {
                if (19..=2560).contains(&border.len()) {
                    borders.push(border.to_vec());
                }
            });
        }
        borders
    }

    /// OpenCV's `approxPolyDP(contour, 0.03·n, closed)` on those borders, as cv2 4.14 and 5.1
    /// both return it (`quad_opencv.txt`: the place of each border it approximates by four
    /// vertices, and the vertices in its order). Ours gives the same four vertices in the same
    /// order on all of them but two of the 845, and no quadrilateral where OpenCV gives none
    /// but one. The two differ in cv2 from OpenCV's published `approxPolyDP_` (which ours
    /// follows, and agrees with there): border 368, a non-convex quadrilateral in cv2 and five
    /// vertices in the published algorithm; border 500, a thin shape traced there and back,
    /// five vertices in cv2 and four here. The function it replaced (two rounds of the
    /// farthest point, no last pass) differed on 22 of them.
    #[test]
    fn four_vertex_approximations_are_opencvs() {
        let mut expected = std::collections::HashMap::new();
        for line in include_str!("quad_opencv.txt").lines() {
            let v: Vec<i32> = line.split(' ').map(|t| t.parse().unwrap()).collect();
            let quad: [[i32; 2]; 4] = std::array::from_fn(|k| [v[1 + 2 * k], v[2 + 2 * k]]);
            expected.insert(v[0] as usize, quad);
        }
        let borders = rendered_borders();
        assert_eq!(borders.len(), 845);
        let differing: Vec<usize> = borders
            .iter()
            .enumerate()
            .filter(|(i, b)| approximate_quad(b, b.len() as f64 * 0.03) != expected.get(i).copied())
            .map(|(i, _)| i)
            .collect();
        assert_eq!(differing, [368, 500]);
    }

    /// The pixels of the outline of an axis-aligned square, clockwise on screen from (x0, y0).
    fn square(x0: i32, y0: i32, side: i32) -> Vec<[i32; 2]> {
        let mut p = Vec::new();
        p.extend((0..side).map(|k| [x0 + k, y0]));
        p.extend((0..side).map(|k| [x0 + side, y0 + k]));
        p.extend((0..side).map(|k| [x0 + side - k, y0 + side]));
        p.extend((0..side).map(|k| [x0, y0 + side - k]));
        p
    }

    #[test]
    fn a_square_outline_gives_its_four_corners() {
        let pts = square(10, 20, 30);
        let q = approximate_quad(&pts, pts.len() as f64 * 0.03).unwrap();
        let mut q = q.to_vec();
        q.sort_unstable();
        assert_eq!(q, [[10, 20], [10, 50], [40, 20], [40, 50]]);
    }

    #[test]
    fn a_triangle_and_a_circle_are_not_quadrilaterals() {
        let mut tri = Vec::new();
        tri.extend((0..40).map(|k| [k, 0]));
        tri.extend((0..40).map(|k| [40 - k, k]));
        tri.extend((0..40).map(|k| [0, 40 - k]));
        assert!(approximate_quad(&tri, tri.len() as f64 * 0.03).is_none());
        let circle: Vec<[i32; 2]> = (0..200)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 200.0;
                [
                    (50.0 * a.cos()).round() as i32,
                    (50.0 * a.sin()).round() as i32,
                ]
            })
            .collect();
        assert!(approximate_quad(&circle, circle.len() as f64 * 0.03).is_none());
    }

    #[test]
    fn a_grown_quadrilateral_has_its_sides_moved_out() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let square = [v(0.0, 0.0), v(10.0, 0.0), v(10.0, 10.0), v(0.0, 10.0)];
        let g = grown(&square, 0.5).unwrap();
        let expected = [v(-0.5, -0.5), v(10.5, -0.5), v(10.5, 10.5), v(-0.5, 10.5)];
        for (a, b) in g.iter().zip(expected) {
            assert!((a - b).norm() < 1e-12, "{a:?} vs {b:?}");
        }
        // A slanted side stays parallel to itself, `delta` out.
        let quad = [v(0.0, 0.0), v(12.0, 2.0), v(10.0, 11.0), v(-1.0, 9.0)];
        let g = grown(&quad, 0.5).unwrap();
        let d = (quad[1] - quad[0]).normalize();
        let out = Vector2::new(d.y, -d.x);
        for p in [g[0], g[1]] {
            assert!(((p - quad[0]).dot(&out) - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn corners_come_out_clockwise_on_screen() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let ccw = [v(0.0, 0.0), v(0.0, 10.0), v(10.0, 10.0), v(10.0, 0.0)];
        let c = clockwise(ccw);
        assert_eq!(c, [v(0.0, 0.0), v(10.0, 0.0), v(10.0, 10.0), v(0.0, 10.0)]);
        assert_eq!(clockwise(c), c);
        assert!(is_convex(&c));
        assert!(!is_convex(&[
            v(0.0, 0.0),
            v(10.0, 10.0),
            v(10.0, 0.0),
            v(0.0, 10.0)
        ]));
    }
}
