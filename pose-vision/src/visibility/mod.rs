//! The paper's design claim, checked: from every direction within 90° of the target's axis, at
//! the experiment's distances (1–3 m), markers on at least two distinct non-parallel planes are
//! detectable — as a table over distance and camera (focal length).
//!
//! # The sweep
//! The camera sits at distance `d` from the target centre in direction `(θ, φ)` — `θ` the angle
//! from the axis (0° on the axis, 90° on the rim of the hemisphere), `φ` the azimuth from `+x`
//! towards `+y` — and looks at the target centre, with the image x axis along the azimuthal
//! direction `φ̂` and the image y axis (down) along `θ̂`, so the axis points up in the image
//! ([`camera_looking_at_centre`]). Directions run over a grid of `step_deg` in θ and φ, the rim
//! included ([`sweep_directions`]).
//!
//! A marker counts as detected when OpenCV's ArUco detector would find it: the gates of
//! [`crate::detectability`] — front-facing within the rule's viewing angle, not hidden by the
//! body, perimeter at least 0.03 × the image's larger side, corners 3 px from the border, at
//! least `min_cell_px` per cell for the bits (see [`DetectionRule`](crate::DetectionRule)).
//! Two markers are on **distinct non-parallel planes** when the angle between the lines of their
//! normals exceeds `plane_tol_deg`.
//!
//! # The report
//! One [`Cell`] per camera and distance: the fewest markers and planes over the directions,
//! how many directions fail the claim, the worst of them, and which image gate missed the
//! markers in the failing ones — the reason the text report gives, with its closed form.
//!
//! # Measured
//! [`analyse_measured`] also renders every view ([`crate::render`], the clean image at 2 × 2
//! supersampling by default) and runs the detector ([`crate::detect`]) on it, and sets the
//! markers and distinct planes found beside the rule's counts ([`MeasuredCell`]), with where
//! the two disagree ([`Agreement`]).

mod cell;
mod geometry;
mod measured;
mod measured_text;
mod params;
mod report;
mod text;
mod viewpoint;

pub use cell::{Cell, GateCounts, ViewResult, evaluate_view};
pub use geometry::{SURFACE_EPS_MM, distinct_planes, segment_hits_box};
pub use measured::{
    Agreement, MeasureParams, MeasuredCell, MeasuredSummary, MeasuredView, analyse_measured,
};
pub use params::{MIN_STEP_DEG, VisibilityParams};
pub use report::{CameraColumn, SweptView, VisibilityReport, analyse};
pub use viewpoint::{ViewPoint, camera_looking_at_centre, sweep_directions, view_direction};
