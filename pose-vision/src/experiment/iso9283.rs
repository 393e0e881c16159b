//! The ISO 9283 test geometry: the test box, its four diagonal planes and the five test points
//! on each plane.
//!
//! # The box and its corners
//! The paper's workspace, 1140 × 610 × 945 mm along the robot base's X, Y, Z, is the test box
//! (the standard's "cube" is the largest one in the used workspace; the paper names a box, so
//! the box is used as it is). Its edges are parallel to the base axes and [`TestBox::new`]
//! places it by its minimum corner. With `(a, b, c)` the edge lengths, the corners relative to
//! the minimum corner are
//!
//! ```text
//! C1 = (0, 0, 0)   C2 = (0, b, 0)   C3 = (a, b, 0)   C4 = (a, 0, 0)     (bottom, z = 0)
//! C5 = (0, 0, c)   C6 = (0, b, c)   C7 = (a, b, c)   C8 = (a, 0, c)     (top: C(i+4) above Ci)
//! ```
//!
//! This numbering is the one for which the standard's four diagonal planes C1-C2-C7-C8,
//! C2-C3-C8-C5, C3-C4-C5-C6 and C4-C1-C6-C7 each run through two opposite edges of the box
//! (it is the only such numbering with C1–C4 at the bottom and C1-C2 along y).
//!
//! # The test points
//! Each plane is the rectangle of its four corners, named in order round it. P1 is its centre
//! (the centre of the box, common to all four planes) and P2–P5 lie on its two diagonals — which
//! are space diagonals of the box, of length `L = √(a² + b² + c²)` — at `0.1·L` from the corners.
//! On the plane `q0-q1-q2-q3` (e.g. C1-C2-C7-C8) P2 is near `q0`, P3 near `q3`, P4 near `q2`
//! and P5 near `q1`, so that P2–P5 run round the rectangle and the standard's pose cycle
//! P1 → P5 → P4 → P3 → P2 → P1 goes round it the other way. On C1-C2-C7-C8 of the paper's box
//! this gives, from the minimum corner, P1 = (570, 305, 472.5), P2 = (114, 61, 94.5),
//! P3 = (1026, 61, 850.5), P4 = (1026, 549, 850.5), P5 = (114, 549, 94.5) mm. Which corner
//! P2 is named after is our reading of the standard's figure; the set of points is not.

use std::fmt;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VisionError};

/// ISO 9283: P2–P5 lie at this fraction of the diagonal's length from the corners.
pub const CORNER_INSET: f64 = 0.1;

/// The paper's workspace, mm along the robot base's X, Y, Z.
pub const PAPER_BOX_SIZE_MM: [f64; 3] = [1140.0, 610.0, 945.0];

/// Largest coordinate and edge length of a test box (mm): a workspace of up to 1 km, so that
/// lengths and their squares stay far from overflow.
pub const MAX_EXTENT_MM: f64 = 1e6;

/// Shortest edge of a test box (mm), so that the test points stay far apart.
pub const MIN_EDGE_MM: f64 = 1.0;

/// A corner of the test box (see the [module docs](self) for the numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Corner {
    /// The minimum corner, `(0, 0, 0)`.
    C1,
    /// `(0, b, 0)`.
    C2,
    /// `(a, b, 0)`.
    C3,
    /// `(a, 0, 0)`.
    C4,
    /// `(0, 0, c)`, above C1.
    C5,
    /// `(0, b, c)`, above C2.
    C6,
    /// `(a, b, c)`, above C3: the maximum corner.
    C7,
    /// `(a, 0, c)`, above C4.
    C8,
}

impl Corner {
    /// Which of the box's edge lengths `(a, b, c)` the corner is offset by (0 or 1 each).
    fn unit_offset(self) -> [f64; 3] {
        match self {
            Corner::C1 => [0.0, 0.0, 0.0],
            Corner::C2 => [0.0, 1.0, 0.0],
            Corner::C3 => [1.0, 1.0, 0.0],
            Corner::C4 => [1.0, 0.0, 0.0],
            Corner::C5 => [0.0, 0.0, 1.0],
            Corner::C6 => [0.0, 1.0, 1.0],
            Corner::C7 => [1.0, 1.0, 1.0],
            Corner::C8 => [1.0, 0.0, 1.0],
        }
    }
}

/// One of the standard's four diagonal test planes, named by its corners in order round it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DiagonalPlane {
    /// Through the edges C1-C2 and C7-C8 (both along y).
    #[serde(rename = "C1-C2-C7-C8")]
    C1C2C7C8,
    /// Through the edges C2-C3 and C8-C5 (both along x).
    #[serde(rename = "C2-C3-C8-C5")]
    C2C3C8C5,
    /// Through the edges C3-C4 and C5-C6 (both along y).
    #[serde(rename = "C3-C4-C5-C6")]
    C3C4C5C6,
    /// Through the edges C4-C1 and C6-C7 (both along x).
    #[serde(rename = "C4-C1-C6-C7")]
    C4C1C6C7,
}

impl DiagonalPlane {
    /// The four planes in the standard's order.
    pub const ALL: [DiagonalPlane; 4] = [
        DiagonalPlane::C1C2C7C8,
        DiagonalPlane::C2C3C8C5,
        DiagonalPlane::C3C4C5C6,
        DiagonalPlane::C4C1C6C7,
    ];

    /// The plane's corners in order round it, as its name lists them.
    pub fn corners(self) -> [Corner; 4] {
        use Corner::*;
        match self {
            DiagonalPlane::C1C2C7C8 => [C1, C2, C7, C8],
            DiagonalPlane::C2C3C8C5 => [C2, C3, C8, C5],
            DiagonalPlane::C3C4C5C6 => [C3, C4, C5, C6],
            DiagonalPlane::C4C1C6C7 => [C4, C1, C6, C7],
        }
    }
}

impl fmt::Display for DiagonalPlane {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b, c, d] = self.corners();
        write!(f, "{a:?}-{b:?}-{c:?}-{d:?}")
    }
}

/// One of the five ISO 9283 test points of a plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TestPoint {
    /// The centre of the plane (and of the box).
    P1,
    /// On a diagonal, near the plane's first corner.
    P2,
    /// Near the plane's fourth corner.
    P3,
    /// Near the plane's third corner, opposite P2 across P1.
    P4,
    /// Near the plane's second corner, opposite P3 across P1.
    P5,
}

impl TestPoint {
    /// P1–P5 in order.
    pub const ALL: [TestPoint; 5] = [
        TestPoint::P1,
        TestPoint::P2,
        TestPoint::P3,
        TestPoint::P4,
        TestPoint::P5,
    ];

    /// The point's number, 1–5.
    pub fn number(self) -> usize {
        self.index() + 1
    }

    /// The point's index in [`TestPoint::ALL`], 0–4.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Position in the plane's normalised coordinates `(s, t) ∈ [−1, 1]²` (see
    /// [`TestPlane::at`]): P1 at the centre, P2–P5 at `±(1 − 2·CORNER_INSET) = ±0.8`.
    ///
    /// A point at a fraction `f` of a diagonal from corner `(−1, −1)` is at `−1 + 2f` in both
    /// coordinates, which is why the inset doubles.
    pub fn plane_coordinates(self) -> [f64; 2] {
        let k = 1.0 - 2.0 * CORNER_INSET;
        match self {
            TestPoint::P1 => [0.0, 0.0],
            TestPoint::P2 => [-k, -k],
            TestPoint::P3 => [-k, k],
            TestPoint::P4 => [k, k],
            TestPoint::P5 => [k, -k],
        }
    }
}

impl fmt::Display for TestPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "P{}", self.number())
    }
}

/// The test box: edges parallel to the robot base's axes, placed by its minimum corner (mm,
/// base frame).
///
/// ```
/// use pose_vision::experiment::iso9283::{Corner, TestBox, PAPER_BOX_SIZE_MM};
///
/// let b = TestBox::new([0.0; 3], PAPER_BOX_SIZE_MM)?;
/// assert_eq!(b.corner(Corner::C7), b.max_mm());
/// assert!((b.diagonal_mm() - 1601.48).abs() < 0.01);
/// # Ok::<(), pose_vision::VisionError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestBox {
    min: Vector3<f64>,
    size: Vector3<f64>,
}

impl TestBox {
    /// A box from its minimum corner and its edge lengths along X, Y, Z (mm).
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `box_min_mm[i]` (a coordinate within
    /// ±[`MAX_EXTENT_MM`]) or `box_size_mm[i]` (an edge length in
    /// [[`MIN_EDGE_MM`], [`MAX_EXTENT_MM`]]), the fields of
    /// `TrajectoryParams` they come from.
    pub fn new(min_mm: [f64; 3], size_mm: [f64; 3]) -> Result<Self> {
        let coordinate = -MAX_EXTENT_MM..=MAX_EXTENT_MM;
        if let Some(i) = min_mm.iter().position(|m| !coordinate.contains(m)) {
            return Err(VisionError::invalid(
                format!("box_min_mm[{i}]"),
                min_mm[i],
                "a coordinate within ±1e6 mm",
            ));
        }
        let edge = MIN_EDGE_MM..=MAX_EXTENT_MM;
        if let Some(i) = size_mm.iter().position(|s| !edge.contains(s)) {
            return Err(VisionError::invalid(
                format!("box_size_mm[{i}]"),
                size_mm[i],
                "an edge length in [1, 1e6] mm",
            ));
        }
        Ok(Self {
            min: min_mm.into(),
            size: size_mm.into(),
        })
    }

    /// The minimum corner C1 (mm, base frame).
    pub fn min_mm(&self) -> Vector3<f64> {
        self.min
    }

    /// The maximum corner C7 (mm, base frame).
    pub fn max_mm(&self) -> Vector3<f64> {
        self.min + self.size
    }

    /// Edge lengths along X, Y, Z (mm).
    pub fn size_mm(&self) -> Vector3<f64> {
        self.size
    }

    /// Length of the space diagonal, `√(a² + b² + c²)` (mm).
    pub fn diagonal_mm(&self) -> f64 {
        self.size.norm()
    }

    /// A corner's position (mm, base frame).
    pub fn corner(&self, c: Corner) -> Vector3<f64> {
        self.min + self.size.component_mul(&Vector3::from(c.unit_offset()))
    }

    /// Whether `p` lies in the box grown by `tol_mm` on every side.
    pub fn contains(&self, p: &Vector3<f64>, tol_mm: f64) -> bool {
        let (lo, hi) = (self.min_mm(), self.max_mm());
        (0..3).all(|i| p[i] >= lo[i] - tol_mm && p[i] <= hi[i] + tol_mm)
    }

    /// One of the four diagonal planes, with its test points.
    pub fn plane(&self, plane: DiagonalPlane) -> TestPlane {
        let [q0, q1, q2, q3] = plane.corners().map(|c| self.corner(c));
        TestPlane {
            plane,
            centre: (q0 + q2) / 2.0,
            half_u: (q1 - q0) / 2.0,
            half_v: (q3 - q0) / 2.0,
        }
    }
}

/// A diagonal test plane of a [`TestBox`]: the rectangle `q0-q1-q2-q3` of its corners.
///
/// Points on it are addressed by normalised coordinates `(s, t) ∈ [−1, 1]²`: `s` runs along the
/// edge `q0 → q1` (a box edge), `t` along the slanted edge `q0 → q3`; `q0 = (−1, −1)`,
/// `q2 = (1, 1)`, the centre P1 = `(0, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestPlane {
    plane: DiagonalPlane,
    centre: Vector3<f64>,
    /// Half the edge `q0 → q1`: `s = ±1` lie this far from the centre.
    half_u: Vector3<f64>,
    /// Half the edge `q0 → q3`.
    half_v: Vector3<f64>,
}

impl TestPlane {
    /// Which of the four planes this is.
    pub fn name(&self) -> DiagonalPlane {
        self.plane
    }

    /// The point at normalised coordinates `(s, t)` (mm, base frame).
    pub fn at(&self, s: f64, t: f64) -> Vector3<f64> {
        self.centre + self.half_u * s + self.half_v * t
    }

    /// A test point's position (mm, base frame).
    pub fn point(&self, p: TestPoint) -> Vector3<f64> {
        let [s, t] = p.plane_coordinates();
        self.at(s, t)
    }

    /// The corners `q0 … q3` in order round the plane (mm, base frame).
    pub fn corners(&self) -> [Vector3<f64>; 4] {
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(s, t)| self.at(s, t))
    }

    /// The half-edge vectors `(q1 − q0)/2` and `(q3 − q0)/2`: the plane's axes scaled to its
    /// half-extents (mm). They are orthogonal.
    pub fn half_edges(&self) -> [Vector3<f64>; 2] {
        [self.half_u, self.half_v]
    }

    /// The unit normal `u × v` of the plane.
    pub fn normal(&self) -> Vector3<f64> {
        self.half_u.cross(&self.half_v).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn paper_box() -> TestBox {
        TestBox::new([0.0; 3], PAPER_BOX_SIZE_MM).unwrap()
    }

    #[test]
    fn points_on_c1_c2_c7_c8_match_the_domain_notes() {
        let plane = paper_box().plane(DiagonalPlane::C1C2C7C8);
        let expected = [
            [570.0, 305.0, 472.5],
            [114.0, 61.0, 94.5],
            [1026.0, 61.0, 850.5],
            [1026.0, 549.0, 850.5],
            [114.0, 549.0, 94.5],
        ];
        for (p, e) in TestPoint::ALL.iter().zip(expected) {
            assert_relative_eq!(plane.point(*p), Vector3::from(e), epsilon = 1e-12);
        }
    }

    /// Closed form on every plane: P1 is the box centre, P2–P5 are at 10 % of a space diagonal
    /// from the plane's corners `q0, q3, q2, q1`, and at `0.4·L` from P1.
    #[test]
    fn points_on_every_plane_follow_the_closed_form() {
        let b = TestBox::new([1000.0, -305.0, 300.0], PAPER_BOX_SIZE_MM).unwrap();
        let l = (1140.0f64.powi(2) + 610.0f64.powi(2) + 945.0f64.powi(2)).sqrt();
        assert_relative_eq!(b.diagonal_mm(), l, epsilon = 1e-12);
        let centre = Vector3::new(1570.0, 0.0, 772.5);
        for plane in DiagonalPlane::ALL {
            let tp = b.plane(plane);
            let [q0, q1, q2, q3] = plane.corners().map(|c| b.corner(c));
            assert_eq!(tp.corners(), [q0, q1, q2, q3]);
            let near = |q: Vector3<f64>, opposite: Vector3<f64>| q + (opposite - q) * 0.1;
            let expected = [
                centre,
                near(q0, q2),
                near(q3, q1),
                near(q2, q0),
                near(q1, q3),
            ];
            for (p, e) in TestPoint::ALL.iter().zip(expected) {
                assert_relative_eq!(tp.point(*p), e, epsilon = 1e-9);
            }
            for p in &TestPoint::ALL[1..] {
                assert_relative_eq!((tp.point(*p) - centre).norm(), 0.4 * l, epsilon = 1e-9);
                assert!(b.contains(&tp.point(*p), 0.0));
            }
            // The plane's diagonals are space diagonals of the box.
            assert_relative_eq!((q2 - q0).norm(), l, epsilon = 1e-9);
            assert_relative_eq!((q3 - q1).norm(), l, epsilon = 1e-9);
            let [hu, hv] = tp.half_edges();
            assert_relative_eq!(hu.dot(&hv), 0.0, epsilon = 1e-9);
            assert_relative_eq!(
                tp.normal().dot(&(tp.point(TestPoint::P3) - centre)),
                0.0,
                epsilon = 1e-9
            );
        }
    }

    #[test]
    fn each_plane_runs_through_two_opposite_parallel_edges() {
        let b = paper_box();
        let axis_of = |p: DiagonalPlane| {
            let [q0, q1, q2, q3] = p.corners().map(|c| b.corner(c));
            // Going round, the opposite edges q0 → q1 and q2 → q3 are antiparallel box edges.
            assert_relative_eq!(q1 - q0, q2 - q3, epsilon = 1e-12);
            (q1 - q0).normalize()
        };
        assert_relative_eq!(
            axis_of(DiagonalPlane::C1C2C7C8),
            Vector3::y(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            axis_of(DiagonalPlane::C2C3C8C5),
            Vector3::x(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            axis_of(DiagonalPlane::C3C4C5C6),
            -Vector3::y(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            axis_of(DiagonalPlane::C4C1C6C7),
            -Vector3::x(),
            epsilon = 1e-15
        );
        assert_eq!(DiagonalPlane::C2C3C8C5.to_string(), "C2-C3-C8-C5");
        assert_eq!(TestPoint::P4.to_string(), "P4");
    }

    #[test]
    fn invalid_boxes_name_the_field() {
        let err = |min: [f64; 3], size: [f64; 3]| match TestBox::new(min, size) {
            Err(VisionError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        };
        assert_eq!(err([0.0, f64::NAN, 0.0], [1.0; 3]), "box_min_mm[1]");
        assert_eq!(err([0.0; 3], [1.0, 1.0, 0.0]), "box_size_mm[2]");
        assert_eq!(err([0.0; 3], [-1.0, 1.0, 1.0]), "box_size_mm[0]");
        assert_eq!(err([0.0; 3], [1.0, f64::INFINITY, 1.0]), "box_size_mm[1]");
        assert_eq!(err([0.0; 3], [1.0, 0.5, 1.0]), "box_size_mm[1]");
        assert_eq!(err([0.0; 3], [1.0, 1.0, 2e6]), "box_size_mm[2]");
        assert_eq!(err([-2e6, 0.0, 0.0], [1.0; 3]), "box_min_mm[0]");
        // The limits themselves are allowed.
        assert!(TestBox::new([-1e6, 1e6, 0.0], [1.0, 1e6, 1.0]).is_ok());
    }

    #[test]
    fn serde_names_are_the_standards() {
        let json = serde_json::to_string(&DiagonalPlane::ALL).unwrap();
        assert_eq!(
            json,
            r#"["C1-C2-C7-C8","C2-C3-C8-C5","C3-C4-C5-C6","C4-C1-C6-C7"]"#
        );
        let back: Vec<DiagonalPlane> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, DiagonalPlane::ALL);
    }
}
