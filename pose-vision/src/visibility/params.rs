//! What the sweep covers and when a marker counts: [`VisibilityParams`], checked before any work.

use serde::Serialize;

use crate::detectability::DetectionRule;
use crate::error::{Result, VisionError};
use crate::pose::MAX_DISTANCE_MM;
use crate::target::Target;

/// Finest direction grid, degrees: 129 601 directions per distance and camera, a hundred times
/// the default 5° grid's work (seconds for the default table, not minutes).
pub const MIN_STEP_DEG: f64 = 0.5;

/// Parameters of the visibility sweep; the defaults are the ones the report uses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibilityParams {
    /// When a marker counts as detected: OpenCV's ArUco gates, a viewing angle, the body's
    /// occlusion ([`crate::detectability`]).
    pub rule: DetectionRule,
    /// Grid step of the directions, in θ and φ (degrees); θ = 90° is always included.
    pub step_deg: f64,
    /// Camera distances from the target centre (mm).
    pub distances_mm: Vec<f64>,
    /// Normals whose lines are closer than this are one plane (degrees).
    pub plane_tol_deg: f64,
    /// How many of its worst directions each cell of the report lists.
    pub worst_listed: usize,
}

impl Default for VisibilityParams {
    fn default() -> Self {
        Self {
            rule: DetectionRule::default(),
            step_deg: 5.0,
            distances_mm: vec![1000.0, 2000.0, 3000.0],
            plane_tol_deg: 5.0,
            worst_listed: 5,
        }
    }
}

impl VisibilityParams {
    /// Checks the parameters for a sweep around `target`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the field (`step_deg`, `distances_mm[i]`,
    /// `plane_tol_deg`, or the rule's as `rule.min_cell_px` etc.) and its valid range.
    pub fn validate(&self, target: &Target) -> Result<()> {
        self.rule.validate().map_err(|e| match e {
            VisionError::InvalidParameter {
                name,
                value,
                expected,
            } => VisionError::InvalidParameter {
                name: format!("rule.{name}"),
                value,
                expected,
            },
            other => other,
        })?;
        if !(self.step_deg >= MIN_STEP_DEG && self.step_deg <= 90.0) {
            return Err(VisionError::invalid(
                "step_deg",
                self.step_deg,
                format!("must be in [{MIN_STEP_DEG}, 90] degrees"),
            ));
        }
        if self.distances_mm.is_empty() {
            return Err(VisionError::invalid(
                "distances_mm",
                "[]",
                "give at least one distance (mm)",
            ));
        }
        // From inside the body's bounding sphere the camera would look out through the body.
        let outside_mm = target.half_extents().norm();
        for (i, &d) in self.distances_mm.iter().enumerate() {
            if !(d.is_finite() && d > outside_mm && d <= MAX_DISTANCE_MM) {
                return Err(VisionError::invalid(
                    format!("distances_mm[{i}]"),
                    d,
                    format!(
                        "must be above {outside_mm:.1} mm, the target's half-diagonal (the \
                         camera outside the body), and at most {MAX_DISTANCE_MM:e} mm"
                    ),
                ));
            }
        }
        if !(self.plane_tol_deg >= 0.0 && self.plane_tol_deg < 90.0) {
            return Err(VisionError::invalid(
                "plane_tol_deg",
                self.plane_tol_deg,
                "must be in [0, 90) degrees",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(p: &VisibilityParams) -> String {
        match p.validate(&Target::paper()) {
            Err(VisionError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter for {p:?}, got {other:?}"),
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let d = VisibilityParams::default;
        assert!(d().validate(&Target::paper()).is_ok());
        for (p, field) in [
            (
                VisibilityParams {
                    step_deg: 0.0,
                    ..d()
                },
                "step_deg",
            ),
            (
                VisibilityParams {
                    step_deg: -5.0,
                    ..d()
                },
                "step_deg",
            ),
            (
                VisibilityParams {
                    step_deg: f64::NAN,
                    ..d()
                },
                "step_deg",
            ),
            (
                VisibilityParams {
                    distances_mm: vec![1000.0, 1e20],
                    ..d()
                },
                "distances_mm[1]",
            ),
            (
                VisibilityParams {
                    distances_mm: vec![],
                    ..d()
                },
                "distances_mm",
            ),
            (
                VisibilityParams {
                    distances_mm: vec![1000.0, f64::INFINITY],
                    ..d()
                },
                "distances_mm[1]",
            ),
            // Inside the 250 × 234 × 250 mm body's bounding sphere (radius 212 mm).
            (
                VisibilityParams {
                    distances_mm: vec![200.0],
                    ..d()
                },
                "distances_mm[0]",
            ),
            (
                VisibilityParams {
                    plane_tol_deg: 90.0,
                    ..d()
                },
                "plane_tol_deg",
            ),
            (
                VisibilityParams {
                    rule: DetectionRule {
                        max_view_angle_deg: 90.0,
                        ..DetectionRule::default()
                    },
                    ..d()
                },
                "rule.max_view_angle_deg",
            ),
            (
                VisibilityParams {
                    rule: DetectionRule {
                        min_cell_px: -1.0,
                        ..DetectionRule::default()
                    },
                    ..d()
                },
                "rule.min_cell_px",
            ),
        ] {
            assert_eq!(field_of(&p), field);
        }
    }
}
