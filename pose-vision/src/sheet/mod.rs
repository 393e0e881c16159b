//! Print-ready sheets of the camera target: one SVG per face at true scale in mm.
//!
//! - [`layout`]: where each marker lies on its face, in sheet mm, taken from the target's
//!   geometry; tilted markers unfolded onto the face about their fold line.
//! - [`svg`]: the SVG text of a face: face outline, markers cell by cell, ids, the face label,
//!   dashed fold lines and a scale bar.

pub mod layout;
pub mod svg;

pub use layout::{FaceLayout, SheetMarker, face_layouts};
pub use svg::{FaceSheet, face_sheets};
