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

use super::errors::PlacementError;
use crate::error::Result;
use crate::target::{Target, TargetBuilder};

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
        design: &TargetBuilder,
        placement: &PlacementError,
        rng: &mut impl Rng,
    ) -> Result<Self> {
        placement.validate()?;
        let factor = 1.0 + placement.scale;
        let gates = design.scaled(factor).build()?;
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
    fn printed_corners_follow_the_placement_error() {
        let design = TargetBuilder::default();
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
