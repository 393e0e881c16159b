//! A scenario: every parameter of a simulated experiment, as plain data (JSON).
//!
//! ```json
//! {
//!   "trajectory": {"duration_s": 6354, "samples": 63551, "…": "…"},
//!   "rig": {"camera_corner": "C7", "camera_standoff_mm": 1000, "…": "…"},
//!   "camera": {"fx": 400, "fy": 400, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
//!              "distortion": [0, 0, 0, 0, 0]},
//!   "target": {"marker_mm": 30, "…": "…"},
//!   "errors": {"corner_noise": {"sigma_px": 0.23}, "calibration": {"focal_scale": [0.007, 0.007]}, "…": "…"},
//!   "detection": {"min_cell_px": 0.7, "…": "…"},
//!   "pnp": {"min_markers": 1, "max_rmse_px": 5, "…": "…"},
//!   "rig_seed": null
//! }
//! ```
//!
//! Every field may be left out and takes the paper scenario's value ([`Scenario::paper`]), at
//! any depth: `{"errors": {"time_offset_s": 0.02}}` is the paper scenario with a 20 ms offset.
//! Unknown fields are refused, so a misspelt one is an error rather than a silent default.
//! `camera` is the **nominal** camera — what calibration believes; the true camera is it with
//! `errors.calibration` applied. `target` is the CAD design; the printed target is it with
//! `errors.placement` applied.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sins_solvers::lm::{LmError, LmParams};

use super::errors::ErrorSources;
use super::field_of_view::paper_camera;
use super::rig::RigParams;
use super::trajectory::TrajectoryParams;
use crate::camera::Camera;
use crate::detectability::DetectionRule;
use crate::error::{Result, VisionError};
use crate::pnp::{PnpError, PnpParams, PnpSolver};
use crate::target::TargetBuilder;

/// PnP as the simulated camera system runs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PnpSettings {
    /// Fewest detected markers for a pose (≥ 1; one marker's 4 coplanar corners determine a
    /// pose, as OpenCV's board estimation accepts); fewer make the frame missing.
    pub min_markers: usize,
    /// Largest reprojection RMSE (px, > 0) of an accepted pose; above it the frame is missing,
    /// as a camera system rejects a pose that does not explain its image (a wrong local
    /// minimum: with corner noise below 1 px a correct pose's RMSE stays below 1 px).
    pub max_rmse_px: f64,
    /// Object points count as planar when `σ3/σ2 <` this (in (0, 1)).
    pub planarity_threshold: f64,
    /// Levenberg–Marquardt's iteration limit.
    pub max_iters: u64,
    /// Relative cost-decrease tolerance.
    pub ftol: f64,
    /// Relative step tolerance.
    pub xtol: f64,
    /// Gradient tolerance.
    pub gtol: f64,
}

impl Default for PnpSettings {
    /// [`PnpParams::default`]'s settings, one marker suffices, poses above 5 px RMSE are
    /// rejected.
    fn default() -> Self {
        let p = PnpParams::default();
        Self {
            min_markers: 1,
            max_rmse_px: 5.0,
            planarity_threshold: p.planarity_threshold,
            max_iters: p.lm.max_iters,
            ftol: p.lm.ftol,
            xtol: p.lm.xtol,
            gtol: p.lm.gtol,
        }
    }
}

impl PnpSettings {
    /// The checked solver.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `min_markers`, `max_rmse_px` or the LM setting
    /// at fault.
    pub fn solver(&self) -> Result<PnpSolver> {
        let markers = crate::target::Target::paper().markers().len();
        if self.min_markers == 0 || self.min_markers > markers {
            return Err(VisionError::invalid(
                "min_markers",
                self.min_markers,
                format!("1 to {markers} markers per pose (the camera target has {markers})"),
            ));
        }
        if !(self.max_rmse_px.is_finite() && self.max_rmse_px > 0.0) {
            return Err(VisionError::invalid(
                "max_rmse_px",
                self.max_rmse_px,
                "a finite reprojection RMSE > 0 px",
            ));
        }
        let params = PnpParams {
            planarity_threshold: self.planarity_threshold,
            lm: LmParams {
                max_iters: self.max_iters,
                ftol: self.ftol,
                xtol: self.xtol,
                gtol: self.gtol,
                ..PnpParams::default().lm
            },
        };
        params.check().map_err(|err| match err {
            PnpError::Solver(LmError::InvalidParameter {
                name,
                value,
                requirement,
            }) => VisionError::invalid(name, value, requirement),
            other => other.into(),
        })
    }
}

/// Every parameter of a simulated experiment (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// The robot's run.
    pub trajectory: TrajectoryParams,
    /// Where camera, tracker, target and probe are.
    pub rig: RigParams,
    /// The nominal (calibrated) camera.
    pub camera: Camera,
    /// The target's CAD design.
    pub target: TargetBuilder,
    /// Every error source.
    pub errors: ErrorSources,
    /// The detector's gates, applied to the true geometry.
    pub detection: DetectionRule,
    /// The pose estimation.
    pub pnp: PnpSettings,
    /// Seed of the rig's random draws (the per-marker placement errors); `None` takes the
    /// simulation's seed, so each seed is another rig. Fix it to keep one printed target while
    /// the noise changes with the seed.
    pub rig_seed: Option<u64>,
}

impl Default for Scenario {
    fn default() -> Self {
        Self::paper()
    }
}

impl Scenario {
    /// The paper's experiment as this simulator assumes it: the paper's run, target and image
    /// size, the rig of [`super::rig`], the camera of [`super::field_of_view`] and the error
    /// sources of [`super::errors`], tuned so that the camera's errors land near the paper's
    /// Table 1.
    pub fn paper() -> Self {
        Self {
            trajectory: TrajectoryParams::default(),
            rig: RigParams::default(),
            camera: paper_camera(),
            target: TargetBuilder::default(),
            errors: ErrorSources::default(),
            detection: paper_detection(),
            pnp: PnpSettings::default(),
            rig_seed: None,
        }
    }

    /// The paper scenario with every error source off: the estimates equal the truth.
    pub fn ideal() -> Self {
        Self {
            errors: ErrorSources::none(),
            ..Self::paper()
        }
    }

    /// Parses a scenario from JSON; missing fields take the paper scenario's values.
    ///
    /// # Errors
    /// [`VisionError::Json`] naming the line and column of a wrong shape, an unknown field or an
    /// invalid camera. The values' ranges are checked by [`Scenario::validate`].
    pub fn from_json_str(s: &str) -> Result<Self> {
        Self::parse(s, "scenario JSON".into())
    }

    /// Reads a scenario file (see [`Scenario::from_json_str`]).
    ///
    /// # Errors
    /// [`VisionError::Io`] if it cannot be read, [`VisionError::Json`] naming the path.
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, format!("scenario file {}", path.display()))
    }

    fn parse(text: &str, context: String) -> Result<Self> {
        let fail = |source| VisionError::Json {
            context: context.clone(),
            source,
        };
        // serde reads a struct from an array too (`[]` would be the paper's scenario).
        let value: serde_json::Value = serde_json::from_str(text).map_err(fail)?;
        if !value.is_object() {
            return Err(fail(serde::de::Error::custom(
                "a scenario is a JSON object of sections ({\"camera\": …, \"trajectory\": …}), \
                 not an array or a value",
            )));
        }
        serde_json::from_value(value).map_err(fail)
    }

    /// Pretty JSON of every field.
    ///
    /// # Errors
    /// [`VisionError::Json`] (not expected: every value is finite once validated).
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|source| VisionError::Json {
            context: "scenario".into(),
            source,
        })
    }

    /// Checks every field's range, naming its path (`errors.corner_noise.sigma_px`,
    /// `trajectory.box_size_mm[2]`, `detection.min_cell_px`, `target`, …). [`super::Simulator::new`] does the same
    /// checks as it builds the experiment, and more (the geometry they imply).
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] or [`VisionError::Field`] with the field's path.
    pub fn validate(&self) -> Result<()> {
        super::simulate::Simulator::new(self, 0).map(|_| ())
    }
}

/// The paper scenario's detector: OpenCV's gates, and bits readable down to 0.7 px per cell
/// along a marker's shortest side. OpenCV has no such gate: it warps each candidate to 4 px per
/// cell by interpolation and reads the cells by majority, so its own limit is the perimeter
/// gate (a square marker of 4.8 px a side, 0.8 px per cell); a foreshortened facet marker whose
/// perimeter passes is taken as readable while its short side keeps 0.7 px per cell.
fn paper_detection() -> DetectionRule {
    DetectionRule {
        min_cell_px: 0.7,
        ..DetectionRule::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_partial_files() {
        for s in [Scenario::paper(), Scenario::ideal()] {
            let json = s.to_json_string().unwrap();
            assert_eq!(Scenario::from_json_str(&json).unwrap(), s);
        }
        let partial = Scenario::from_json_str(
            r#"{"errors": {"time_offset_s": 0.02, "corner_noise": {"sigma_px": 0.5}}, "rig_seed": 7}"#,
        )
        .unwrap();
        let mut expected = Scenario::paper();
        expected.errors.time_offset_s = 0.02;
        expected.errors.corner_noise.sigma_px = 0.5;
        expected.rig_seed = Some(7);
        assert_eq!(partial, expected);
        assert_eq!(Scenario::from_json_str("{}").unwrap(), Scenario::paper());
    }

    #[test]
    fn unknown_fields_and_bad_values_are_named() {
        for (json, needle) in [
            (r#"{"errors": {"corner_noise_px": 1}}"#, "corner_noise_px"),
            (r#"{"rig": {"camera_stand_off": 1}}"#, "camera_stand_off"),
            (r#"{"camera": {"fx": -1}}"#, "missing field"),
            ("[]", "a scenario is a JSON object"),
            (r#"{"pnp": {"min_markers": -1}}"#, "invalid value"),
            (r#"{"trajectory": {"samples": "many"}}"#, "invalid type"),
        ] {
            let err = Scenario::from_json_str(json).unwrap_err().to_string();
            assert!(err.contains(needle), "{json}: {err}");
        }
        let field = |json: &str| match Scenario::from_json_str(json).unwrap().validate() {
            Err(VisionError::InvalidParameter { name, .. }) => name,
            Err(VisionError::Field { field, .. }) => field,
            other => panic!("{json}: {other:?}"),
        };
        for (json, name) in [
            (
                r#"{"errors": {"corner_noise": {"sigma_px": -1}}}"#,
                "errors.corner_noise.sigma_px",
            ),
            (
                r#"{"errors": {"calibration": {"focal_scale": [0.9, 0]}}}"#,
                "errors.calibration.focal_scale[0]",
            ),
            (
                r#"{"trajectory": {"box_size_mm": [1140, 610, 0]}}"#,
                "trajectory.box_size_mm[2]",
            ),
            (
                r#"{"trajectory": {"orientation": {"amplitude_deg": [50, 0, 0]}}}"#,
                "trajectory.orientation.amplitude_deg[0]",
            ),
            (
                r#"{"rig": {"camera_standoff_mm": -5}}"#,
                "rig.camera_standoff_mm",
            ),
            (r#"{"target": {"tilt_deg": 95}}"#, "target"),
            (
                r#"{"detection": {"min_cell_px": -1}}"#,
                "detection.min_cell_px",
            ),
            (r#"{"pnp": {"min_markers": 0}}"#, "pnp.min_markers"),
            (r#"{"pnp": {"min_markers": 41}}"#, "pnp.min_markers"),
            (r#"{"pnp": {"ftol": -1}}"#, "pnp.ftol"),
            (r#"{"pnp": {"max_rmse_px": 0}}"#, "pnp.max_rmse_px"),
            (r#"{"trajectory": {"samples": 1}}"#, "trajectory.samples"),
            (
                r#"{"trajectory": {"samples": 1000000000}}"#,
                "trajectory.samples",
            ),
        ] {
            assert_eq!(field(json), name, "{json}");
        }
        assert!(Scenario::paper().validate().is_ok());
    }
}
