//! What a ray from the camera meets on the target: the body box or a marker (its black
//! border, its cells, its white quiet zone), nearest first.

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

/// The target's surfaces and the gray levels they show.
#[derive(Debug, Clone)]
pub(crate) struct Scene {
    pub markers: Vec<MarkerSurface>,
    half: Vector3<f64>,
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
        Ok(Self {
            markers,
            half: target.half_extents(),
            quiet: quiet_cells / 6.0,
        })
    }

    /// Drops the markers whose front cannot be seen from `origin`: no ray from there meets
    /// them (see [`Scene::trace`]'s front-only rule), so every later trace from `origin` is
    /// unchanged and faster.
    pub fn cull_for(&mut self, origin: &Vector3<f64>) {
        self.markers
            .retain(|m| (m.tl - origin).dot(&m.normal) < 0.0);
    }

    /// Ray parameter of the entry into the body box, if the ray `o + t·d` (t > 0) meets it.
    fn hit_box(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
        let (mut near, mut far) = (0.0_f64, f64::INFINITY);
        for i in 0..3 {
            if d[i].abs() < 1e-15 {
                if o[i].abs() > self.half[i] {
                    return None;
                }
                continue;
            }
            let (a, b) = ((-self.half[i] - o[i]) / d[i], (self.half[i] - o[i]) / d[i]);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        (near <= far && near > 0.0).then_some(near)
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
        let mut best = self.hit_box(o, d).map(|t| (t, Surface::Body));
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
