//! What a ray from the camera meets on the target: the body box, a wedge's side wall or a
//! marker (its black border, its cells, its white quiet zone), nearest first.
//!
//! A tilted marker sits on a wedge on its face: a triangular prism whose sloping face carries
//! the marker and its quiet zone, from the face plane (where the marker's lower edge lies) up
//! to the top of the quiet zone. The wedge's other visible faces are its back wall (square to
//! the face, facing the face's centre) and two triangular side walls, all body surface. Each
//! surface shows its front only: body and wedges are closed solids, so a ray that meets a back
//! side has met a front side nearer.

use nalgebra::Vector3;

use crate::aruco::{Bits4x4, Dictionary};
use crate::error::{Result, VisionError};
use crate::target::Target;

/// A marker as the ray caster sees it, in the target frame.
#[derive(Debug, Clone)]
pub(crate) struct MarkerSurface {
    pub id: u32,
    /// Top-left corner.
    tl: Vector3<f64>,
    /// TL → TR and TL → BL, each of the marker's side length.
    right: Vector3<f64>,
    down: Vector3<f64>,
    /// Outward unit normal.
    normal: Vector3<f64>,
    side_sq: f64,
    bits: Bits4x4,
}

/// A wall of a wedge: a convex planar polygon of body surface.
#[derive(Debug, Clone)]
struct Wall {
    /// The id of the marker on the wedge.
    owner: u32,
    vertices: Vec<Vector3<f64>>,
    /// Outward unit normal.
    normal: Vector3<f64>,
}

/// The target's surfaces and the gray levels they show.
#[derive(Debug, Clone)]
pub(crate) struct Scene {
    pub markers: Vec<MarkerSurface>,
    walls: Vec<Wall>,
    half: Vector3<f64>,
    /// Half extents of a box around everything (body and wedges): a ray that misses it
    /// meets nothing, which spares the background's rays the surface tests.
    bounds: Vector3<f64>,
    /// White margin around each marker's black square, as a fraction of its side.
    quiet: f64,
}

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Surface {
    /// The body box.
    Body,
    /// A marker's white quiet zone or white cell.
    White,
    /// A marker's black border or black cell.
    Black,
}

impl Scene {
    /// The scene of `target` with each marker's bits from `dictionary` and a quiet zone of
    /// `quiet_cells` cells (of 6 across the marker).
    pub fn new(target: &Target, dictionary: &Dictionary, quiet_cells: f64) -> Result<Self> {
        let markers = target
            .markers()
            .iter()
            .map(|m| {
                let bits = dictionary.bits(m.id).ok_or_else(|| {
                    VisionError::InvalidInput(format!(
                        "marker id {} is not in {}",
                        m.id,
                        dictionary.name()
                    ))
                })?;
                let [tl, tr, _, bl] = m.corners;
                Ok(MarkerSurface {
                    id: m.id,
                    tl,
                    right: tr - tl,
                    down: bl - tl,
                    normal: m.normal,
                    side_sq: (tr - tl).norm_squared(),
                    bits,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let quiet = quiet_cells / 6.0;
        let walls: Vec<Wall> = target
            .markers()
            .iter()
            .filter(|m| m.tilted)
            .flat_map(|m| wedge_walls(m, quiet * m.side_mm))
            .collect();
        let half = target.half_extents();
        let mut bounds = half;
        for p in walls.iter().flat_map(|w| &w.vertices) {
            bounds = bounds.sup(&p.abs());
        }
        // A printed marker may stand a little off its face: its quiet zone counts too.
        for m in &markers {
            for (a, b) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                let (a, b) = (
                    a * (1.0 + 2.0 * quiet) - quiet,
                    b * (1.0 + 2.0 * quiet) - quiet,
                );
                bounds = bounds.sup(&(m.tl + m.right * a + m.down * b).abs());
            }
        }
        Ok(Self {
            markers,
            walls,
            half,
            bounds: bounds.add_scalar(1e-6),
            quiet,
        })
    }

    /// The radius of a sphere about the target's origin that holds every surface.
    pub fn radius(&self) -> f64 {
        self.bounds.norm()
    }

    /// Drops the markers whose front cannot be seen from `origin`: no ray from there meets
    /// them (see [`Scene::trace`]'s front-only rule), so every later trace from `origin` is
    /// unchanged and faster.
    pub fn cull_for(&mut self, origin: &Vector3<f64>) {
        self.markers
            .retain(|m| (m.tl - origin).dot(&m.normal) < 0.0);
        self.walls
            .retain(|w| (w.vertices[0] - origin).dot(&w.normal) < 0.0);
    }

    /// Ray parameter of the entry into the body box, if the ray `o + t·d` (t > 0) meets it.
    fn hit_box(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
        hit_aabb(&self.half, o, d).filter(|&t| t > 0.0)
    }

    /// Ray parameter and marker-square fractions `(a, b)` (across, down) where the ray meets
    /// the front of marker `m` within its quiet zone.
    fn hit_marker(
        &self,
        m: &MarkerSurface,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
    ) -> Option<(f64, f64, f64)> {
        let facing = d.dot(&m.normal);
        if facing >= 0.0 {
            return None; // seen from behind or edge-on
        }
        let t = (m.tl - o).dot(&m.normal) / facing;
        if t <= 0.0 {
            return None;
        }
        let rel = o + d * t - m.tl;
        let (a, b) = (rel.dot(&m.right) / m.side_sq, rel.dot(&m.down) / m.side_sq);
        let range = -self.quiet..=1.0 + self.quiet;
        (range.contains(&a) && range.contains(&b)).then_some((t, a, b))
    }

    /// The nearest surface along the ray, with its ray parameter; `skip` leaves one marker out.
    pub fn trace(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        skip: Option<u32>,
    ) -> Option<(f64, Surface)> {
        // From outside the bounds, a ray that misses them meets nothing.
        let outside = (0..3).any(|i| o[i].abs() > self.bounds[i]);
        if outside && hit_aabb(&self.bounds, o, d).is_none() {
            return None;
        }
        let mut best = self.hit_box(o, d).map(|t| (t, Surface::Body));
        for w in &self.walls {
            if Some(w.owner) == skip {
                continue;
            }
            if let Some(t) = hit_wall(w, o, d)
                && best.is_none_or(|(tb, _)| t < tb)
            {
                best = Some((t, Surface::Body));
            }
        }
        for m in &self.markers {
            if Some(m.id) == skip {
                continue;
            }
            let Some((t, a, b)) = self.hit_marker(m, o, d) else {
                continue;
            };
            // A planar marker lies on the box face: at a tie the marker is what is seen.
            if best.is_some_and(|(tb, _)| t > tb + 1e-6) {
                continue;
            }
            best = Some((t, marker_surface(m.bits, a, b)));
        }
        best
    }
}

/// Ray parameter of the entry into the box `|p_i| ≤ half_i` (0 from inside), if the ray
/// `o + t·d` (t ≥ 0) meets it.
fn hit_aabb(half: &Vector3<f64>, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let (mut near, mut far) = (0.0_f64, f64::INFINITY);
    for i in 0..3 {
        if d[i].abs() < 1e-15 {
            if o[i].abs() > half[i] {
                return None;
            }
            continue;
        }
        let (a, b) = ((-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]);
        near = near.max(a.min(b));
        far = far.min(a.max(b));
    }
    (near <= far).then_some(near)
}

/// Ray parameter where the ray meets the front of wall `w`, if it does.
fn hit_wall(w: &Wall, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let facing = d.dot(&w.normal);
    if facing >= 0.0 {
        return None;
    }
    let t = (w.vertices[0] - o).dot(&w.normal) / facing;
    if t <= 0.0 {
        return None;
    }
    let p = o + d * t;
    // Inside a convex polygon: on one side of every edge (the vertices run one way round).
    let side = |k: usize| {
        let (a, b) = (w.vertices[k], w.vertices[(k + 1) % w.vertices.len()]);
        (b - a).cross(&(p - a)).dot(&w.normal)
    };
    let k = w.vertices.len();
    let inside = (0..k).all(|i| side(i) >= 0.0) || (0..k).all(|i| side(i) <= 0.0);
    inside.then_some(t)
}

/// The walls of tilted marker `m`'s wedge, whose sloping face carries the marker and a quiet
/// zone of `quiet_mm`: the back wall and the two side walls (see the module docs).
fn wedge_walls(m: &crate::target::Marker, quiet_mm: f64) -> [Wall; 3] {
    let [tl, tr, br, bl] = m.corners;
    let s = m.side_mm;
    let (across, up) = ((tr - tl) / s, (tl - bl) / s);
    let n = m.face.frame()[2];
    // The sloping face: the quiet zone's width, from the face plane (the lower edge's line)
    // to the top of the quiet zone.
    let (low_l, low_r) = (bl - across * quiet_mm, br + across * quiet_mm);
    let rise = up * (s + quiet_mm);
    let (top_l, top_r) = (low_l + rise, low_r + rise);
    let foot = |p: Vector3<f64>| p - n * (p - bl).dot(&n);
    let (foot_l, foot_r) = (foot(top_l), foot(top_r));
    let wall = |vertices: Vec<Vector3<f64>>, normal: Vector3<f64>| Wall {
        owner: m.id,
        vertices,
        normal,
    };
    [
        wall(
            vec![foot_l, foot_r, top_r, top_l],
            (foot_l - low_l).normalize(),
        ),
        wall(vec![low_l, top_l, foot_l], -across),
        wall(vec![low_r, top_r, foot_r], across),
    ]
}

/// The colour at fractions `(a, b)` of a marker square (outside `[0, 1]`: the quiet zone).
fn marker_surface(bits: Bits4x4, a: f64, b: f64) -> Surface {
    if !(0.0..1.0).contains(&a) || !(0.0..1.0).contains(&b) {
        return Surface::White;
    }
    let (col, row) = ((a * 6.0) as usize, (b * 6.0) as usize);
    let inner = |k: usize| (1..5).contains(&k);
    if inner(col) && inner(row) && bits.get(row - 1, col - 1) {
        Surface::White
    } else {
        Surface::Black
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::DICT_4X4_100;

    #[test]
    fn wedge_walls_stop_rays_and_hide_what_lies_behind() {
        // One cell of quiet zone: the +x facet's wedge (marker 4) spans y ∈ [−20, 20] and
        // reaches 35 mm up its slope, its back wall at x = 110 − 35·cos 60° = 92.5.
        let scene = Scene::new(&Target::paper(), &DICT_4X4_100, 1.0).unwrap();
        let o = Vector3::new(0.0, 0.0, 140.0);
        let (t, s) = scene.trace(&o, &Vector3::x(), None).unwrap();
        assert!((t - 92.5).abs() < 1e-9 && s == Surface::Body, "{t} {s:?}");
        // The side wall at y = −20, from −y, 15 mm above the face.
        let o = Vector3::new(100.0, -60.0, 140.0);
        let (t, _) = scene.trace(&o, &Vector3::y(), None).unwrap();
        assert!((t - 40.0).abs() < 1e-9, "{t}");
        // What the visibility of corners asks: the ray to a point behind the wall meets it
        // first (t < 1), unless the wall's own marker is skipped.
        let behind = Vector3::new(100.0, 30.0, 140.0);
        let d = behind - o;
        assert!(scene.trace(&o, &d, None).is_some_and(|(t, _)| t < 1.0));
        assert!(scene.trace(&o, &d, Some(4)).is_none());
        // From inside the wedge its own back wall is seen from behind and lets the ray
        // through, to the −x facet's back wall at x = −92.5.
        let inside = Vector3::new(100.0, 0.0, 128.0);
        let (t, _) = scene.trace(&inside, &-Vector3::x(), None).unwrap();
        assert!((t - 192.5).abs() < 1e-9, "{t}");
    }
}
