//! [`Bits4x4`]: the inner 4 × 4 cells of a marker as 16 bits.

/// The inner 4 × 4 cells of a marker, packed as OpenCV packs them: row-major, the first cell
/// (row 0, column 0) in the most significant bit, `1` = white.
///
/// ```
/// use pose_vision::aruco::Bits4x4;
/// let b = Bits4x4::from_rows([[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]);
/// assert_eq!(b.code(), 0x8001);
/// assert!(b.get(0, 0) && b.get(3, 3) && !b.get(0, 3));
/// // A quarter turn counter-clockwise moves the top-left cell to the bottom-left.
/// assert!(b.rotated(1).get(3, 0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Bits4x4(u16);

impl Bits4x4 {
    /// Cells per side.
    pub const SIDE: usize = 4;

    /// From the packed code (row-major, MSB first).
    pub const fn from_code(code: u16) -> Self {
        Self(code)
    }

    /// From rows of cells; any non-zero cell counts as white.
    pub fn from_rows(rows: [[u8; 4]; 4]) -> Self {
        Self::from_fn(|r, c| rows[r][c] != 0)
    }

    /// From a function of (row, column) giving `true` for white.
    pub fn from_fn(mut white: impl FnMut(usize, usize) -> bool) -> Self {
        let mut code = 0u16;
        for r in 0..4 {
            for c in 0..4 {
                code = (code << 1) | u16::from(white(r, c));
            }
        }
        Self(code)
    }

    /// The packed code.
    pub const fn code(self) -> u16 {
        self.0
    }

    /// Whether cell (row, column) is white; cells outside the grid are not.
    pub fn get(self, row: usize, col: usize) -> bool {
        row < 4 && col < 4 && self.0 & (0x8000 >> (4 * row + col)) != 0
    }

    /// The cells as rows, `1` = white.
    pub fn rows(self) -> [[u8; 4]; 4] {
        let mut out = [[0u8; 4]; 4];
        for (r, row) in out.iter_mut().enumerate() {
            for (c, cell) in row.iter_mut().enumerate() {
                *cell = u8::from(self.get(r, c));
            }
        }
        out
    }

    /// `r` quarter turns counter-clockwise (`numpy.rot90(bits, r)`; OpenCV's rotation `r` in
    /// `Dictionary::getBitsFromByteList`): cell `(i, j)` of the result is cell
    /// `(j, 3 − i)` of one turn's input.
    pub fn rotated(self, r: u32) -> Self {
        (0..r % 4).fold(self, |b, _| Self::from_fn(|i, j| b.get(j, 3 - i)))
    }

    /// The same cells with cell (row, column) inverted; cells outside the grid change nothing.
    pub fn flipped(self, row: usize, col: usize) -> Self {
        if row < 4 && col < 4 {
            Self(self.0 ^ (0x8000 >> (4 * row + col)))
        } else {
            self
        }
    }

    /// Number of cells in which `self` and `other` differ.
    pub fn hamming(self, other: Self) -> u32 {
        (self.0 ^ other.0).count_ones()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_four_turns_are_identity() {
        let rows = [[1, 0, 1, 1], [0, 1, 0, 1], [0, 0, 1, 1], [0, 0, 1, 0]];
        let b = Bits4x4::from_rows(rows);
        assert_eq!(b.rows(), rows);
        assert_eq!(b.rotated(4), b);
        assert_eq!(b.rotated(1).rotated(3), b);
        // numpy.rot90(rows, 1) = the last column read top-down becomes the first row.
        assert_eq!(b.rotated(1).rows()[0], [1, 1, 1, 0]);
        assert_eq!(b.flipped(2, 1).hamming(b), 1);
        assert_eq!(b.flipped(4, 0), b);
        assert!(!b.get(0, 4));
    }
}
