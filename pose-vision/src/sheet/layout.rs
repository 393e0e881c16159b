//! Where the markers lie on each face's sheet.
//!
//! A face's sheet is the face seen from outside: `x` (mm) along the face's `u` axis from its
//! left edge, `y` (mm) against its `v` axis from its top edge (SVG's y runs down), so a point
//! `p` of the face plane sits at `(p·u + half_u, half_v − p·v)`.
//!
//! A planar marker is drawn where it lies. A tilted marker stands on a facet whose edge on the
//! face plane is the marker's bottom edge (BL–BR); the sheet shows the facet **unfolded** onto
//! the face about that edge, the fold line: BL and BR stay where they are, and the marker's
//! up direction becomes its projection on the face (towards the face centre), so the sheet
//! keeps the marker's side and its cells' order. Fold the printed facet up along the dashed
//! line by the facet's tilt to put it in place.

use nalgebra::{Vector2, Vector3};

use crate::target::{Face, Marker, Target};

/// A marker on a face's sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetMarker {
    /// DICT_4X4_100 id.
    pub id: u32,
    /// Corners TL, TR, BR, BL (the marker's own, as in [`Marker::corners`]) on the sheet, mm.
    pub corners: [Vector2<f64>; 4],
    /// For a tilted marker, its fold line on the sheet: the bottom edge BL → BR.
    pub fold: Option<[Vector2<f64>; 2]>,
}

impl SheetMarker {
    /// The point at fractions `(a, b)` of the marker's width (TL → TR) and height (TL → BL).
    pub fn at(&self, a: f64, b: f64) -> Vector2<f64> {
        let [tl, tr, _, bl] = self.corners;
        tl + (tr - tl) * a + (bl - tl) * b
    }
}

/// One face of the target laid flat.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceLayout {
    /// The face.
    pub face: Face,
    /// Face width along `u` and height along `v`, mm.
    pub size_mm: [f64; 2],
    /// Its markers in id order.
    pub markers: Vec<SheetMarker>,
}

/// The layouts of the faces that carry markers, in the order of their first marker.
///
/// ```
/// use pose_vision::{Target, sheet::face_layouts};
/// let faces = face_layouts(&Target::paper());
/// assert_eq!(faces.len(), 5);
/// assert_eq!(faces[0].size_mm, [250.0, 234.0]); // +z: x by y
/// assert_eq!(faces[0].markers.len(), 8);
/// ```
pub fn face_layouts(target: &Target) -> Vec<FaceLayout> {
    let mut faces: Vec<Face> = Vec::new();
    for m in target.markers() {
        if !faces.contains(&m.face) {
            faces.push(m.face);
        }
    }
    faces
        .into_iter()
        .map(|face| {
            let [u, v, n] = face.frame();
            let half = [target.half_extent_along(&u), target.half_extent_along(&v)];
            let to_sheet =
                |p: &Vector3<f64>| Vector2::new(p.dot(&u) + half[0], half[1] - p.dot(&v));
            let markers = target
                .markers()
                .iter()
                .filter(|m| m.face == face)
                .map(|m| flatten(m, &n, &to_sheet))
                .collect();
            FaceLayout {
                face,
                size_mm: [2.0 * half[0], 2.0 * half[1]],
                markers,
            }
        })
        .collect()
}

/// The marker on its face's sheet: as it lies when planar, unfolded about BL–BR when tilted.
fn flatten(
    m: &Marker,
    n: &Vector3<f64>,
    to_sheet: &impl Fn(&Vector3<f64>) -> Vector2<f64>,
) -> SheetMarker {
    let [tl, tr, br, bl] = m.corners;
    let up = tl - bl;
    // The up direction laid on the face plane, at full length: the facet unfolded.
    let flat = up - n * up.dot(n);
    let flat_up = flat * (up.norm() / flat.norm());
    let corners = if m.tilted {
        [bl + flat_up, br + flat_up, br, bl]
    } else {
        [tl, tr, br, bl]
    };
    SheetMarker {
        id: m.id,
        corners: corners.map(|c| to_sheet(&c)),
        fold: m.tilted.then(|| [to_sheet(&bl), to_sheet(&br)]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn planar_markers_keep_their_place_and_facets_unfold_inwards() {
        let target = Target::paper();
        for layout in face_layouts(&target) {
            let [u, v, _] = layout.face.frame();
            let centre = Vector2::new(layout.size_mm[0] / 2.0, layout.size_mm[1] / 2.0);
            for sm in &layout.markers {
                let m = target.marker(sm.id).unwrap();
                let s = m.side_mm;
                let [tl, tr, br, bl] = sm.corners;
                for (a, b) in [(tl, tr), (tr, br), (br, bl), (bl, tl)] {
                    assert_relative_eq!((b - a).norm(), s, epsilon = 1e-9);
                }
                assert_relative_eq!((tr - tl).dot(&(bl - tl)), 0.0, epsilon = 1e-9);
                // Seen from outside, TL → TR → BR runs clockwise on the sheet (y down).
                let turn = (tr - tl).perp(&(br - tr));
                assert!(turn > 0.0, "marker {}", m.id);
                let sheet = |p: Vector3<f64>| {
                    Vector2::new(
                        p.dot(&u) + layout.size_mm[0] / 2.0,
                        layout.size_mm[1] / 2.0 - p.dot(&v),
                    )
                };
                // BL and BR are where the target has them; so is all of a planar marker.
                assert_relative_eq!(bl, sheet(m.corners[3]), epsilon = 1e-9);
                assert_relative_eq!(br, sheet(m.corners[2]), epsilon = 1e-9);
                if m.tilted {
                    let [a, b] = sm.fold.unwrap();
                    assert_eq!((a, b), (bl, br));
                    // Unfolded towards the face centre.
                    let mid_fold = (a + b) / 2.0;
                    assert!((sm.at(0.5, 0.5) - centre).norm() < (mid_fold - centre).norm());
                } else {
                    assert!(sm.fold.is_none());
                    assert_relative_eq!(tl, sheet(m.corners[0]), epsilon = 1e-9);
                    assert_relative_eq!(tr, sheet(m.corners[1]), epsilon = 1e-9);
                }
                // Inside the face.
                for c in sm.corners {
                    assert!(c.x >= -1e-9 && c.x <= layout.size_mm[0] + 1e-9);
                    assert!(c.y >= -1e-9 && c.y <= layout.size_mm[1] + 1e-9);
                }
            }
        }
    }
}
