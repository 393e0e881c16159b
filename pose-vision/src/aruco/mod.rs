//! ArUco markers as OpenCV makes them: the DICT_4X4_100 dictionary and its decoding
//! ([`dictionary`]), and marker images pixel-identical to OpenCV's `generateImageMarker`
//! ([`marker_image()`]).
//!
//! Bits follow OpenCV: row-major, `1` = white, the inner 4 × 4 cells without the black
//! border; rotation `r` of a marker is `numpy.rot90(bits, r)`, `r` quarter turns
//! counter-clockwise.

pub mod bits;
pub mod cells;
pub mod dictionary;
pub mod marker_image;

pub use bits::Bits4x4;
pub use cells::CellRead;
pub use dictionary::{DICT_4X4_100, Dictionary, Identified};
pub use marker_image::{marker_image, nearest_source_index};
