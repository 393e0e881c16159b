//! The camera target: a box body whose faces carry ArUco markers, some on tilted facets.
//!
//! # Frame and layout of the paper's target ([`Target::paper`])
//! Target frame (mm): origin at the centre of the 250 × 234 × 250 mm body (x × y × z), `+z` is
//! the target's **axis** — the outward normal of the face opposite the flange. The flange face
//! (`−z`) carries no markers. Faces in id order: `+z, +x, +y, −x, −y`, 8 markers each,
//! DICT_4X4_100 ids 0–39 (face `k` holds ids `8k .. 8k+7`).
//!
//! Each face has its own frame `(u, v, n)`, `n` outward, `u × v = n`; on the side faces `v = +z`
//! (towards the top face), on the top face `u = +x`, `v = +y`. On every face:
//! - ids `8k+0 .. 8k+3`: 4 **planar** markers in a 2 × 2 grid centred on the face, centres
//!   70 mm apart (a 40 mm gap), row by row as seen from outside: top-left, top-right,
//!   bottom-left, bottom-right.
//! - ids `8k+4 .. 8k+7`: 4 **tilted** markers, one near the middle of each face edge, in the edge
//!   order `+u, +v, −u, −v`. Each sits on a wedge ("ramp") on the face: its outer edge lies on
//!   the face plane 15 mm in from the body edge, and it is tilted 60° to the face plane about
//!   the edge direction, its normal `cos60°·n + sin60°·e` leaning outward towards that edge
//!   (`e` = in-plane direction to the edge). It rises 26 mm above the face towards the face
//!   centre. Leaning outward is what lets a face's ramps be seen from beyond the face's own
//!   grazing angle, e.g. the side faces' `+v` ramps from along the axis.
//!
//! So every face shows markers on 5 planes: the face plane and 4 facet planes, no two parallel.
//!
//! # Corner order (OpenCV)
//! Each marker has its own frame `(x_m, y_m, n)`, right-handed, `x_m` right and `y_m` up in
//! the marker image, `n` out of the marker towards the viewer — OpenCV's marker frame. The
//! corners are OpenCV's object points `TL = (−s/2, s/2, 0)`, `TR = (s/2, s/2, 0)`,
//! `BR = (s/2, −s/2, 0)`, `BL = (−s/2, −s/2, 0)` in that frame. Hence
//! `(TR − TL) × (BL − TL) = −s²·n`: that cross product points **into** the body, and
//! `(TR − TL) × (TL − BL) = +s²·n` along the outward normal. In the image (y down) the
//! corners run clockwise, as OpenCV reports them. Planar markers have `x_m = u`, `y_m = v`;
//! tilted markers have `x_m` along their edge and `y_m` pointing up the ramp.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VisionError};

/// The ArUco dictionary the markers come from.
pub const DICTIONARY: &str = "DICT_4X4_100";

/// Number of markers in [`DICTIONARY`]: ids must be below this.
pub const DICTIONARY_SIZE: u32 = 100;

/// A face of the body box, named by its outward normal in the target frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Face {
    /// `+z`: the top face, opposite the flange; its normal is the target's axis.
    #[serde(rename = "+z")]
    PosZ,
    /// `+x` side face.
    #[serde(rename = "+x")]
    PosX,
    /// `+y` side face.
    #[serde(rename = "+y")]
    PosY,
    /// `−x` side face.
    #[serde(rename = "-x")]
    NegX,
    /// `−y` side face.
    #[serde(rename = "-y")]
    NegY,
    /// `−z`: the flange face (no markers on the paper's target).
    #[serde(rename = "-z")]
    NegZ,
}

impl Face {
    /// The five faces of the paper's target, in id order.
    pub const PAPER: [Face; 5] = [Face::PosZ, Face::PosX, Face::PosY, Face::NegX, Face::NegY];

    /// `(u, v, n)`: in-plane axes and outward normal, `u × v = n`.
    pub fn frame(self) -> [Vector3<f64>; 3] {
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        match self {
            Face::PosZ => [x, y, z],
            Face::PosX => [y, z, x],
            Face::PosY => [-x, z, y],
            Face::NegX => [-y, z, -x],
            Face::NegY => [x, z, -y],
            Face::NegZ => [x, -y, -z],
        }
    }

    /// The face's name by its outward normal, as in the JSON export: `"+z"`, `"-x"`, ….
    pub fn label(self) -> &'static str {
        match self {
            Face::PosZ => "+z",
            Face::PosX => "+x",
            Face::PosY => "+y",
            Face::NegX => "-x",
            Face::NegY => "-y",
            Face::NegZ => "-z",
        }
    }
}

/// One ArUco marker on the target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Marker {
    /// DICT_4X4_100 id.
    pub id: u32,
    /// Side length of the black square, mm.
    pub side_mm: f64,
    /// Corners TL, TR, BR, BL in the target frame, mm (see the module docs).
    pub corners: [Vector3<f64>; 4],
    /// Centre of the marker, mm.
    pub centre: Vector3<f64>,
    /// Unit outward normal (out of the marker's front).
    pub normal: Vector3<f64>,
    /// The face the marker belongs to.
    pub face: Face,
    /// Markers with equal `plane_id` lie on one plane (a face plane or one facet).
    pub plane_id: u32,
    /// Whether the marker is on a tilted facet.
    pub tilted: bool,
}

/// A camera target: the body box and its markers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    dictionary: &'static str,
    body_mm: [f64; 3],
    axis: Vector3<f64>,
    marker_size_mm: f64,
    tilt_deg: f64,
    markers: Vec<Marker>,
}

impl Target {
    /// The target of the paper (see the module docs for the layout).
    pub fn paper() -> Self {
        TargetBuilder::default().assemble()
    }

    /// The markers, in id order.
    pub fn markers(&self) -> &[Marker] {
        &self.markers
    }

    /// The marker with this id.
    pub fn marker(&self, id: u32) -> Option<&Marker> {
        self.markers.iter().find(|m| m.id == id)
    }

    /// Body size along x, y, z, mm.
    pub fn body_mm(&self) -> [f64; 3] {
        self.body_mm
    }

    /// Half the body size: the body is the box `|p_i| ≤ half_i` around the origin.
    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::from(self.body_mm) * 0.5
    }

    /// Half the body's extent along a unit direction (`|a|·half_extents`): for a face's `u`
    /// or `v`, half the face's width or height.
    pub fn half_extent_along(&self, a: &Vector3<f64>) -> f64 {
        half_along(&self.body_mm, a)
    }

    /// The target's axis (unit, `+z`): the normal of the face opposite the flange.
    pub fn axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// All marker corners, 4 per marker (TL, TR, BR, BL) in id order: the object points for PnP.
    pub fn object_points(&self) -> Vec<Vector3<f64>> {
        self.markers.iter().flat_map(|m| m.corners).collect()
    }

    /// This target with its markers moved to `corners` (TL, TR, BR, BL per marker, in marker
    /// order): each marker's centre and normal follow its corners (the normal by the corner
    /// order's rule in the module docs), everything else stays — a printed target's markers
    /// as they were stuck on.
    ///
    /// # Errors
    /// [`VisionError::InvalidTarget`] for a count other than one set per marker or corners
    /// that do not span a plane.
    pub fn with_marker_corners(&self, corners: &[[Vector3<f64>; 4]]) -> Result<Target> {
        if corners.len() != self.markers.len() {
            return Err(VisionError::InvalidTarget(format!(
                "{} corner sets for {} markers",
                corners.len(),
                self.markers.len()
            )));
        }
        let mut moved = self.clone();
        for (m, c) in moved.markers.iter_mut().zip(corners) {
            let [tl, tr, _, bl] = *c;
            let normal = (tr - tl).cross(&(tl - bl));
            let norm = normal.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(VisionError::InvalidTarget(format!(
                    "marker {}'s corners do not span a plane",
                    m.id
                )));
            }
            m.corners = *c;
            m.centre = c.iter().sum::<Vector3<f64>>() / 4.0;
            m.normal = normal / norm;
        }
        Ok(moved)
    }

    /// JSON export: dictionary, body size, axis, marker size, tilt, and the markers with id,
    /// corners, centre, normal, face, plane id.
    ///
    /// # Errors
    /// [`VisionError::Json`] (not expected: all values are finite).
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|source| VisionError::Json {
            context: "target".into(),
            source,
        })
    }
}

/// Parameters of a target design; [`TargetBuilder::default`] is the paper's.
///
/// As JSON (a scenario's `target`) it reads and writes the geometry, every field optional with
/// the paper's value as default; the faces and the first id stay the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetBuilder {
    /// Body size along x, y, z (mm).
    pub body_mm: [f64; 3],
    /// Marker side length (mm).
    pub marker_mm: f64,
    /// Tilt of the facets to the face plane (degrees, in (0, 90)).
    pub tilt_deg: f64,
    /// Planar markers form a `planar_grid × planar_grid` grid centred on each face (0 = none).
    pub planar_grid: usize,
    /// Centre-to-centre spacing of the planar grid (mm).
    pub planar_pitch_mm: f64,
    /// Tilted facets per face (0–4), placed at the edges in the order `+u, +v, −u, −v`.
    pub tilted_per_face: usize,
    /// Distance from the body edge to a facet's outer edge (mm).
    pub edge_margin_mm: f64,
    /// Faces that carry markers, in id order.
    #[serde(skip)]
    pub faces: Vec<Face>,
    /// Id of the first marker; ids are consecutive.
    #[serde(skip)]
    pub first_id: u32,
}

impl Default for TargetBuilder {
    fn default() -> Self {
        Self {
            body_mm: [250.0, 234.0, 250.0],
            marker_mm: 30.0,
            tilt_deg: 60.0,
            planar_grid: 2,
            planar_pitch_mm: 70.0,
            tilted_per_face: 4,
            edge_margin_mm: 15.0,
            faces: Face::PAPER.to_vec(),
            first_id: 0,
        }
    }
}

/// Half extent of the box `body` along a unit axis vector.
fn half_along(body: &[f64; 3], a: &Vector3<f64>) -> f64 {
    0.5 * (a.x.abs() * body[0] + a.y.abs() * body[1] + a.z.abs() * body[2])
}

impl TargetBuilder {
    /// The design with every length multiplied by `factor` (body, markers, pitch, margin; the
    /// tilt, counts, faces and ids unchanged): the target printed at another scale.
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            body_mm: self.body_mm.map(|v| v * factor),
            marker_mm: self.marker_mm * factor,
            planar_pitch_mm: self.planar_pitch_mm * factor,
            edge_margin_mm: self.edge_margin_mm * factor,
            ..self.clone()
        }
    }

    /// Validates the design and builds the target.
    ///
    /// # Errors
    /// [`VisionError::InvalidTarget`] saying which constraint fails: non-positive or non-finite
    /// sizes, tilt outside (0°, 90°), more than 4 facets per face, no or repeated faces, markers
    /// that overlap each other or leave the face, or ids beyond DICT_4X4_100.
    pub fn build(&self) -> Result<Target> {
        self.validate()?;
        Ok(self.assemble())
    }

    fn markers_per_face(&self) -> usize {
        self.planar_grid * self.planar_grid + self.tilted_per_face
    }

    fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(VisionError::InvalidTarget(m));
        if !self.body_mm.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad(format!(
                "body size {:?} mm must be finite and > 0",
                self.body_mm
            ));
        }
        for (name, v) in [
            ("marker size", self.marker_mm),
            ("planar pitch", self.planar_pitch_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} {v} mm must be finite and > 0"));
            }
        }
        if !(self.edge_margin_mm.is_finite() && self.edge_margin_mm >= 0.0) {
            return bad(format!(
                "edge margin {} mm must be ≥ 0",
                self.edge_margin_mm
            ));
        }
        if !(self.tilt_deg > 0.0 && self.tilt_deg < 90.0) {
            return bad(format!("tilt {}° must be in (0°, 90°)", self.tilt_deg));
        }
        if self.tilted_per_face > 4 {
            return bad(format!(
                "{} tilted markers per face: at most 4 (one per edge)",
                self.tilted_per_face
            ));
        }
        if self.faces.is_empty() || self.markers_per_face() == 0 {
            return bad(
                "the design has no markers: give at least one face and one marker per face".into(),
            );
        }
        if let Some(f) = self
            .faces
            .iter()
            .enumerate()
            .find_map(|(i, f)| self.faces[..i].contains(f).then_some(f))
        {
            return bad(format!("face {f:?} is listed twice"));
        }
        let count = (self.faces.len() * self.markers_per_face()) as u64;
        if u64::from(self.first_id) + count > u64::from(DICTIONARY_SIZE) {
            return bad(format!(
                "{count} markers from id {} exceed {DICTIONARY} (ids 0–{})",
                self.first_id,
                DICTIONARY_SIZE - 1
            ));
        }
        let s = self.marker_mm;
        if self.planar_grid > 1 && self.planar_pitch_mm < s {
            return bad(format!(
                "planar pitch {} mm is below the marker size {s} mm: markers overlap",
                self.planar_pitch_mm
            ));
        }
        let grid_half = self.grid_half();
        let tilt = self.tilt_deg.to_radians();
        for face in &self.faces {
            let [u, v, _] = face.frame();
            let (hu, hv) = (half_along(&self.body_mm, &u), half_along(&self.body_mm, &v));
            if grid_half > hu.min(hv) {
                return bad(format!(
                    "the planar grid ({:.1} mm from the centre) does not fit face {face:?}",
                    grid_half
                ));
            }
            for k in 0..self.tilted_per_face {
                let (h_edge, h_along) = if k % 2 == 0 { (hu, hv) } else { (hv, hu) };
                let inner = h_edge - self.edge_margin_mm - s * tilt.cos();
                if inner < grid_half || s / 2.0 > h_along {
                    return bad(format!(
                        "facet {k} of face {face:?} overlaps the planar grid or leaves the face: reduce the marker size, edge margin or planar pitch"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Distance from the face centre to the outer edge of the planar grid (0 without one).
    fn grid_half(&self) -> f64 {
        if self.planar_grid == 0 {
            0.0
        } else {
            (self.planar_grid - 1) as f64 * self.planar_pitch_mm / 2.0 + self.marker_mm / 2.0
        }
    }

    /// Builds the markers; the design must be valid.
    fn assemble(&self) -> Target {
        let s = self.marker_mm;
        let tilt = self.tilt_deg.to_radians();
        let (st, ct) = tilt.sin_cos();
        let mut markers = Vec::with_capacity(self.faces.len() * self.markers_per_face());
        let mut id = self.first_id;
        for (fi, face) in self.faces.iter().enumerate() {
            let [u, v, n] = face.frame();
            let face_centre = n * half_along(&self.body_mm, &n);
            let plane_base = fi as u32 * 5;
            // `plane` 0 is the face plane, 1..=4 the facets.
            let mut push = |centre: Vector3<f64>, x: Vector3<f64>, y: Vector3<f64>, plane: u32| {
                let (corners, normal) = square(s, &centre, &x, &y);
                markers.push(Marker {
                    id,
                    side_mm: s,
                    corners,
                    centre,
                    normal,
                    face: *face,
                    plane_id: plane_base + plane,
                    tilted: plane != 0,
                });
                id += 1;
            };
            let g = self.planar_grid;
            let mid = (g as f64 - 1.0) / 2.0;
            for row in 0..g {
                for col in 0..g {
                    let off_u = (col as f64 - mid) * self.planar_pitch_mm;
                    let off_v = (mid - row as f64) * self.planar_pitch_mm;
                    push(face_centre + u * off_u + v * off_v, u, v, 0);
                }
            }
            for k in 0..self.tilted_per_face {
                let e = [u, v, -u, -v][k];
                let normal = n * ct + e * st;
                // Up the ramp: away from the edge and off the face.
                let up = n * st - e * ct;
                let outer = face_centre + e * (half_along(&self.body_mm, &e) - self.edge_margin_mm);
                push(outer + up * (s / 2.0), up.cross(&normal), up, k as u32 + 1);
            }
        }
        Target {
            dictionary: DICTIONARY,
            body_mm: self.body_mm,
            axis: Vector3::z(),
            marker_size_mm: s,
            tilt_deg: self.tilt_deg,
            markers,
        }
    }
}

/// Corners (TL, TR, BR, BL) and normal of a square of side `s` centred at `c` with right axis
/// `x` and up axis `y` (OpenCV's marker frame, normal `x × y`).
fn square(
    s: f64,
    c: &Vector3<f64>,
    x: &Vector3<f64>,
    y: &Vector3<f64>,
) -> ([Vector3<f64>; 4], Vector3<f64>) {
    let (hx, hy) = (x * (s / 2.0), y * (s / 2.0));
    (
        [c - hx + hy, c + hx + hy, c + hx - hy, c - hx - hy],
        x.cross(y),
    )
}

#[cfg(test)]
mod tests;
