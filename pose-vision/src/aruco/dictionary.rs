//! DICT_4X4_100, bit-identical to OpenCV's, and OpenCV's rule for identifying a read bit grid.
//!
//! # OpenCV's error-correction rule
//! OpenCV's `Dictionary::identify` (objdetect/src/aruco/aruco_dictionary.cpp) accepts a read
//! grid for marker `m` when the smallest Hamming distance over the four rotations of `m` is at
//! most `int(double(maxCorrectionBits) * maxCorrectionRate)` — truncated towards zero — and it
//! returns the **first** id in dictionary order that passes, with the first rotation reaching
//! that smallest distance. DICT_4X4_100 has `maxCorrectionBits = 1` and the detector's default
//! `errorCorrectionRate` is 0.6, so the bound is `int(0.6) = 0`: **only exact matches** are
//! accepted. With rate 1.0 the bound is 1 bit; since the dictionary's minimum distance is 3
//! (see [`Dictionary::min_distance`]), at most one marker lies within 1 bit of any grid.

use super::bits::Bits4x4;
use super::cells::CellRead;

/// OpenCV's default `DetectorParameters::errorCorrectionRate`.
pub const OPENCV_ERROR_CORRECTION_RATE: f64 = 0.6;

/// Rotation-0 codes of OpenCV's DICT_4X4_100 (the first 100 markers of DICT_4X4_1000), as
/// `Bits4x4` codes: the first two bytes of each row of OpenCV's `bytesList` (OpenCV 5.1.0).
const DICT_4X4_100_CODES: [u16; 100] = [
    0xB532, 0x0F9A, 0x332D, 0x9946, 0x549E, 0x79CD, 0x9E2E, 0xC4F2, 0xFEDA, 0xCF56, 0xF991, 0x11A7,
    0x0EB7, 0x2A0F, 0x24B1, 0x263E, 0x4665, 0x6600, 0x6C5E, 0x76AF, 0x868B, 0xB02B, 0xCCD5, 0xDD82,
    0xFE47, 0x9471, 0xACE4, 0xA554, 0x2123, 0x346F, 0x4415, 0x57B2, 0x9ECF, 0xF0CB, 0x08AE, 0x0929,
    0x1875, 0x04FF, 0x0DF6, 0x1C5A, 0x1718, 0x2A28, 0x328C, 0x38B2, 0x24E8, 0x2EEB, 0x2D3F, 0x4B64,
    0x502E, 0x5013, 0x5194, 0x5568, 0x5D41, 0x5F97, 0x6801, 0x6867, 0x6124, 0x61E9, 0x6B12, 0x6FE5,
    0x67DF, 0x7E1B, 0x80A0, 0x8344, 0x8BA2, 0x937A, 0x846C, 0x852A, 0x859C, 0x9C89, 0x9FA1, 0xBB7C,
    0xBC04, 0xB65B, 0xBFC8, 0xB7AB, 0xCA1F, 0xC962, 0xD958, 0xD3D5, 0xCC98, 0xC7A0, 0xC537, 0xE95D,
    0xF925, 0xFBBB, 0xEE2A, 0xF74D, 0x3575, 0x8AAD, 0x7617, 0x0ACF, 0x064B, 0x2DC1, 0x49D8, 0x43F4,
    0x4F36, 0x4FD3, 0x69E4, 0x70C7,
];

/// A dictionary of 4 × 4 markers with OpenCV's error-correction bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dictionary {
    name: &'static str,
    codes: &'static [u16],
    max_correction_bits: u32,
}

/// OpenCV's `DICT_4X4_100`: 100 markers, `maxCorrectionBits = 1`.
pub const DICT_4X4_100: Dictionary = Dictionary {
    name: "DICT_4X4_100",
    codes: &DICT_4X4_100_CODES,
    max_correction_bits: 1,
};

/// A read grid matched to a marker of the dictionary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identified {
    /// The marker's id.
    pub id: u32,
    /// OpenCV's rotation: the read grid is the marker's bits turned `rotation` quarter turns
    /// counter-clockwise ([`Bits4x4::rotated`]). OpenCV's detector then rotates the candidate's
    /// corners by it, so that they come out TL, TR, BR, BL of the marker.
    pub rotation: u32,
    /// Hamming distance between the read grid and that rotation of the marker.
    pub distance: u32,
}

impl Dictionary {
    /// The dictionary's OpenCV name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Number of markers (ids are `0..len()`).
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// Whether the dictionary has no markers.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// OpenCV's `maxCorrectionBits` of the dictionary.
    pub fn max_correction_bits(&self) -> u32 {
        self.max_correction_bits
    }

    /// The bits of marker `id` at rotation 0 (as printed), or `None` beyond the dictionary.
    ///
    /// ```
    /// use pose_vision::aruco::DICT_4X4_100;
    /// let b = DICT_4X4_100.bits(0).unwrap();
    /// assert_eq!(b.rows(), [[1, 0, 1, 1], [0, 1, 0, 1], [0, 0, 1, 1], [0, 0, 1, 0]]);
    /// assert!(DICT_4X4_100.bits(100).is_none());
    /// ```
    pub fn bits(&self, id: u32) -> Option<Bits4x4> {
        self.codes
            .get(usize::try_from(id).ok()?)
            .map(|&c| Bits4x4::from_code(c))
    }

    /// OpenCV's `bytesList` row of marker `id`: for rotations 0–3 in turn, the two bytes of
    /// that rotation's code (byte `2r + b` is byte `b` of rotation `r`).
    pub fn bytes_list(&self, id: u32) -> Option<[u8; 8]> {
        let bits = self.bits(id)?;
        let mut out = [0u8; 8];
        for r in 0..4 {
            let [hi, lo] = bits.rotated(r).code().to_be_bytes();
            out[2 * r as usize] = hi;
            out[2 * r as usize + 1] = lo;
        }
        Some(out)
    }

    /// The largest Hamming distance `identify` accepts at this error-correction rate:
    /// `int(max_correction_bits × rate)`, truncated as OpenCV does (0 for DICT_4X4_100 at
    /// OpenCV's default rate 0.6). Negative or NaN rates give 0.
    ///
    /// ```
    /// use pose_vision::aruco::{DICT_4X4_100, dictionary::OPENCV_ERROR_CORRECTION_RATE};
    /// assert_eq!(DICT_4X4_100.max_correction_at(OPENCV_ERROR_CORRECTION_RATE), 0);
    /// assert_eq!(DICT_4X4_100.max_correction_at(1.0), 1);
    /// ```
    pub fn max_correction_at(&self, rate: f64) -> u32 {
        // `as` saturates: NaN and negatives give 0, like a refusal to correct anything.
        (f64::from(self.max_correction_bits) * rate) as u32
    }

    /// OpenCV's `getDistanceToId`: the smallest Hamming distance between `bits` and marker
    /// `id` over its four rotations (or rotation 0 alone), `None` beyond the dictionary.
    pub fn distance_to_id(&self, bits: Bits4x4, id: u32, all_rotations: bool) -> Option<u32> {
        let marker = self.bits(id)?;
        let turns = if all_rotations { 4 } else { 1 };
        (0..turns).map(|r| marker.rotated(r).hamming(bits)).min()
    }

    /// OpenCV's `identify` at the given error-correction rate: the first marker, in id order,
    /// whose closest rotation is within [`Dictionary::max_correction_at`] bits of `bits`.
    ///
    /// ```
    /// use pose_vision::aruco::{DICT_4X4_100, dictionary::OPENCV_ERROR_CORRECTION_RATE};
    /// let seen = DICT_4X4_100.bits(7).unwrap().rotated(3);
    /// let m = DICT_4X4_100.identify(seen, OPENCV_ERROR_CORRECTION_RATE).unwrap();
    /// assert_eq!((m.id, m.rotation, m.distance), (7, 3, 0));
    /// // One wrong cell is refused at OpenCV's default rate.
    /// assert!(DICT_4X4_100.identify(seen.flipped(1, 2), OPENCV_ERROR_CORRECTION_RATE).is_none());
    /// ```
    pub fn identify(&self, bits: Bits4x4, rate: f64) -> Option<Identified> {
        self.identify_cells(CellRead::certain(bits), rate)
    }

    /// [`Dictionary::identify`] of cells that may read as neither colour (OpenCV's `identify`
    /// over cell ratios, see [`CellRead`]): each such cell is an error against every marker.
    pub fn identify_cells(&self, cells: CellRead, rate: f64) -> Option<Identified> {
        let bound = self.max_correction_at(rate);
        // A turn moves cells without changing them, so marker turned r against the read grid
        // differs as the marker does against the grid turned back by r: four turns of the read
        // grid, once, instead of four of each of the dictionary's markers.
        let turned_back: [CellRead; 4] = std::array::from_fn(|r| cells.rotated((4 - r as u32) % 4));
        self.codes.iter().zip(0u32..).find_map(|(&code, id)| {
            let marker = Bits4x4::from_code(code);
            // The first rotation reaching the smallest distance, as OpenCV's strict `<`.
            let (distance, rotation) = (0..4)
                .map(|r| (turned_back[r as usize].distance(marker), r))
                .min()?;
            (distance <= bound).then_some(Identified {
                id,
                rotation,
                distance,
            })
        })
    }

    /// The dictionary's minimum distance: the smallest Hamming distance between two markers
    /// over all relative rotations, and between a marker and its own other rotations (3 for
    /// DICT_4X4_100). A dictionary can correct `(d − 1) / 2` bits without ambiguity.
    pub fn min_distance(&self) -> u32 {
        let markers: Vec<Bits4x4> = self.codes.iter().map(|&c| Bits4x4::from_code(c)).collect();
        let mut best = u32::MAX;
        for (i, a) in markers.iter().enumerate() {
            for r in 1..4 {
                best = best.min(a.hamming(a.rotated(r)));
            }
            for b in &markers[i + 1..] {
                for r in 0..4 {
                    best = best.min(a.hamming(b.rotated(r)));
                }
            }
        }
        best
    }

    /// The first `n` markers alone (tests of ids beyond a dictionary).
    #[cfg(test)]
    pub(crate) fn first(self, n: usize) -> Dictionary {
        Dictionary {
            codes: &self.codes[..n.min(self.codes.len())],
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OpenCV's export of the dictionary, beside the repository (`../shared/data`): compared
    /// when present, never read by the product.
    fn opencv_export() -> Option<serde_json::Value> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/data/aruco_dict_4x4_100.json");
        match std::fs::read_to_string(&path) {
            Ok(text) => Some(serde_json::from_str(&text).expect("the export is valid JSON")),
            Err(e) => {
                eprintln!(
                    "skipped: OpenCV's dictionary export {} is not readable ({e})",
                    path.display()
                );
                None
            }
        }
    }

    #[test]
    fn bit_identical_to_opencv_export_in_every_rotation() {
        let Some(v) = opencv_export() else { return };
        assert_eq!(v["name"], DICT_4X4_100.name());
        assert_eq!(v["max_correction_bits"], DICT_4X4_100.max_correction_bits());
        assert_eq!(v["marker_size"], 4);
        let markers = v["markers"].as_array().expect("markers");
        assert_eq!(markers.len(), DICT_4X4_100.len());
        for (i, m) in markers.iter().enumerate() {
            let id = u32::try_from(i).unwrap();
            assert_eq!(m["id"], id);
            let rows: Vec<Vec<u8>> = serde_json::from_value(m["bits"].clone()).unwrap();
            let ours = DICT_4X4_100.bits(id).unwrap().rows();
            assert_eq!(rows, ours.map(|r| r.to_vec()).to_vec(), "bits of id {id}");
            let bytes: Vec<u8> = serde_json::from_value(m["bytes_list"].clone()).unwrap();
            assert_eq!(
                bytes,
                DICT_4X4_100.bytes_list(id).unwrap(),
                "bytes of id {id}"
            );
        }
    }

    #[test]
    fn identify_matches_turning_each_marker_against_the_grid() {
        // The reference: each marker turned r times against the read grid, as OpenCV does.
        let reference = |bits: Bits4x4, rate: f64| {
            let bound = DICT_4X4_100.max_correction_at(rate);
            DICT_4X4_100
                .codes
                .iter()
                .zip(0u32..)
                .find_map(|(&code, id)| {
                    let marker = Bits4x4::from_code(code);
                    let (distance, rotation) =
                        (0..4).map(|r| (marker.rotated(r).hamming(bits), r)).min()?;
                    (distance <= bound).then_some((id, rotation, distance))
                })
        };
        for (rate, step) in [(0.6, 1), (0.0, 7), (1.0, 7)] {
            for code in (0..=u16::MAX).step_by(step) {
                let bits = Bits4x4::from_code(code);
                let found = DICT_4X4_100
                    .identify(bits, rate)
                    .map(|m| (m.id, m.rotation, m.distance));
                assert_eq!(found, reference(bits, rate), "{code:#06x} at {rate}");
            }
        }
    }

    #[test]
    fn every_id_decodes_in_every_rotation() {
        for id in 0..100 {
            let bits = DICT_4X4_100.bits(id).unwrap();
            for r in 0..4 {
                let m = DICT_4X4_100
                    .identify(bits.rotated(r), OPENCV_ERROR_CORRECTION_RATE)
                    .unwrap();
                assert_eq!((m.id, m.rotation, m.distance), (id, r, 0));
                assert_eq!(
                    DICT_4X4_100.distance_to_id(bits.rotated(r), id, true),
                    Some(0)
                );
            }
        }
    }

    #[test]
    fn flipped_bits_beyond_the_rule_are_refused() {
        for id in 0..100 {
            let bits = DICT_4X4_100.bits(id).unwrap();
            for r in 0..4 {
                let seen = bits.rotated(r);
                for cell in 0..16 {
                    let one = seen.flipped(cell / 4, cell % 4);
                    // OpenCV's default rate: bound int(1 × 0.6) = 0, so one wrong cell is
                    // refused — by every marker, not only this one.
                    assert_eq!(
                        DICT_4X4_100.identify(one, OPENCV_ERROR_CORRECTION_RATE),
                        None
                    );
                    // Rate 1: bound 1, and the minimum distance 3 leaves no ambiguity.
                    let m = DICT_4X4_100.identify(one, 1.0).unwrap();
                    assert_eq!((m.id, m.rotation, m.distance), (id, r, 1));
                    for other in (cell + 1)..16 {
                        let two = one.flipped(other / 4, other % 4);
                        if let Some(m) = DICT_4X4_100.identify(two, 1.0) {
                            assert_ne!(m.id, id, "two wrong cells must not decode as the marker");
                        }
                    }
                }
            }
        }
        assert_eq!(DICT_4X4_100.max_correction_at(f64::NAN), 0);
        assert_eq!(DICT_4X4_100.max_correction_at(-1.0), 0);
        assert_eq!(
            DICT_4X4_100.distance_to_id(Bits4x4::from_code(0), 100, true),
            None
        );
    }

    #[test]
    fn minimum_distance_is_three_and_matches_max_correction() {
        let d = DICT_4X4_100.min_distance();
        assert_eq!(d, 3);
        assert_eq!((d - 1) / 2, DICT_4X4_100.max_correction_bits());
        // No marker is rotation-symmetric: each self-distance is at least the minimum.
        for id in 0..100 {
            let b = DICT_4X4_100.bits(id).unwrap();
            assert!((1..4).all(|r| b.hamming(b.rotated(r)) >= d));
        }
    }
}
