//! The geometry of the trajectories: segment paths (lines and circular arcs, parametrised by
//! path length) and the four path shapes that take a diagonal plane's P1–P5 in turn.
//!
//! # The shapes
//! Every shape starts at P1, visits P2–P5 once each, and returns to P1, so that consecutive
//! trajectories join at P1 (the centre of all four planes) without a jump. Its five stops are
//! [`PathShape::stops`]; segment `i` runs from stop `i` to stop `i + 1` (the last back to P1).
//!
//! | shape | stops | segments |
//! |---|---|---|
//! | [`PoseCycle`](PathShape::PoseCycle) | P1 P5 P4 P3 P2 | straight: the standard's pose cycle |
//! | [`Diagonals`](PathShape::Diagonals) | P1 P2 P4 P3 P5 | straight: both diagonals end to end through P1 (the standard's linear path), joined by the edge P4–P3 |
//! | [`Circle`](PathShape::Circle) | P1 P2 P3 P4 P5 | out along a radius, arcs round P1 through P2 → P5, back along a radius |
//! | [`CircleReversed`](PathShape::CircleReversed) | P1 P3 P2 P5 P4 | its mirror image (`t → −t` in the plane's coordinates, see [`TestPlane`]): round the other way; the two together bulge out on all four sides of the plane |
//!
//! # The arcs, and why they are not one circle about P1
//! P2–P5 lie on the circle of radius `0.4·L` about P1 (`L` the box diagonal), but that circle
//! never fits in its plane: P2–P5 sit at 80 % of the plane's half-widths `(h_s, h_t)` along
//! both axes, so the radius is `0.8·√(h_s² + h_t²)`, at least 1.13 times the smaller half-width.
//! On the paper's box its arcs would leave the workspace by 336 mm across the 610 mm width of
//! the planes through the y edges, and by 71–78 mm on the other two planes. The paper's robot
//! covered exactly its 1140 × 610 × 945 mm workspace, so each arc between two neighbouring
//! points is the arc of the circle about P1 where that stays in the box and, where it would
//! not, the flatter arc through the same two points whose apex just touches the box face. The
//! arc's centre is on the perpendicular bisector of its chord, on the far side of P1; its apex
//! is the point of the arc farthest out, since the chord is parallel to a box edge and the arc
//! is less than a semicircle.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::iso9283::{TestPlane, TestPoint};

/// A segment's path in space, parametrised by path length `s ∈ [0, length]` (mm): a straight
/// line or a circular arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPath {
    curve: Curve,
    length: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Curve {
    /// `start + s·direction`.
    Line {
        start: Vector3<f64>,
        /// Unit vector from start to end.
        direction: Vector3<f64>,
    },
    /// `centre + radius·(cos θ·e1 + sin θ·e2)`, `θ = s/radius`, less than π at the end.
    Arc {
        centre: Vector3<f64>,
        radius: f64,
        /// Unit vector from the centre to the start.
        e1: Vector3<f64>,
        /// Unit vector perpendicular to `e1` in the arc's plane, towards the direction of travel.
        e2: Vector3<f64>,
    },
}

impl SegmentPath {
    /// The straight line from `start` to `end` (distinct points).
    fn line(start: Vector3<f64>, end: Vector3<f64>) -> Self {
        let length = (end - start).norm();
        SegmentPath {
            curve: Curve::Line {
                start,
                direction: (end - start) / length,
            },
            length,
        }
    }

    /// Path length (mm).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Curvature `1/radius` (1/mm): 0 on a line.
    pub fn curvature(&self) -> f64 {
        match self.curve {
            Curve::Line { .. } => 0.0,
            Curve::Arc { radius, .. } => 1.0 / radius,
        }
    }

    /// The point (mm, base frame) and the unit tangent `dp/ds` at path length `s`, clamped to
    /// the segment.
    pub fn at(&self, s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let s = s.clamp(0.0, self.length);
        match self.curve {
            Curve::Line { start, direction } => (start + direction * s, direction),
            Curve::Arc {
                centre,
                radius,
                e1,
                e2,
            } => {
                let (sin, cos) = (s / radius).sin_cos();
                (centre + (e1 * cos + e2 * sin) * radius, e2 * cos - e1 * sin)
            }
        }
    }

    /// The point at path length `s` (mm), clamped to the segment.
    pub fn point(&self, s: f64) -> Vector3<f64> {
        self.at(s).0
    }

    /// The arc from one outer test point to a neighbour (they share a plane coordinate), as
    /// described in the [module docs](self).
    fn arc(plane: &TestPlane, from: TestPoint, to: TestPoint) -> Self {
        let centre = plane.point(TestPoint::P1);
        let (a, b) = (plane.point(from), plane.point(to));
        let mid = (a + b) / 2.0;
        let d = (mid - centre).norm();
        let out = (mid - centre) / d;
        // The plane's extent from P1 in the direction `out` (the support function of the
        // rectangle, exact since `out` is along one of its axes).
        let [hu, hv] = plane.half_edges();
        let extent = out.dot(&hu).abs() + out.dot(&hv).abs();
        let about_p1 = (a - centre).norm();
        let sagitta = (about_p1 - d).min(extent - d);
        let half_chord = (b - a).norm() / 2.0;
        let radius = (half_chord * half_chord + sagitta * sagitta) / (2.0 * sagitta);
        let arc_centre = mid + out * (sagitta - radius);
        let e1 = (a - arc_centre) / radius;
        let to_b = b - arc_centre;
        let e2 = (to_b - e1 * to_b.dot(&e1)).normalize();
        let sweep = 2.0 * half_chord.atan2(radius - sagitta);
        SegmentPath {
            curve: Curve::Arc {
                centre: arc_centre,
                radius,
                e1,
                e2,
            },
            length: radius * sweep,
        }
    }
}

/// One move of a trajectory: from one stop to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The stop it leaves.
    pub from: TestPoint,
    /// The stop it ends at.
    pub to: TestPoint,
    /// Its path.
    pub path: SegmentPath,
}

/// How a trajectory goes round a plane's five points (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathShape {
    /// P1 → P5 → P4 → P3 → P2 → P1 on straight lines: the standard's pose cycle.
    PoseCycle,
    /// P1 → P2 → P4 → P3 → P5 → P1 on straight lines: both diagonals end to end.
    Diagonals,
    /// P1 → P2, arcs round P1 through P3, P4 to P5, then back to P1.
    Circle,
    /// P1 → P3, arcs round P1 through P2, P5 to P4, then back to P1: [`Circle`](Self::Circle)
    /// mirrored, so the other way round, and between them the arcs bulge out on all four sides.
    CircleReversed,
}

impl PathShape {
    /// The four shapes, in the order the run takes them.
    pub const ALL: [PathShape; 4] = [
        PathShape::PoseCycle,
        PathShape::Diagonals,
        PathShape::Circle,
        PathShape::CircleReversed,
    ];

    /// The five stops in order: always P1 first, then P2–P5 in some order.
    pub fn stops(self) -> [TestPoint; 5] {
        use TestPoint::*;
        match self {
            PathShape::PoseCycle => [P1, P5, P4, P3, P2],
            PathShape::Diagonals => [P1, P2, P4, P3, P5],
            PathShape::Circle => [P1, P2, P3, P4, P5],
            PathShape::CircleReversed => [P1, P3, P2, P5, P4],
        }
    }

    /// The five segments on `plane`: segment `i` from stop `i` to stop `i + 1`, the last back
    /// to P1. Moves between two outer points are arcs for the circle shapes, lines otherwise.
    ///
    /// ```
    /// use pose_vision::experiment::iso9283::{DiagonalPlane, TestBox, TestPoint, PAPER_BOX_SIZE_MM};
    /// use pose_vision::experiment::path::PathShape;
    ///
    /// let plane = TestBox::new([0.0; 3], PAPER_BOX_SIZE_MM)?.plane(DiagonalPlane::C1C2C7C8);
    /// let segments = PathShape::PoseCycle.segments(&plane);
    /// assert_eq!((segments[0].from, segments[0].to), (TestPoint::P1, TestPoint::P5));
    /// // P1 to P5 is 0.4 of the box's 1601.5 mm diagonal.
    /// assert!((segments[0].path.length() - 640.59).abs() < 0.01);
    /// # Ok::<(), pose_vision::VisionError>(())
    /// ```
    pub fn segments(self, plane: &TestPlane) -> [Segment; 5] {
        let stops = self.stops();
        let curved = matches!(self, PathShape::Circle | PathShape::CircleReversed);
        std::array::from_fn(|i| {
            let (from, to) = (stops[i], stops[(i + 1) % 5]);
            let outer = from != TestPoint::P1 && to != TestPoint::P1;
            let path = if curved && outer {
                SegmentPath::arc(plane, from, to)
            } else {
                SegmentPath::line(plane.point(from), plane.point(to))
            };
            Segment { from, to, path }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::iso9283::{DiagonalPlane, PAPER_BOX_SIZE_MM, TestBox};
    use approx::assert_relative_eq;

    fn paper_box() -> TestBox {
        TestBox::new([0.0; 3], PAPER_BOX_SIZE_MM).unwrap()
    }

    /// Centre and radius of an arc.
    fn circle(path: &SegmentPath) -> (Vector3<f64>, f64) {
        match path.curve {
            Curve::Arc { centre, radius, .. } => (centre, radius),
            Curve::Line { .. } => panic!("an arc expected, found {path:?}"),
        }
    }

    /// Samples of a segment's path at `n + 1` evenly spaced lengths.
    fn along(path: &SegmentPath, n: usize) -> impl Iterator<Item = Vector3<f64>> + '_ {
        (0..=n).map(move |i| path.point(path.length() * i as f64 / n as f64))
    }

    #[test]
    fn segments_join_the_stops_in_order() {
        let b = paper_box();
        for plane in DiagonalPlane::ALL.map(|p| b.plane(p)) {
            for shape in PathShape::ALL {
                let stops = shape.stops();
                let mut sorted = stops;
                sorted.sort_by_key(|p| p.index());
                assert_eq!(sorted, TestPoint::ALL, "{shape:?} visits each point once");
                for (i, seg) in shape.segments(&plane).iter().enumerate() {
                    assert_eq!((seg.from, seg.to), (stops[i], stops[(i + 1) % 5]));
                    let len = seg.path.length();
                    assert_relative_eq!(seg.path.point(0.0), plane.point(seg.from), epsilon = 1e-9);
                    assert_relative_eq!(seg.path.point(len), plane.point(seg.to), epsilon = 1e-9);
                }
            }
        }
    }

    #[test]
    fn line_lengths_are_the_closed_forms() {
        let b = paper_box();
        let l = b.diagonal_mm();
        let plane = b.plane(DiagonalPlane::C1C2C7C8);
        // Edges of this plane: 610 mm along y and √(1140² + 945²) along the slant; P2–P5 span
        // 80 % of each.
        let (short, long) = (
            0.8 * 610.0,
            0.8 * (1140.0f64.powi(2) + 945.0f64.powi(2)).sqrt(),
        );
        let lengths = |shape: PathShape| shape.segments(&plane).map(|s| s.path.length());
        let cycle = lengths(PathShape::PoseCycle);
        // P5 → P4 and P3 → P2 run along the slant, P4 → P3 across the width.
        let expect = [0.4 * l, long, short, long, 0.4 * l];
        for (got, want) in cycle.iter().zip(expect) {
            assert_relative_eq!(*got, want, epsilon = 1e-9);
        }
        let diag = lengths(PathShape::Diagonals);
        let expect = [0.4 * l, 0.8 * l, short, 0.8 * l, 0.4 * l];
        for (got, want) in diag.iter().zip(expect) {
            assert_relative_eq!(*got, want, epsilon = 1e-9);
        }
        // The diagonal move P2 → P4 passes through P1 halfway.
        let p2p4 = PathShape::Diagonals.segments(&plane)[1].path;
        assert_relative_eq!(
            p2p4.point(0.4 * l),
            plane.point(TestPoint::P1),
            epsilon = 1e-9
        );
    }

    /// On C1-C2-C7-C8 (`s` along y, 610 mm; `t` along the 1481 mm slant) the arcs P2 → P3 and
    /// P4 → P5, whose chords run along the slant, bulge across the width: they are flattened to
    /// touch the faces y = 0 and y = 610. The arc P3 → P4 is the circle about P1.
    #[test]
    fn arcs_follow_the_circle_about_p1_unless_it_leaves_the_box() {
        let b = paper_box();
        let l = b.diagonal_mm();
        let plane = b.plane(DiagonalPlane::C1C2C7C8);
        let centre = plane.point(TestPoint::P1);
        let [hu, hv] = plane.half_edges().map(|h| h.norm());
        assert_relative_eq!(hu, 305.0, epsilon = 1e-12);
        let segs = PathShape::Circle.segments(&plane);
        for seg in &segs[1..4] {
            let (c, radius) = circle(&seg.path);
            let sweep = seg.path.length() / radius;
            assert!(sweep > 0.0 && sweep < std::f64::consts::PI);
            let apex = seg.path.point(seg.path.length() / 2.0);
            match (seg.from, seg.to) {
                (TestPoint::P3, TestPoint::P4) => {
                    assert_relative_eq!(c, centre, epsilon = 1e-9);
                    assert_relative_eq!(radius, 0.4 * l, epsilon = 1e-9);
                    // A chord of 2·0.8·hu at distance 0.8·hv from the centre.
                    assert_relative_eq!(sweep, 2.0 * (0.8 * hu).atan2(0.8 * hv), epsilon = 1e-12);
                }
                (from, _) => {
                    // Sagitta 0.2·hu, half chord 0.8·hv: R = (w² + s²)/(2s).
                    let (w, sag) = (0.8 * hv, 0.2 * hu);
                    assert_relative_eq!(radius, (w * w + sag * sag) / (2.0 * sag), epsilon = 1e-9);
                    let face = if from == TestPoint::P2 { 0.0 } else { 610.0 };
                    assert_relative_eq!(apex.y, face, epsilon = 1e-9);
                }
            }
            for p in along(&seg.path, 200) {
                assert_relative_eq!((p - c).norm(), radius, epsilon = 1e-9);
                assert_relative_eq!(plane.normal().dot(&(p - centre)), 0.0, epsilon = 1e-9);
                assert!(b.contains(&p, 1e-9), "{p:?} leaves the box");
            }
        }
    }

    #[test]
    fn every_path_stays_in_the_box_and_on_its_plane() {
        let b = TestBox::new([1000.0, -305.0, 300.0], PAPER_BOX_SIZE_MM).unwrap();
        for plane in DiagonalPlane::ALL.map(|p| b.plane(p)) {
            let c = plane.point(TestPoint::P1);
            for shape in PathShape::ALL {
                for seg in shape.segments(&plane) {
                    for p in along(&seg.path, 100) {
                        assert!(b.contains(&p, 1e-9));
                        assert_relative_eq!(plane.normal().dot(&(p - c)), 0.0, epsilon = 1e-9);
                    }
                }
            }
        }
    }

    /// Every arc is either the circle about P1 or touches a box face at its apex. On the
    /// paper's box the circle fits only for the arcs along the 1481 mm slant of the planes
    /// through the y edges (one per circle shape there); elsewhere it would leave the box.
    #[test]
    fn each_arc_is_the_circle_about_p1_or_touches_the_box() {
        let b = TestBox::new([1000.0, -305.0, 300.0], PAPER_BOX_SIZE_MM).unwrap();
        let (lo, hi) = (b.min_mm(), b.max_mm());
        for (k, plane) in DiagonalPlane::ALL.map(|p| b.plane(p)).iter().enumerate() {
            let p1 = plane.point(TestPoint::P1);
            for shape in [PathShape::Circle, PathShape::CircleReversed] {
                let mut about_p1 = 0;
                for seg in &shape.segments(plane)[1..4] {
                    let (centre, radius) = circle(&seg.path);
                    let apex = seg.path.point(seg.path.length() / 2.0);
                    let on_face = (0..3)
                        .any(|i| (apex[i] - lo[i]).abs() < 1e-9 || (apex[i] - hi[i]).abs() < 1e-9);
                    if (centre - p1).norm() < 1e-9 {
                        assert_relative_eq!(radius, 0.4 * b.diagonal_mm(), epsilon = 1e-9);
                        assert!(!on_face);
                        about_p1 += 1;
                    } else {
                        assert!(
                            on_face,
                            "{shape:?} {:?} → {:?}: apex {apex:?}",
                            seg.from, seg.to
                        );
                        assert!(radius > 0.4 * b.diagonal_mm());
                    }
                }
                assert_eq!(
                    about_p1,
                    if k % 2 == 0 { 1 } else { 0 },
                    "{:?}",
                    plane.name()
                );
            }
        }
    }

    #[test]
    fn tangents_are_unit_and_are_the_derivative() {
        let plane = paper_box().plane(DiagonalPlane::C4C1C6C7);
        for shape in PathShape::ALL {
            for seg in shape.segments(&plane) {
                let len = seg.path.length();
                for i in 1..20 {
                    let s = len * i as f64 / 20.0;
                    let h = 1e-4;
                    let fd = (seg.path.point(s + h) - seg.path.point(s - h)) / (2.0 * h);
                    let (p, t) = seg.path.at(s);
                    assert_eq!(p, seg.path.point(s));
                    assert_relative_eq!(t.norm(), 1.0, epsilon = 1e-12);
                    assert_relative_eq!(t, fd, epsilon = 1e-7);
                }
            }
        }
    }
}
