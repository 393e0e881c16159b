//! The error sources of the simulated experiment: every way the real rig differs from what its
//! calibration believes, and every noise of its sensors.
//!
//! None of them is added to a pose. Each acts where it acts in the real rig, and the estimate's
//! error comes out of the pipeline (true projection → noisy corners → PnP with the nominal
//! camera and target → frame change with the nominal registration):
//!
//! | source | field | paper default | why that size |
//! |---|---|---|---|
//! | corner localisation | `corner_noise` | σ = 0.23 px · max(1, (20 px / s)^0.5) | sub-pixel refined ArUco corners scatter ~0.2 px on markers of 20 px and more; a marker of side `s` px below that has few-pixel, blurred edges (0.46 px at 5 px) |
//! | focal length | `calibration.focal_scale` | +0.7 %, +0.7 % | a 640 × 480 calibration of a wide lens is good to 0.3–1 % in f |
//! | principal point | `calibration.principal_point_px` | (+1.5, −0.5) px | typically 1–5 px off for such a calibration |
//! | lens distortion | `calibration.distortion` | δk1 = −0.01 | what is left of a 4–5 mm lens's barrel distortion (k1 ≈ −0.1…−0.3) after calibration |
//! | marker placement | `placement.marker_sigma_mm`, `_deg` | 0.3 mm, 0.3° per marker and axis | 30 mm prints glued into 3D-printed pockets |
//! | target scale | `placement.scale` | +0.2 % | printer and 3D-printer scale error, 0.1–0.3 % |
//! | camera↔tracker | `camera_registration` | (0.1, −0.1, 0.1)°, (1, 0.5, 2) mm | registering a camera to a tracker through a handful of reference points |
//! | target↔probe | `probe_registration` | (1.0, 0.5, −0.8)°, (1.5, −1, 2) mm | the probe's place on the target from the CAD model of a bracket: about 1.4°, the top of the plausible range |
//! | time offset | `time_offset_s` | 10 ms | camera exposure against the tracker's time stamp; zero effect at stops |
//! | pose flips | `flip_probability` | 0.3 of single-plane views | a single plane leaves two PnP minima; LM falls into the mirrored one |
//! | tracker | `tracker` | σ = 7.5 µm + 3 µm/m, 0.005° | the AT960's MPE ±(15 µm + 6 µm/m) and the T-MAC's ±0.01° taken as 2σ |
//!
//! The defaults were tuned by running the pipeline until the camera's errors on the paper
//! scenario landed near the paper's Table 1, each magnitude kept within what the rig's parts
//! plausibly do.
//!
//! Missed markers are not a parameter of their own: which markers the detector finds follows
//! from the true geometry and the [`DetectionRule`](crate::DetectionRule).
//!
//! The systematic errors (calibration, placement scale, registration) are given as values, not
//! drawn: they are one rig's, fixed over a run. The per-marker placement errors are drawn once
//! per run from the run's rig seed; the noises once per frame.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::pose::Pose;

/// Largest registration rotation (degrees) and translation (mm) a scenario may give: far
/// beyond any registration, small enough that the rows stay away from gimbal lock.
pub const MAX_REGISTRATION: (f64, f64) = (10.0, 100.0);

/// Checks that `value` lies in `range`, naming `name`.
fn check(name: &str, value: f64, range: std::ops::RangeInclusive<f64>, what: &str) -> Result<()> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(VisionError::invalid(
            name,
            value,
            format!("{what} in [{}, {}]", range.start(), range.end()),
        ))
    }
}

/// [`check`] on every entry of an array, naming `name[i]`.
fn check_all(
    name: &str,
    values: &[f64],
    range: std::ops::RangeInclusive<f64>,
    what: &str,
) -> Result<()> {
    values
        .iter()
        .enumerate()
        .try_for_each(|(i, v)| check(&format!("{name}[{i}]"), *v, range.clone(), what))
}

/// Gaussian noise on each detected corner's pixel coordinates, larger on small markers:
/// `σ(s) = sigma_px · max(1, (reference_side_px / s)^exponent)`, `s` the marker's shortest side
/// in pixels, independently on u and v.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CornerNoise {
    /// σ on markers of at least `reference_side_px` (px, in [0, 10]).
    pub sigma_px: f64,
    /// The side below which the noise grows (px, in (0, 1000]).
    pub reference_side_px: f64,
    /// How fast it grows (in [0, 4]).
    pub exponent: f64,
}

impl Default for CornerNoise {
    fn default() -> Self {
        Self {
            sigma_px: 0.23,
            reference_side_px: 20.0,
            exponent: 0.5,
        }
    }
}

impl CornerNoise {
    /// No noise.
    pub fn none() -> Self {
        Self {
            sigma_px: 0.0,
            ..Self::default()
        }
    }

    /// σ (px) on the corners of a marker whose shortest side is `side_px` pixels.
    pub fn sigma(&self, side_px: f64) -> f64 {
        self.sigma_px
            * (self.reference_side_px / side_px)
                .powf(self.exponent)
                .max(1.0)
    }

    fn validate(&self) -> Result<()> {
        check(
            "corner_noise.sigma_px",
            self.sigma_px,
            0.0..=10.0,
            "a σ in px",
        )?;
        check(
            "corner_noise.reference_side_px",
            self.reference_side_px,
            f64::MIN_POSITIVE..=1000.0,
            "a marker side in px",
        )?;
        check(
            "corner_noise.exponent",
            self.exponent,
            0.0..=4.0,
            "an exponent",
        )
    }
}

/// How the true camera differs from its calibration (the nominal camera of the scenario):
/// `fx_true = fx·(1 + focal_scale[0])`, `fy_true = fy·(1 + focal_scale[1])`, the principal point
/// moved by `principal_point_px`, `distortion` added to the nominal coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationError {
    /// Relative focal-length errors along x and y (in [−0.5, 0.5]).
    pub focal_scale: [f64; 2],
    /// Principal-point offset (px, within ±100).
    pub principal_point_px: [f64; 2],
    /// Added to `[k1, k2, p1, p2, k3]` (each within ±1).
    pub distortion: [f64; 5],
}

impl Default for CalibrationError {
    fn default() -> Self {
        Self {
            focal_scale: [0.007, 0.007],
            principal_point_px: [1.5, -0.5],
            distortion: [-0.01, 0.0, 0.0, 0.0, 0.0],
        }
    }
}

impl CalibrationError {
    /// A perfect calibration.
    pub fn none() -> Self {
        Self {
            focal_scale: [0.0; 2],
            principal_point_px: [0.0; 2],
            distortion: [0.0; 5],
        }
    }

    /// The true camera of a rig whose calibration is `nominal`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the field when the error is out of range.
    pub fn true_camera(&self, nominal: &Camera) -> Result<Camera> {
        self.validate()?;
        let d = nominal.distortion();
        Camera::new(
            nominal.fx() * (1.0 + self.focal_scale[0]),
            nominal.fy() * (1.0 + self.focal_scale[1]),
            nominal.cx() + self.principal_point_px[0],
            nominal.cy() + self.principal_point_px[1],
            nominal.width(),
            nominal.height(),
            std::array::from_fn(|i| d[i] + self.distortion[i]),
        )
    }

    fn validate(&self) -> Result<()> {
        check_all(
            "calibration.focal_scale",
            &self.focal_scale,
            -0.5..=0.5,
            "a relative error",
        )?;
        check_all(
            "calibration.principal_point_px",
            &self.principal_point_px,
            -100.0..=100.0,
            "an offset in px",
        )?;
        check_all(
            "calibration.distortion",
            &self.distortion,
            -1.0..=1.0,
            "a coefficient change",
        )
    }
}

/// How the printed target differs from its CAD model: each marker sits off its place by a
/// small rigid motion (about its centre, drawn per marker and axis from N(0, σ²)), and the whole
/// target is scaled by `1 + scale` about its centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlacementError {
    /// σ of each marker's offset along each axis (mm, in [0, 5]).
    pub marker_sigma_mm: f64,
    /// σ of each marker's rotation about each axis (degrees, in [0, 5]).
    pub marker_sigma_deg: f64,
    /// Relative scale error of the whole target (in [−0.1, 0.1]).
    pub scale: f64,
}

impl Default for PlacementError {
    fn default() -> Self {
        Self {
            marker_sigma_mm: 0.3,
            marker_sigma_deg: 0.3,
            scale: 0.002,
        }
    }
}

impl PlacementError {
    /// The target exactly as designed.
    pub fn none() -> Self {
        Self {
            marker_sigma_mm: 0.0,
            marker_sigma_deg: 0.0,
            scale: 0.0,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        check(
            "placement.marker_sigma_mm",
            self.marker_sigma_mm,
            0.0..=5.0,
            "a σ in mm",
        )?;
        check(
            "placement.marker_sigma_deg",
            self.marker_sigma_deg,
            0.0..=5.0,
            "a σ in degrees",
        )?;
        check(
            "placement.scale",
            self.scale,
            -0.1..=0.1,
            "a relative error",
        )
    }
}

/// A registration error: the rigid motion from the true frame into the nominal one, as a
/// rotation vector (axis × angle, degrees) and a translation (mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Registration {
    /// Rotation vector (degrees); its norm at most [`MAX_REGISTRATION`]`.0`.
    pub rotation_deg: [f64; 3],
    /// Translation (mm); each entry within ±[`MAX_REGISTRATION`]`.1`.
    pub translation_mm: [f64; 3],
}

impl Default for Registration {
    /// None.
    fn default() -> Self {
        Self {
            rotation_deg: [0.0; 3],
            translation_mm: [0.0; 3],
        }
    }
}

impl Registration {
    /// The paper scenario's camera↔tracker registration error.
    pub fn paper_camera() -> Self {
        Self {
            rotation_deg: [0.1, -0.1, 0.1],
            translation_mm: [1.0, 0.5, 2.0],
        }
    }

    /// The paper scenario's target↔probe registration error.
    pub fn paper_probe() -> Self {
        Self {
            rotation_deg: [1.0, 0.5, -0.8],
            translation_mm: [1.5, -1.0, 2.0],
        }
    }

    /// The error as a pose (true frame → nominal frame).
    pub fn pose(&self) -> Pose {
        let r = Vector3::from(self.rotation_deg.map(f64::to_radians));
        Pose::new(Rotation3::from_scaled_axis(r), self.translation_mm.into())
    }

    fn validate(&self, name: &str) -> Result<()> {
        let (max_deg, max_mm) = MAX_REGISTRATION;
        check_all(
            &format!("{name}.rotation_deg"),
            &self.rotation_deg,
            -max_deg..=max_deg,
            "a rotation-vector entry in degrees",
        )?;
        let angle = Vector3::from(self.rotation_deg).norm();
        check(
            &format!("{name}.rotation_deg"),
            angle,
            0.0..=max_deg,
            "a rotation angle (the vector's norm) in degrees",
        )?;
        check_all(
            &format!("{name}.translation_mm"),
            &self.translation_mm,
            -max_mm..=max_mm,
            "an offset in mm",
        )
    }
}

/// The laser tracker's measurement noise: Gaussian on each position axis with
/// `σ = sigma_mm + sigma_mm_per_m · range`, and on each rotation axis of the probe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerNoise {
    /// Constant part of the position σ (mm, in [0, 1]).
    pub sigma_mm: f64,
    /// Range-proportional part (mm per m of range, in [0, 1]).
    pub sigma_mm_per_m: f64,
    /// σ of the probe's orientation about each axis (degrees, in [0, 1]).
    pub sigma_deg: f64,
}

impl Default for TrackerNoise {
    fn default() -> Self {
        Self {
            sigma_mm: 0.0075,
            sigma_mm_per_m: 0.003,
            sigma_deg: 0.005,
        }
    }
}

impl TrackerNoise {
    /// A perfect tracker.
    pub fn none() -> Self {
        Self {
            sigma_mm: 0.0,
            sigma_mm_per_m: 0.0,
            sigma_deg: 0.0,
        }
    }

    /// The position σ (mm) at `range_mm` from the tracker.
    pub fn sigma_position_mm(&self, range_mm: f64) -> f64 {
        self.sigma_mm + self.sigma_mm_per_m * range_mm / 1000.0
    }

    fn validate(&self) -> Result<()> {
        check("tracker.sigma_mm", self.sigma_mm, 0.0..=1.0, "a σ in mm")?;
        check(
            "tracker.sigma_mm_per_m",
            self.sigma_mm_per_m,
            0.0..=1.0,
            "a σ in mm per m",
        )?;
        check(
            "tracker.sigma_deg",
            self.sigma_deg,
            0.0..=1.0,
            "a σ in degrees",
        )
    }
}

/// Every error source of the experiment (see the [module docs](self) for the defaults, which
/// are the paper scenario's). A scenario file may give any subset of the fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ErrorSources {
    /// Corner localisation noise.
    pub corner_noise: CornerNoise,
    /// The true camera against its calibration.
    pub calibration: CalibrationError,
    /// The printed target against its CAD model.
    pub placement: PlacementError,
    /// True camera frame → nominal camera frame (= the tracker's user frame).
    pub camera_registration: Registration,
    /// True probe frame → its nominal place on the target.
    pub probe_registration: Registration,
    /// The image is taken at `t + time_offset_s` while the tracker reports `t` (s, within ±1).
    pub time_offset_s: f64,
    /// Probability that a view whose markers all lie on one plane starts LM from that plane's
    /// mirrored pose (in [0, 1]).
    pub flip_probability: f64,
    /// The tracker's noise.
    pub tracker: TrackerNoise,
}

impl Default for ErrorSources {
    fn default() -> Self {
        Self {
            corner_noise: CornerNoise::default(),
            calibration: CalibrationError::default(),
            placement: PlacementError::default(),
            camera_registration: Registration::paper_camera(),
            probe_registration: Registration::paper_probe(),
            time_offset_s: 0.01,
            flip_probability: 0.3,
            tracker: TrackerNoise::default(),
        }
    }
}

impl ErrorSources {
    /// Every source off: the estimate equals the truth.
    pub fn none() -> Self {
        Self {
            corner_noise: CornerNoise::none(),
            calibration: CalibrationError::none(),
            placement: PlacementError::none(),
            camera_registration: Registration::default(),
            probe_registration: Registration::default(),
            time_offset_s: 0.0,
            flip_probability: 0.0,
            tracker: TrackerNoise::none(),
        }
    }

    /// Only `source` as it is in `self`, every other source off.
    pub fn only(&self, source: Source) -> Self {
        let mut out = Self::none();
        match source {
            Source::CornerNoise => out.corner_noise = self.corner_noise.clone(),
            Source::FocalLength => out.calibration.focal_scale = self.calibration.focal_scale,
            Source::PrincipalPoint => {
                out.calibration.principal_point_px = self.calibration.principal_point_px;
            }
            Source::Distortion => out.calibration.distortion = self.calibration.distortion,
            Source::MarkerPlacement => {
                out.placement = PlacementError {
                    scale: 0.0,
                    ..self.placement.clone()
                };
            }
            Source::TargetScale => out.placement.scale = self.placement.scale,
            Source::CameraRegistration => {
                out.camera_registration = self.camera_registration.clone();
            }
            Source::ProbeRegistration => out.probe_registration = self.probe_registration.clone(),
            Source::TimeOffset => out.time_offset_s = self.time_offset_s,
            Source::Flips => out.flip_probability = self.flip_probability,
            Source::Tracker => out.tracker = self.tracker.clone(),
        }
        out
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the field's path below the error sources
    /// (`corner_noise.sigma_px`, `camera_registration.rotation_deg[2]`, …) and its range.
    pub fn validate(&self) -> Result<()> {
        self.corner_noise.validate()?;
        self.calibration.validate()?;
        self.placement.validate()?;
        self.camera_registration.validate("camera_registration")?;
        self.probe_registration.validate("probe_registration")?;
        check(
            "time_offset_s",
            self.time_offset_s,
            -1.0..=1.0,
            "a time offset in s",
        )?;
        check(
            "flip_probability",
            self.flip_probability,
            0.0..=1.0,
            "a probability",
        )?;
        self.tracker.validate()
    }
}

/// One error source, for switching the sources on one at a time ([`ErrorSources::only`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// [`ErrorSources::corner_noise`].
    CornerNoise,
    /// [`CalibrationError::focal_scale`].
    FocalLength,
    /// [`CalibrationError::principal_point_px`].
    PrincipalPoint,
    /// [`CalibrationError::distortion`].
    Distortion,
    /// [`PlacementError`]'s per-marker offsets and rotations.
    MarkerPlacement,
    /// [`PlacementError::scale`].
    TargetScale,
    /// [`ErrorSources::camera_registration`].
    CameraRegistration,
    /// [`ErrorSources::probe_registration`].
    ProbeRegistration,
    /// [`ErrorSources::time_offset_s`].
    TimeOffset,
    /// [`ErrorSources::flip_probability`].
    Flips,
    /// [`ErrorSources::tracker`].
    Tracker,
}

impl Source {
    /// Every source, in the order of the [module docs](self)' table.
    pub const ALL: [Source; 11] = [
        Source::CornerNoise,
        Source::FocalLength,
        Source::PrincipalPoint,
        Source::Distortion,
        Source::MarkerPlacement,
        Source::TargetScale,
        Source::CameraRegistration,
        Source::ProbeRegistration,
        Source::TimeOffset,
        Source::Flips,
        Source::Tracker,
    ];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Source::CornerNoise => "corner noise",
            Source::FocalLength => "focal length",
            Source::PrincipalPoint => "principal point",
            Source::Distortion => "distortion",
            Source::MarkerPlacement => "marker placement",
            Source::TargetScale => "target scale",
            Source::CameraRegistration => "camera↔tracker registration",
            Source::ProbeRegistration => "target↔probe registration",
            Source::TimeOffset => "time offset",
            Source::Flips => "pose flips",
            Source::Tracker => "tracker noise",
        }
    }
}

#[cfg(test)]
mod tests;
