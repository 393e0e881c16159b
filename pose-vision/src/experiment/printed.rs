//! The camera target twice: as designed (the CAD model PnP uses) and as printed (where its
//! markers really are).
//!
//! The printed target is the design scaled by `1 + scale` about its centre, with every marker
//! moved off its place by its own small rigid motion about its centre
//! ([`PlacementError`]). The detector's gates ([`seen_markers`](crate::seen_markers)) are
//! applied to the scaled design, which [`TargetBuilder`] builds exactly (every length of the
//! layout scales); the per-marker motions of a few tenths of a millimetre move a marker across
//! a gate only where it sits on the gate's boundary, so they enter the corners the camera sees
//! but not the gates.

use nalgebra::{Rotation3, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::errors::PlacementError;
use crate::error::Result;
use crate::target::{Target, TargetBuilder};

/// The target's design: the numbers of a [`TargetBuilder`] on the paper's five faces
/// (`+z, +x, +y, −x, −y`, ids from 0). The defaults are the paper's target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetDesign {
    /// Body size along x, y, z (mm).
    pub body_mm: [f64; 3],
    /// Marker side (mm).
    pub marker_mm: f64,
    /// Tilt of the facets to their face (degrees, in (0, 90)).
    pub tilt_deg: f64,
    /// Planar markers per face: a `planar_grid × planar_grid` grid.
    pub planar_grid: usize,
    /// Centre-to-centre spacing of the planar grid (mm).
    pub planar_pitch_mm: f64,
    /// Tilted facets per face (0–4).
    pub tilted_per_face: usize,
    /// Distance from the body edge to a facet's outer edge (mm).
    pub edge_margin_mm: f64,
}

impl Default for TargetDesign {
    fn default() -> Self {
        let b = TargetBuilder::default();
        Self {
            body_mm: b.body_mm,
            marker_mm: b.marker_mm,
            tilt_deg: b.tilt_deg,
            planar_grid: b.planar_grid,
            planar_pitch_mm: b.planar_pitch_mm,
            tilted_per_face: b.tilted_per_face,
            edge_margin_mm: b.edge_margin_mm,
        }
    }
}

impl TargetDesign {
    /// The design with every length multiplied by `factor`.
    fn builder(&self, factor: f64) -> TargetBuilder {
        TargetBuilder {
            body_mm: self.body_mm.map(|v| v * factor),
            marker_mm: self.marker_mm * factor,
            tilt_deg: self.tilt_deg,
            planar_grid: self.planar_grid,
            planar_pitch_mm: self.planar_pitch_mm * factor,
            tilted_per_face: self.tilted_per_face,
            edge_margin_mm: self.edge_margin_mm * factor,
            ..TargetBuilder::default()
        }
    }

    /// The CAD model.
    ///
    /// # Errors
    /// [`crate::VisionError::InvalidTarget`] saying which constraint of the design fails.
    pub fn build(&self) -> Result<Target> {
        self.builder(1.0).build()
    }
}

/// The target as printed (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct PrintedTarget {
    /// The scaled design, for the detector's gates.
    gates: Target,
    /// Each marker's true corners TL, TR, BR, BL in the target frame (mm), in marker order.
    corners: Vec<[Vector3<f64>; 4]>,
}

impl PrintedTarget {
    /// Prints `design` with `placement`'s errors, drawing each marker's motion from `rng`
    /// (translation x, y, z then rotation vector x, y, z, marker by marker).
    ///
    /// # Errors
    /// [`crate::VisionError::InvalidParameter`] for a placement error out of range,
    /// [`crate::VisionError::InvalidTarget`] for a design that cannot be built.
    pub fn new(
        design: &TargetDesign,
        placement: &PlacementError,
        rng: &mut impl Rng,
    ) -> Result<Self> {
        placement.validate()?;
        let factor = 1.0 + placement.scale;
        let gates = design.builder(factor).build()?;
        let nominal = design.build()?;
        let mut normal = || rng.sample::<f64, _>(StandardNormal);
        let corners = nominal
            .markers()
            .iter()
            .map(|m| {
                let offset = Vector3::from_fn(|_, _| normal()) * placement.marker_sigma_mm;
                let turn =
                    Vector3::from_fn(|_, _| normal()) * placement.marker_sigma_deg.to_radians();
                let turn = Rotation3::from_scaled_axis(turn);
                m.corners
                    .map(|c| (m.centre + turn * (c - m.centre) + offset) * factor)
            })
            .collect();
        Ok(Self { gates, corners })
    }

    /// The design scaled as printed: the target the detector's gates see.
    pub fn gates(&self) -> &Target {
        &self.gates
    }

    /// The target as printed: the scaled design with every marker where it was printed, for
    /// the renderer.
    ///
    /// # Errors
    /// [`crate::VisionError::InvalidTarget`] when a printed marker is no longer a square's
    /// corners (not expected for the placement errors' ranges).
    pub fn as_target(&self) -> Result<Target> {
        self.gates.with_marker_corners(&self.corners)
    }

    /// The true corners of marker `index` (target frame, mm).
    ///
    /// # Panics
    /// If `index` is not a marker index of the design.
    pub fn corners(&self, index: usize) -> &[Vector3<f64>; 4] {
        &self.corners[index]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn default_design_is_the_paper_target_and_scaling_scales_every_corner() {
        let design = TargetDesign::default();
        assert_eq!(design.build().unwrap(), Target::paper());
        let scaled = design.builder(1.003).build().unwrap();
        for (a, b) in Target::paper().markers().iter().zip(scaled.markers()) {
            for (p, q) in a.corners.iter().zip(&b.corners) {
                assert_relative_eq!(p * 1.003, *q, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn printed_corners_follow_the_placement_error() {
        let design = TargetDesign::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let exact = PrintedTarget::new(&design, &PlacementError::none(), &mut rng).unwrap();
        for (i, m) in Target::paper().markers().iter().enumerate() {
            assert_eq!(exact.corners(i), &m.corners);
        }
        let placement = PlacementError {
            marker_sigma_mm: 0.3,
            marker_sigma_deg: 0.3,
            scale: 0.0,
        };
        let printed = PrintedTarget::new(&design, &placement, &mut rng).unwrap();
        // Each marker stays a rigid 30 mm square; its centre moves by ≈ 0.3·√3 mm on average.
        let mut moved = 0.0;
        for (i, m) in Target::paper().markers().iter().enumerate() {
            let c = printed.corners(i);
            assert_relative_eq!((c[1] - c[0]).norm(), 30.0, epsilon = 1e-9);
            assert_relative_eq!((c[2] - c[0]).norm(), 30.0 * 2f64.sqrt(), epsilon = 1e-9);
            moved += ((c[0] + c[2]) / 2.0 - m.centre).norm() / 40.0;
        }
        assert!((0.3..0.7).contains(&moved), "{moved}");
    }
}
