//! [`CellRead`]: a marker's 4 × 4 cells as an image reads them, each white, black or neither.

use super::Bits4x4;

/// The inner 4 × 4 cells of a candidate as read from an image, where a cell may read as
/// neither colour. OpenCV (4.11 and later) measures each cell's fraction `f` of white pixels
/// and compares it with `validBitIdThreshold` `t`: the cell matches a white bit when
/// `|f − 1| ≤ t` and a black one when `f ≤ t`. With OpenCV's `t = 0.49` a cell exactly half
/// white matches neither, and so counts as an error against every marker.
///
/// ```
/// use pose_vision::aruco::{Bits4x4, CellRead, DICT_4X4_100};
/// let bits = DICT_4X4_100.bits(7).unwrap();
/// // Every cell certain: the same as identifying the bits.
/// assert_eq!(DICT_4X4_100.identify_cells(CellRead::certain(bits), 0.6).unwrap().id, 7);
/// // Cell (0, 0) undecided: one error against marker 7, refused without correction.
/// let white = Bits4x4::from_code(bits.code() & 0x7fff);
/// let black = Bits4x4::from_code(!bits.code() & 0x7fff);
/// let read = CellRead::new(white, black);
/// assert!(DICT_4X4_100.identify_cells(read, 0.6).is_none());
/// assert_eq!(DICT_4X4_100.identify_cells(read, 1.0).unwrap().distance, 1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CellRead {
    /// The cells that match a white bit.
    white: Bits4x4,
    /// The cells that match a black bit.
    black: Bits4x4,
}

impl CellRead {
    /// The cells that match a white bit and those that match a black one (a cell in both
    /// matches either).
    pub fn new(white: Bits4x4, black: Bits4x4) -> Self {
        Self { white, black }
    }

    /// Every cell certain: white where `bits` is, black elsewhere.
    pub fn certain(bits: Bits4x4) -> Self {
        Self::new(bits, Bits4x4::from_code(!bits.code()))
    }

    /// The cells that match a white bit.
    pub fn white(self) -> Bits4x4 {
        self.white
    }

    /// `r` quarter turns counter-clockwise, as [`Bits4x4::rotated`].
    pub fn rotated(self, r: u32) -> Self {
        Self::new(self.white.rotated(r), self.black.rotated(r))
    }

    /// The number of cells that do not match `marker`'s: its white cells that do not read
    /// white and its black cells that do not read black (OpenCV's Hamming distance over cell
    /// ratios). For certain cells, the Hamming distance to the white cells.
    pub fn distance(self, marker: Bits4x4) -> u32 {
        let m = marker.code();
        ((m & !self.white.code()) | (!m & !self.black.code())).count_ones()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certain_cells_give_the_hamming_distance() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let (a, b) = (
                Bits4x4::from_code(state as u16),
                Bits4x4::from_code((state >> 16) as u16),
            );
            assert_eq!(CellRead::certain(a).distance(b), a.hamming(b));
            for r in 0..4 {
                assert_eq!(
                    CellRead::certain(a).rotated(r),
                    CellRead::certain(a.rotated(r))
                );
            }
        }
    }

    #[test]
    fn an_undecided_cell_is_an_error_against_either_colour_and_a_wildcard_matches_both() {
        let none = CellRead::new(Bits4x4::from_code(0), Bits4x4::from_code(0));
        assert_eq!(none.distance(Bits4x4::from_code(0)), 16);
        assert_eq!(none.distance(Bits4x4::from_code(0xffff)), 16);
        let both = CellRead::new(Bits4x4::from_code(0xffff), Bits4x4::from_code(0xffff));
        assert_eq!(both.distance(Bits4x4::from_code(0x1234)), 0);
    }
}
