//! Border following (Suzuki & Abe 1985) on a binary image with a zero frame, as OpenCV's
//! `findContours(…, RETR_LIST, CHAIN_APPROX_NONE)` does it: every border between an
//! 8-connected component of 1-pixels and a 0-region, as the list of its pixels.
//!
//! Only Suzuki–Abe's start condition of outer borders is used — a 1-pixel whose left neighbour
//! is 0 and that no border has passed yet — so every component's outer border is traced once
//! and most hole borders too (a hole's right-hand side starts one); that is all a marker
//! detector needs, since a marker's black frame is found by its outer border.
//!
//! The image holds up to four binary images, one per bit (a [`Layer`]: the thresholds of four
//! window sizes), and each is followed on its own: a pixel of layer `k` is bit `k`, and a
//! border of layer `k` passing a pixel sets bit `k + 4`, which stops it from starting another
//! trace of that layer. One scan of the image finds the starts of every layer.

/// One binary image of the layered image: its pixel bit and its "border passed" bit.
#[derive(Debug, Clone, Copy)]
struct Layer {
    pixel: u8,
    passed: u8,
}

impl Layer {
    fn new(k: u32) -> Self {
        Self {
            pixel: 1 << k,
            passed: 1 << (k + 4),
        }
    }
}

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

/// The border follower's reusable buffers.
#[derive(Debug, Default)]
pub(crate) struct BorderFollower {
    /// The current border's pixels.
    contour: Vec<[i32; 2]>,
    /// One row's start bits, a byte per pixel (padded to whole words).
    starts: Vec<u8>,
}

impl BorderFollower {
    /// Calls `found(k, border)` with each border of layers `0..layers` (bits 0 to
    /// `layers − 1`; at most 4), as its pixels (image coordinates, without the frame): each
    /// layer's borders in raster order of their start pixels. `image` is `(w + 2) × (h + 2)`,
    /// its frame 0, the bits above `layers` 0 on entry; traced borders are left with their
    /// bits `k + 4` set.
    pub(crate) fn for_each_border(
        &mut self,
        image: &mut [u8],
        w: usize,
        h: usize,
        layers: u32,
        mut found: impl FnMut(usize, &[[i32; 2]]),
    ) {
        debug_assert!(layers <= 4);
        let stride = w + 2;
        let dirs = offsets(stride);
        let pixel_bits = (1u8 << layers) - 1;
        // The padding past `w` is never written, so it must start at 0.
        self.starts.clear();
        self.starts.resize(w.div_ceil(8) * 8, 0);
        for y in 1..=h {
            let row = y * stride;
            row_starts(&image[row..row + stride], pixel_bits, &mut self.starts[..w]);
            for (c, chunk) in self.starts.chunks_exact(8).enumerate() {
                let mut starts = u64::from_le_bytes(chunk.try_into().unwrap_or([0; 8]));
                while starts != 0 {
                    let bit = starts.trailing_zeros();
                    starts &= starts - 1;
                    let i = row + 1 + 8 * c + (bit / 8) as usize;
                    let layer = Layer::new(bit % 8);
                    // A trace of this row may have passed the pixel since its starts were
                    // found (a pixel's left neighbour never changes layers, so that is all).
                    if image[i] & layer.passed == 0 {
                        trace(image, i, stride, &dirs, layer, &mut self.contour);
                        found((bit % 8) as usize, &self.contour);
                    }
                }
            }
        }
    }
}

/// Suzuki–Abe's start condition of every layer in `pixel_bits` for each pixel of a framed
/// `row` (`w + 2` bytes) into `out` (`w` bytes): the layer's pixel bit set, its passed bit
/// clear, the left neighbour's pixel bit clear. Byte-wise, so it vectorises.
fn row_starts(row: &[u8], pixel_bits: u8, out: &mut [u8]) {
    for ((o, &here), &left) in out.iter_mut().zip(&row[1..]).zip(row) {
        *o = here & !left & !(here >> 4) & pixel_bits;
    }
}

/// Suzuki–Abe's step 3 in `layer` from `start`, whose west neighbour is 0: the border's pixels
/// into `contour`, each marked passed. Coordinates follow the steps, so no pixel needs a division.
fn trace(
    image: &mut [u8],
    start: usize,
    stride: usize,
    dirs: &[isize; 8],
    layer: Layer,
    contour: &mut Vec<[i32; 2]>,
) {
    contour.clear();
    // Image coordinates of the start (the frame is one pixel).
    let mut xy = [(start % stride) as i32 - 1, (start / stride) as i32 - 1];
    let at = |p: usize, d: usize| p.wrapping_add_signed(dirs[d % 8]);
    // 3.1: clockwise around the start from its west neighbour, the first 1-pixel.
    let Some(d1) = (0..8)
        .map(|k| (12 - k) % 8)
        .find(|&d| image[at(start, d)] & layer.pixel != 0)
    else {
        image[start] |= layer.passed;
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
            if image[n] & layer.pixel != 0 {
                break n;
            }
        };
        image[current] |= layer.passed;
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

    /// Each layer's borders of a layered image.
    fn layered_borders(
        mut img: Vec<u8>,
        w: usize,
        h: usize,
        layers: u32,
    ) -> Vec<Vec<Vec<(usize, usize)>>> {
        let mut out = vec![Vec::new(); layers as usize];
        BorderFollower::default().for_each_border(&mut img, w, h, layers, |k, c| {
            out[k].push(c.iter().map(|&[x, y]| (x as usize, y as usize)).collect());
        });
        out
    }

    fn borders(rows: &[&str]) -> Vec<Vec<(usize, usize)>> {
        let (img, w, h) = framed(rows);
        layered_borders(img, w, h, 1).remove(0)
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
    fn layers_are_followed_as_if_alone() {
        // Pseudo-random layers on an image wider than a word, so that starts share words.
        let (w, h) = (21, 13);
        let mut state = 7u32;
        let mut image = vec![0u8; (w + 2) * (h + 2)];
        for y in 1..=h {
            for x in 1..=w {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                image[y * (w + 2) + x] = ((state >> 20) & 0x0F) as u8;
            }
        }
        let together = layered_borders(image.clone(), w, h, 4);
        for (k, borders) in together.iter().enumerate() {
            let alone: Vec<u8> = image.iter().map(|&b| (b >> k) & 1).collect();
            assert_eq!(*borders, layered_borders(alone, w, h, 1)[0], "layer {k}");
            assert!(!borders.is_empty());
        }
    }

    #[test]
    fn touching_the_image_edge_is_fine() {
        let b = borders(&["###", "###"]);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].len(), 6);
    }
}
