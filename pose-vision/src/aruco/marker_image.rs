//! Marker images pixel-identical to OpenCV's `Dictionary::generateImageMarker`.
//!
//! OpenCV draws the marker one pixel per cell — a black `(4 + 2·border)`-cell square with the
//! inner bits at 255 — and resizes it to the requested side with `INTER_NEAREST`. Its nearest
//! neighbour (`resizeNN` in imgproc/src/resize.cpp) takes, for output index `x`, the source
//! index `min(cvFloor(x * ifx), src − 1)` with `ifx = 1. / fx` and `fx = (double)dst / src`,
//! all in `double`. [`nearest_source_index`] does the same operations in `f64`, so the rounding
//! matches too: for a 6-cell marker at 34 pixels, pixel 17 maps to cell 2 (`17 · (1 / (34 / 6))`
//! is just below 3 in floating point), where exact arithmetic would give cell 3.

use super::dictionary::Dictionary;
use crate::error::{Result, VisionError};
use crate::image::GrayImage;

/// Largest side accepted by [`marker_image`], in pixels (a 10 000 × 10 000 image is 100 MB).
pub const MAX_SIDE_PX: usize = 10_000;

/// Largest border accepted by [`marker_image`], in cells.
pub const MAX_BORDER_BITS: usize = 16;

/// OpenCV's `INTER_NEAREST` source index of output index `x` for a resize from `src` to `dst`
/// samples (`src`, `dst` > 0).
///
/// ```
/// use pose_vision::aruco::nearest_source_index;
/// let starts: Vec<usize> = (0..6)
///     .map(|k| (0..7).position(|x| nearest_source_index(x, 6, 7) == k).unwrap())
///     .collect();
/// assert_eq!(starts, [0, 2, 3, 4, 5, 6]); // cv2.resize of 6 → 7 samples
/// ```
pub fn nearest_source_index(x: usize, src: usize, dst: usize) -> usize {
    let fx = dst as f64 / src as f64;
    let ifx = 1.0 / fx;
    // cvFloor; x·ifx ≥ 0, so truncation towards −∞ is `floor`.
    ((x as f64 * ifx).floor() as usize).min(src - 1)
}

/// Marker `id` of `dictionary` as OpenCV's `generateImageMarker(id, side_px, img,
/// border_bits)` draws it: `side_px × side_px`, black border `border_bits` cells wide, white
/// cells 255, black 0.
///
/// ```
/// use pose_vision::aruco::{DICT_4X4_100, marker_image};
/// let img = marker_image(&DICT_4X4_100, 0, 60, 1).unwrap();
/// assert_eq!((img.width(), img.height()), (60, 60));
/// // Id 0's first inner cell (row 0, column 0) is white; the border is black.
/// assert_eq!(img.get(15, 15), Some(255));
/// assert_eq!(img.get(5, 5), Some(0));
/// assert!(marker_image(&DICT_4X4_100, 100, 60, 1).is_err());
/// ```
///
/// # Errors
/// [`VisionError::InvalidParameter`] naming the argument: an id beyond the dictionary, a
/// border of 0 or above [`MAX_BORDER_BITS`] cells, a side below one pixel per cell
/// (`4 + 2·border_bits`) or above [`MAX_SIDE_PX`].
pub fn marker_image(
    dictionary: &Dictionary,
    id: u32,
    side_px: usize,
    border_bits: usize,
) -> Result<GrayImage> {
    let invalid = |name: &str, value: String, expected: String| VisionError::InvalidParameter {
        name: name.into(),
        value,
        expected,
    };
    let bits = dictionary.bits(id).ok_or_else(|| {
        invalid(
            "id",
            id.to_string(),
            format!(
                "{} has ids 0 to {}",
                dictionary.name(),
                dictionary.len().saturating_sub(1)
            ),
        )
    })?;
    if !(1..=MAX_BORDER_BITS).contains(&border_bits) {
        return Err(invalid(
            "border_bits",
            border_bits.to_string(),
            format!("the black border must be 1 to {MAX_BORDER_BITS} cells wide (OpenCV: 1)"),
        ));
    }
    let cells = 4 + 2 * border_bits;
    if !(cells..=MAX_SIDE_PX).contains(&side_px) {
        return Err(invalid(
            "side_px",
            side_px.to_string(),
            format!(
                "the side must be {cells} to {MAX_SIDE_PX} pixels: at least one pixel per cell \
                 of the {cells}-cell marker (4 bits + 2 × {border_bits} border)"
            ),
        ));
    }
    let index: Vec<usize> = (0..side_px)
        .map(|x| nearest_source_index(x, cells, side_px))
        .collect();
    let cell = |c: usize| c.checked_sub(border_bits).filter(|&i| i < 4);
    Ok(GrayImage::from_fn(side_px, side_px, |x, y| {
        match (cell(index[y]), cell(index[x])) {
            (Some(r), Some(c)) if bits.get(r, c) => 255,
            _ => 0,
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::DICT_4X4_100;

    /// FNV-1a 64 of the pixels, row-major.
    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    /// The first output index of each source index.
    fn starts(src: usize, dst: usize) -> Vec<usize> {
        (0..src)
            .map(|k| {
                (0..dst)
                    .position(|x| nearest_source_index(x, src, dst) == k)
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn nearest_index_matches_opencv_resize() {
        // cv2.resize(np.arange(n*n).reshape(n, n), (P, P), interpolation=INTER_NEAREST) in
        // OpenCV 5.1.0: the first output pixel of each source cell.
        let cases: [(usize, usize, &[usize]); 13] = [
            (6, 6, &[0, 1, 2, 3, 4, 5]),
            (6, 7, &[0, 2, 3, 4, 5, 6]),
            (6, 8, &[0, 2, 3, 4, 6, 7]),
            (6, 9, &[0, 2, 3, 5, 6, 8]),
            (6, 34, &[0, 6, 12, 18, 23, 29]),
            (6, 50, &[0, 9, 17, 25, 34, 42]),
            (6, 100, &[0, 17, 34, 50, 67, 84]),
            (6, 203, &[0, 34, 68, 102, 136, 170]),
            (8, 8, &[0, 1, 2, 3, 4, 5, 6, 7]),
            (8, 9, &[0, 2, 3, 4, 5, 6, 7, 8]),
            (8, 50, &[0, 7, 13, 19, 25, 32, 38, 44]),
            (8, 100, &[0, 13, 25, 38, 50, 63, 75, 88]),
            (8, 203, &[0, 26, 51, 77, 102, 127, 153, 178]),
        ];
        for (src, dst, expected) in cases {
            assert_eq!(starts(src, dst), expected, "{src} → {dst}");
        }
        // Where the floating-point rule parts from exact arithmetic: 17 · 6 / 34 = 3 exactly,
        // but 17 · (1 / (34 / 6)) is just below 3 in `double`, and OpenCV takes cell 2.
        let exact = |x: usize, src: usize, dst: usize| x * src / dst;
        assert_eq!(exact(17, 6, 34), 3);
        assert_eq!(nearest_source_index(17, 6, 34), 2);
    }

    #[test]
    fn pixel_identical_to_opencv_generate_image_marker() {
        // FNV-1a 64 of cv2.aruco.generateImageMarker(DICT_4X4_100, id, P, borderBits=B) in
        // OpenCV 5.1.0 (opencv-python-headless 5.1.0.95).
        let cases = [
            (0, 6, 1, 0x1031_7ECD_1CB1_4D19_u64),
            (0, 7, 1, 0xD1D9_C621_CDA2_8B3D),
            (17, 50, 1, 0x315A_D139_D08A_E6B5),
            (42, 100, 1, 0x4D39_2906_D6A2_5DFB),
            (99, 203, 1, 0x9D11_7D44_01DE_6B3F),
            (23, 200, 1, 0xF468_95F2_5653_A66B),
            (5, 37, 2, 0x2A35_FECB_43BA_4C48),
            (63, 8, 2, 0x0BA7_9C10_E5E0_BA48),
            (7, 1000, 1, 0x083A_1602_D05F_A752),
            (3, 301, 3, 0x2F5F_E779_A012_0727),
        ];
        for (id, side, border, hash) in cases {
            let img = marker_image(&DICT_4X4_100, id, side, border).unwrap();
            assert_eq!((img.width(), img.height()), (side, side));
            assert_eq!(
                fnv1a(img.pixels()),
                hash,
                "id {id}, {side} px, border {border}"
            );
        }
    }

    #[test]
    fn smallest_marker_is_its_cell_grid() {
        let img = marker_image(&DICT_4X4_100, 0, 6, 1).unwrap();
        let bits = DICT_4X4_100.bits(0).unwrap();
        for y in 0..6 {
            for x in 0..6 {
                let inner = (1..5).contains(&x) && (1..5).contains(&y);
                let white = inner && bits.get(y - 1, x - 1);
                assert_eq!(img.get(x, y), Some(if white { 255 } else { 0 }));
            }
        }
    }

    #[test]
    fn bad_arguments_are_named() {
        let err = |id, side, border| {
            marker_image(&DICT_4X4_100, id, side, border)
                .unwrap_err()
                .to_string()
        };
        assert!(err(100, 60, 1).contains("id"));
        assert!(err(0, 5, 1).contains("side_px"));
        assert!(err(0, 7, 2).contains("at least one pixel per cell"));
        assert!(err(0, MAX_SIDE_PX + 1, 1).contains("side_px"));
        assert!(err(0, 60, 0).contains("border_bits"));
        assert!(err(0, 600, MAX_BORDER_BITS + 1).contains("border_bits"));
    }
}
