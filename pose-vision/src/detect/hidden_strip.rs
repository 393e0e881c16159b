//! Whether a strip of a marker's black frame is hidden: a marker partly hidden along one side
//! is still read, but its corners are not where it is.
//!
//! When something hides a strip of width δ along one side of the frame (on the paper's target,
//! the body's edge in front of a ramp marker's lower edge), the contour follows the occluder's
//! edge and the refined side sits δ inside the true one, with two corners; the cells stay where
//! they are. Through the homography of the corners found, an edge between the frame (or a
//! black cell) and a white cell `j` cells in from that side is then expected `δ·(6 − j)/6`
//! farther in than it is seen. Each side is measured at each of its four data columns, at the
//! first white cell one or two cells in (a side whose columns are black that deep is not
//! measured), by the area rule of the corner refinement's edges (module `refine`), along the
//! line between the middles of the cells on either side of the edge; the side's δ is the mean
//! over its columns. Where nothing hides the frame δ comes out within a few tenths of a pixel
//! (see [`crate::frame::OutlierRule::hidden_strip_cells`] for the figures).

use nalgebra::Vector2;

use super::bilinear;
use super::decode::SquareToQuad;
use super::refine::edge_by_area;
use crate::aruco::Bits4x4;
use crate::image::GrayImage;

/// Pixels between profile samples.
const STEP_PX: f64 = 0.25;

/// Farthest a profile reaches from the expected edge, each way, pixels (the plateaus of a
/// sharp edge lie within a pixel or two of it).
const REACH_PX: f64 = 4.0;

/// The fewest pixels across a cell for its edge to be measured: under that the frame's two
/// edges blur into one.
const MIN_CELL_PX: f64 = 2.0;

/// How deep a side's edge is looked for: the first white cell within this many cells of it.
const MAX_DEPTH: usize = 2;

/// The widest strip of a marker's frame that seems hidden, along one of its sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HiddenStrip {
    /// Its width, px (near 0, or negative, for a whole frame).
    pub width_px: f64,
    /// The marker's cell width across that side, px.
    pub cell_px: f64,
}

/// The widest strip that seems hidden along a side of the frame of a marker with cells `bits`
/// (as printed, row 0 at the top) whose black square has corners `corners` (TL, TR, BR, BL of
/// the marker, sub-pixel), or `None` when no side can be measured (no white cell within two
/// cells of it, cells under 2 px, or outside the image).
///
/// ```
/// use nalgebra::Vector2;
/// use pose_vision::DICT_4X4_100;
/// use pose_vision::aruco::marker_image;
/// use pose_vision::detect::hidden_strip;
/// // Marker 7, 60 px (10 px cells), in a 20 px white margin: the frame is whole.
/// let image = marker_image(&DICT_4X4_100, 7, 60, 1).unwrap().with_margin(20, 255);
/// let corners = [(19.5, 19.5), (79.5, 19.5), (79.5, 79.5), (19.5, 79.5)]
///     .map(|(x, y)| Vector2::new(x, y));
/// let bits = DICT_4X4_100.bits(7).unwrap();
/// let strip = hidden_strip(&image, &corners, bits).unwrap();
/// assert!(strip.width_px.abs() < 0.05, "{strip:?}");
/// // The top side found 3 px too low, as if a strip of 3 px were hidden.
/// let cut = [(19.5, 22.5), (79.5, 22.5), (79.5, 79.5), (19.5, 79.5)]
///     .map(|(x, y)| Vector2::new(x, y));
/// let strip = hidden_strip(&image, &cut, bits).unwrap();
/// assert!((strip.width_px - 3.0).abs() < 0.1, "{strip:?}");
/// ```
pub fn hidden_strip(
    image: &GrayImage,
    corners: &[Vector2<f64>; 4],
    bits: Bits4x4,
) -> Option<HiddenStrip> {
    let map = SquareToQuad::new(corners)?;
    let at = |(u, v): (f64, f64)| {
        let (x, y) = map.apply(u / 6.0, v / 6.0);
        Vector2::new(x, y)
    };
    // Per side: the point `d` cells in from it at the middle of data column `k` (canonical
    // square of 6 × 6 cells), and the data cell (row, column) `j` cells in (j = 1, 2).
    type Point = fn(usize, f64) -> (f64, f64);
    type Cell = fn(usize, usize) -> (usize, usize);
    let sides: [(Point, Cell); 4] = [
        (|k, d| (k as f64 + 1.5, d), |k, j| (j - 1, k)),
        (|k, d| (6.0 - d, k as f64 + 1.5), |k, j| (k, 4 - j)),
        (|k, d| (k as f64 + 1.5, 6.0 - d), |k, j| (4 - j, k)),
        (|k, d| (d, k as f64 + 1.5), |k, j| (k, j - 1)),
    ];
    let mut thinnest: Option<HiddenStrip> = None;
    for (point, cell_at) in sides {
        let (mut hidden, mut cell, mut count) = (0.0, 0.0, 0usize);
        for k in 0..4 {
            // The first white cell in from the side, one or two cells deep: its edge toward
            // the side is expected `j` cells in.
            let Some(j) = (1..=MAX_DEPTH).find(|&j| {
                let (row, col) = cell_at(k, j);
                bits.get(row, col)
            }) else {
                continue;
            };
            let j = j as f64;
            let (dark, white) = (at(point(k, j - 0.5)), at(point(k, j + 0.5)));
            let expected = at(point(k, j));
            let across = (white - dark).norm();
            if across.is_nan() || across < MIN_CELL_PX {
                continue;
            }
            let n = (white - dark) / across;
            let reach = (0.5 * across).min(REACH_PX);
            let Some(seen) = edge(image, expected - n * reach, n, 2.0 * reach) else {
                continue;
            };
            // Seen before the expected edge (toward the side): the side was found δ inside
            // its true line, and an edge j cells in is expected δ·(6 − j)/6 too far in.
            hidden += (reach - seen) * 6.0 / (6.0 - j);
            cell += across;
            count += 1;
        }
        if count > 0 {
            let side = HiddenStrip {
                width_px: hidden / count as f64,
                cell_px: cell / count as f64,
            };
            if thinnest.is_none_or(|t| side.width_px > t.width_px) {
                thinnest = Some(side);
            }
        }
    }
    thinnest
}

/// The distance from `start` along `n` of the dark-to-bright edge within `length` pixels, by
/// the area rule (module `refine`), or `None` for too little contrast or a profile outside the
/// image.
fn edge(image: &GrayImage, start: Vector2<f64>, n: Vector2<f64>, length: f64) -> Option<f64> {
    let steps = ((length / STEP_PX).round() as usize).max(4);
    let step = length / steps as f64;
    let mut buffer = [0.0f64; 2 * (REACH_PX / STEP_PX) as usize + 1];
    let profile = buffer.get_mut(..=steps)?;
    bilinear::profile(image, start, n, step, profile)?;
    // Single samples for the plateaus: the profile spans only a cell, and a sample a pixel
    // into it would still see the edge's blur.
    edge_by_area(profile, profile[0], profile[steps], step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::{DICT_4X4_100, marker_image};

    /// Marker `id`, 120 px (20 px cells), in a 20 px white margin, and its true corners.
    fn marker(id: u32) -> (GrayImage, [Vector2<f64>; 4]) {
        let image = marker_image(&DICT_4X4_100, id, 120, 1)
            .unwrap()
            .with_margin(20, 255);
        let (a, b) = (19.5, 139.5);
        let corners = [(a, a), (b, a), (b, b), (a, b)].map(|(x, y)| Vector2::new(x, y));
        (image, corners)
    }

    #[test]
    fn whole_frames_are_a_cell_wide_on_every_side() {
        for id in 0..100 {
            let (image, corners) = marker(id);
            let bits = DICT_4X4_100.bits(id).unwrap();
            let t = hidden_strip(&image, &corners, bits).unwrap();
            assert!(t.width_px.abs() < 0.02, "id {id}: {t:?}");
            assert!((t.cell_px - 20.0).abs() < 1e-9, "id {id}: {t:?}");
        }
    }

    #[test]
    fn a_side_found_inside_is_a_strip_of_its_shift_hidden() {
        // Each side in turn found δ inside the true one: a hidden strip of width δ.
        for id in [0, 17, 42, 99] {
            let (image, corners) = marker(id);
            let bits = DICT_4X4_100.bits(id).unwrap();
            for side in 0..4 {
                for delta in [1.2, 2.4] {
                    let mut cut = corners;
                    let (a, b) = (side, (side + 1) % 4);
                    let inward = (corners[(side + 2) % 4] - corners[b]).normalize();
                    cut[a] += inward * delta;
                    cut[b] += inward * delta;
                    let t = hidden_strip(&image, &cut, bits).unwrap();
                    // A side whose columns are black two cells deep cannot be measured, and the
                    // others show nothing hidden.
                    let white = (0..4).any(|k| {
                        (1..=2).any(|j| {
                            let (row, col) = match side {
                                0 => (j - 1, k),
                                1 => (k, 4 - j),
                                2 => (4 - j, k),
                                _ => (k, j - 1),
                            };
                            bits.get(row, col)
                        })
                    });
                    let at = format!("id {id} side {side} δ {delta}: {t:?}");
                    if white {
                        assert!((t.width_px - delta).abs() < 0.06, "{at}");
                    } else {
                        assert!(t.width_px < 0.05, "{at}");
                    }
                }
            }
        }
    }

    #[test]
    fn unmeasurable_markers_give_none() {
        let (image, corners) = marker(3);
        let bits = DICT_4X4_100.bits(3).unwrap();
        // Cells of a pixel: too narrow to tell the frame's two edges apart.
        let tiny =
            corners.map(|c| Vector2::new(20.0, 20.0) + (c - Vector2::new(20.0, 20.0)) / 20.0);
        assert_eq!(hidden_strip(&image, &tiny, bits), None);
        // Outside the image.
        let away = corners.map(|c| c + Vector2::new(1000.0, 0.0));
        assert_eq!(hidden_strip(&image, &away, bits), None);
        // A degenerate quadrilateral.
        assert_eq!(hidden_strip(&image, &[corners[0]; 4], bits), None);
    }
}
