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
use super::farthest::{Measure, Ties, farthest, later};

/// Shortest side of a candidate in contour pixels, whatever the image size (our gate).
pub(crate) const MIN_SIDE_PX: f64 = 5.0;

/// A convex quadrilateral found in a thresholded image.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Candidate {
    /// Corners clockwise on screen (y down), as OpenCV orders them before decoding.
    pub corners: [Vector2<f64>; 4],
    /// Pixels of the border it came from (OpenCV's "perimeter"), in full-image pixels: the
    /// shrunk border's times the decimation factor.
    pub perimeter: usize,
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
    Some(Candidate { corners, perimeter })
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

/// Douglas–Peucker on the closed curve `points` with tolerance `eps`, when it gives exactly
/// four vertices. The curve is first split at two far-apart points (the farthest from the
/// first point, and the farthest from that one), which are vertices of any quadrilateral-like
/// border; the split stops as soon as a fifth vertex appears.
fn approximate_quad(points: &[[i32; 2]], eps: f64) -> Option<[[i32; 2]; 4]> {
    let n = points.len();
    // The last of the farthest points (`max_by_key`'s choice, as this was first written).
    let farthest_from = |from: usize| {
        farthest(points, 0..n, points[from], Measure::Distance, Ties::Last).map_or(from, |f| f.0)
    };
    let a = farthest_from(0);
    let b = farthest_from(a);
    if a == b {
        return None;
    }
    let mut vertices = Vertices::default();
    vertices.push(a)?;
    split(points, a, b, eps, &mut vertices)?;
    vertices.push(b)?;
    split(points, b, a, eps, &mut vertices)?;
    (vertices.len == 4).then(|| std::array::from_fn(|k| points[vertices.at[k]]))
}

/// Douglas–Peucker's vertices so far, on the stack (a `Vec` was an allocation per border): the
/// approximation stops at the fifth.
#[derive(Default)]
struct Vertices {
    at: [usize; 5],
    len: usize,
}

impl Vertices {
    /// Appends `i`; `None`, and nothing kept, beyond five.
    fn push(&mut self, i: usize) -> Option<()> {
        *self.at.get_mut(self.len)? = i;
        self.len += 1;
        Some(())
    }
}

/// The vertices Douglas–Peucker keeps strictly between `from` and `to` (cyclically), in order,
/// appended to `out`; `None` once `out` would exceed four.
fn split(points: &[[i32; 2]], from: usize, to: usize, eps: f64, out: &mut Vertices) -> Option<()> {
    let n = points.len();
    let len = (to + n - from) % n;
    if len < 2 {
        return Some(());
    }
    let (p, q) = (points[from], points[to]);
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    // The farthest point from the chord's line by its exact integer cross product (the
    // distance times the chord's length, a constant), or from its end when the chord has no
    // length; the first of equally far points. One square root and division for that point
    // only. The points strictly between the ends run cyclically: to the curve's end, then on
    // from its start.
    let measure = if dx == 0 && dy == 0 {
        Measure::Distance
    } else {
        Measure::Line { dx, dy }
    };
    let end = from + len;
    let first = farthest(points, from + 1..end.min(n), p, measure, Ties::First);
    let wrapped = farthest(points, 0..end.saturating_sub(n), p, measure, Ties::First);
    let (best, best_m) = later(first, wrapped, Ties::First).unwrap_or((from, 0));
    let best_d = match measure {
        Measure::Line { .. } => {
            let norm2 = i64::from(dx).pow(2) + i64::from(dy).pow(2);
            best_m as f64 / (norm2 as f64).sqrt()
        }
        Measure::Distance => (best_m as f64).sqrt(),
    };
    if best_d <= eps {
        return Some(());
    }
    split(points, from, best, eps, out)?;
    if out.len >= 4 {
        return None;
    }
    out.push(best)?;
    split(points, best, to, eps, out)
}

#[cfg(test)]
mod tests {
    use super::*;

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
