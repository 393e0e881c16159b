//! Border following (Suzuki & Abe 1985) on a binary image with a zero frame, as OpenCV's
//! `findContours(…, RETR_LIST, CHAIN_APPROX_NONE)` does it: every border between an
//! 8-connected component of 1-pixels and a 0-region, as the list of its pixels.
//!
//! Only Suzuki–Abe's start condition of outer borders is used — a 1-pixel whose left neighbour
//! is 0 and that no border has passed yet — so every component's outer border is traced once
//! and most hole borders too (a hole's right-hand side starts one); that is all a marker
//! detector needs, since a marker's black frame is found by its outer border. Pixels on a
//! traced border become 2, which stops them from starting another trace.

/// Neighbour offsets in the framed image, counter-clockwise on screen (y down) from east.
fn offsets(stride: usize) -> [isize; 8] {
    let s = stride as isize;
    [1, 1 - s, -s, -1 - s, -1, s - 1, s, s + 1]
}

/// The same steps as (dx, dy).
const STEPS: [[i32; 2]; 8] = [
    [1, 0],
    [1, -1],
    [0, -1],
    [-1, -1],
    [-1, 0],
    [-1, 1],
    [0, 1],
    [1, 1],
];

/// Calls `found` with each border's pixels (image coordinates, without the frame), in raster
/// order of their start pixels. `image` is `(w + 2) × (h + 2)`, its frame 0, pixels 0 or 1; traced border
/// pixels are left at 2. `contour` is the caller's reusable buffer.
pub(crate) fn for_each_border(
    image: &mut [u8],
    w: usize,
    h: usize,
    contour: &mut Vec<[i32; 2]>,
    mut found: impl FnMut(&[[i32; 2]]),
) {
    let stride = w + 2;
    let dirs = offsets(stride);
    for y in 1..=h {
        let row = y * stride;
        let mut x = 1;
        while x <= w {
            // Skip 32 background pixels at a time, as four 64-bit words: most of a
            // thresholded frame is 0.
            let end = (x + 32).min(w + 1);
            if end == x + 32 && is_zero(&image[row + x..row + end]) {
                x = end;
                continue;
            }
            for at in (x..end).step_by(8) {
                let start = row + at;
                let n = (end - at).min(8);
                let mut starts = start_mask(&image[start - 1..start + n]);
                while starts != 0 {
                    let i = start + (starts.trailing_zeros() / 8) as usize;
                    starts &= starts - 1;
                    // A trace of this word may have passed the pixel since the mask was made.
                    if image[i] == 1 {
                        trace(image, i, stride, &dirs, contour);
                        found(contour);
                    }
                }
            }
            x = end;
        }
    }
}

/// Bit 0 of byte `k` of the result is set when `bytes[k + 1]` (up to 8 of them) is 1 and
/// `bytes[k]` is 0: the start condition for eight pixels at once. Pixels are 0, 1 or 2, so
/// bit 0 without bit 1 means 1, and either bit means not 0.
fn start_mask(bytes: &[u8]) -> u64 {
    const LSB: u64 = 0x0101_0101_0101_0101;
    let mut word = [0u8; 8];
    word[..bytes.len() - 1].copy_from_slice(&bytes[1..]);
    let v = u64::from_le_bytes(word);
    let ones = v & !(v >> 1) & LSB;
    let nonzero = (v | (v >> 1)) & LSB;
    let left_nonzero = (nonzero << 8) | u64::from(bytes[0] != 0);
    ones & !left_nonzero
}

/// Whether 32 bytes are all 0, by 64-bit words.
fn is_zero(bytes: &[u8]) -> bool {
    bytes.chunks_exact(8).fold(0u64, |acc, c| {
        acc | u64::from_ne_bytes(c.try_into().unwrap_or([1; 8]))
    }) == 0
}

/// Suzuki–Abe's step 3 from `start`, whose west neighbour is 0: the border's pixels into
/// `contour`, each marked 2. Coordinates follow the steps, so no pixel needs a division.
fn trace(
    image: &mut [u8],
    start: usize,
    stride: usize,
    dirs: &[isize; 8],
    contour: &mut Vec<[i32; 2]>,
) {
    contour.clear();
    // Image coordinates of the start (the frame is one pixel).
    let mut xy = [(start % stride) as i32 - 1, (start / stride) as i32 - 1];
    let at = |p: usize, d: usize| p.wrapping_add_signed(dirs[d % 8]);
    // 3.1: clockwise around the start from its west neighbour, the first 1-pixel.
    let Some(d1) = (0..8)
        .map(|k| (12 - k) % 8)
        .find(|&d| image[at(start, d)] != 0)
    else {
        image[start] = 2;
        contour.push(xy);
        return;
    };
    let first = at(start, d1);
    // 3.2–3.5: from the previous pixel, counter-clockwise around the current one.
    let (mut current, mut back) = (start, d1);
    loop {
        let mut d = back;
        let next = loop {
            d = (d + 1) % 8;
            let n = at(current, d);
            if image[n] != 0 {
                break n;
            }
        };
        image[current] = 2;
        contour.push(xy);
        if next == start && current == first {
            return;
        }
        let step = STEPS[d];
        xy = [xy[0] + step[0], xy[1] + step[1]];
        // The direction from `next` back to `current`.
        back = (d + 4) % 8;
        current = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn framed(rows: &[&str]) -> (Vec<u8>, usize, usize) {
        let (w, h) = (rows[0].len(), rows.len());
        let mut img = vec![0u8; (w + 2) * (h + 2)];
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.bytes().enumerate() {
                img[(y + 1) * (w + 2) + x + 1] = u8::from(c == b'#');
            }
        }
        (img, w, h)
    }

    fn borders(rows: &[&str]) -> Vec<Vec<(usize, usize)>> {
        let (mut img, w, h) = framed(rows);
        let mut out = Vec::new();
        let mut buf = Vec::new();
        for_each_border(&mut img, w, h, &mut buf, |c| {
            out.push(c.iter().map(|&[x, y]| (x as usize, y as usize)).collect());
        });
        out
    }

    #[test]
    fn a_filled_square_has_one_border_of_its_edge_pixels() {
        let b = borders(&["......", ".####.", ".####.", ".####.", ".####.", "......"]);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].len(), 12);
        assert_eq!(b[0][0], (1, 1));
        assert!(!b[0].contains(&(2, 2)));
    }

    #[test]
    fn isolated_pixels_lines_and_rings_end() {
        let b = borders(&["#.#", "...", "###"]);
        assert_eq!(b.len(), 3);
        assert_eq!(b[0], [(0, 0)]);
        // A one-pixel line is traced there and back.
        assert_eq!(b[2], [(0, 2), (1, 2), (2, 2), (1, 2)]);
        let ring = borders(&["#####", "#...#", "#...#", "#####"]);
        // The outer border, then the hole's from its right-hand side (already passed: none).
        assert_eq!(ring.len(), 1);
        assert_eq!(ring[0].len(), 14);
    }

    #[test]
    fn the_start_mask_marks_ones_after_zeros() {
        // Left neighbour, then 8 pixels.
        let m = start_mask(&[0, 1, 1, 0, 1, 2, 0, 2, 1]);
        assert_eq!(m, 1 | (1 << 24));
        assert_eq!(start_mask(&[1, 1, 0]), 0);
        assert_eq!(start_mask(&[2, 0, 1]), 1 << 8);
    }

    #[test]
    fn touching_the_image_edge_is_fine() {
        let b = borders(&["###", "###"]);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].len(), 6);
    }
}
