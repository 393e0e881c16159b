//! [`DetectorParams`]: OpenCV's detector parameters that this detector uses, their defaults
//! and their checks.

use serde::{Deserialize, Serialize};

use super::decimate::MAX_FACTOR;
use crate::error::{Result, VisionError};

/// OpenCV's `DetectorParameters` that this detector uses, with OpenCV 5.1's defaults, and the
/// switch of the sub-pixel refinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorParams {
    /// Smallest adaptive-threshold window, pixels (≥ 3; even sizes are made odd by adding 1).
    pub adaptive_thresh_win_size_min: usize,
    /// Largest adaptive-threshold window, pixels (≤ 255).
    pub adaptive_thresh_win_size_max: usize,
    /// Step between window sizes, pixels (≥ 1).
    pub adaptive_thresh_win_size_step: usize,
    /// A pixel is dark when it is this far below its window's mean (OpenCV takes its floor).
    pub adaptive_thresh_constant: f64,
    /// Shortest border, as a fraction of the image's larger side.
    pub min_marker_perimeter_rate: f64,
    /// Longest border, as a fraction of the image's larger side.
    pub max_marker_perimeter_rate: f64,
    /// Douglas–Peucker tolerance as a fraction of the border's length.
    pub polygonal_approx_accuracy_rate: f64,
    /// Shortest side of a candidate as a fraction of its border's length.
    pub min_corner_distance_rate: f64,
    /// Closest a corner may be to the image's edge, pixels.
    pub min_distance_to_border: usize,
    /// Candidates whose corners are closer (root mean square, best of the four cyclic
    /// matchings) than this fraction of the smaller outline (the sum of its sides) are the
    /// same marker.
    pub min_marker_distance_rate: f64,
    /// OpenCV's `minGroupDistance`, in cells (0 to 6): when a group's largest candidate is no
    /// marker, its other candidates are read in turn, except those no farther than this from
    /// the last one tried (root mean square corner distance), such as the same border traced
    /// at another window. OpenCV's 0.21 makes the unrefined corners OpenCV's (all 2960
    /// markers both find in 600 scenes warped by cv2, `benches/reference/cv_warped_scenes.py`);
    /// 0 skips only identical quadrilaterals and reads a few more small markers (6 more of the
    /// 1264 found in the accuracy study, 1 of 3028 in those scenes), for 1–3 % more time.
    pub min_group_distance: f64,
    /// Pixels per cell of the image the cells are read in (1 to 64).
    pub perspective_remove_pixel_per_cell: usize,
    /// Fraction of a cell ignored at each of its sides when reading it (0 to 0.5).
    pub perspective_remove_ignored_margin_per_cell: f64,
    /// Most white cells in the black border, as a fraction of the marker's 16 data cells.
    pub max_erroneous_bits_in_border_rate: f64,
    /// Least standard deviation of the read image, gray levels: below it the candidate is
    /// uniform and refused.
    pub min_otsu_std_dev: f64,
    /// OpenCV's `errorCorrectionRate` (0 to 1; see [`Dictionary::identify`](crate::aruco::Dictionary::identify)).
    pub error_correction_rate: f64,
    /// OpenCV's `validBitIdThreshold` (0 to 1): a cell counts as white when at most this
    /// fraction of its pixels is black, as black when at most this fraction is white, and as
    /// neither in between (see [`CellRead`](crate::aruco::CellRead)); a border cell whose
    /// white fraction is above it is an error. OpenCV's default 0.49 makes a cell exactly half
    /// white undecided.
    pub valid_bit_id_threshold: f64,
    /// Sub-pixel corners (module `refine`); `false` gives OpenCV's `CORNER_REFINE_NONE` corners.
    pub refine_corners: bool,
    /// The decimated mode (OpenCV's "Aruco3" idea, `useAruco3Detection`, by our rule): above 1
    /// the thresholds and contours run on the image shrunk by this factor (each pixel the
    /// rounded mean of a factor × factor block; the windows are the shrunk image's pixels, as
    /// OpenCV's on its resized image), the perimeter and border gates keep their full-image
    /// meaning, and the bits and corners are read in the full image. 2 thresholds and traces a
    /// quarter of the pixels. A candidate is a marker only if the refinement finds its four
    /// edges and the same id and rotation are read again through the refined corners (each
    /// cell's centre alone), so the mode needs `refine_corners` (OpenCV's Aruco3 also always
    /// refines). A candidate with a side under 32 px that is not read so, and that no marker
    /// found covers, is looked at again at full resolution: a crop around it traced and read
    /// as the default mode does, so that small markers are found as by the default mode. 1,
    /// the default, is OpenCV's `ArucoDetector`. 1 to 8.
    pub decimation: usize,
}

impl Default for DetectorParams {
    fn default() -> Self {
        Self {
            adaptive_thresh_win_size_min: 3,
            adaptive_thresh_win_size_max: 23,
            adaptive_thresh_win_size_step: 10,
            adaptive_thresh_constant: 7.0,
            min_marker_perimeter_rate: 0.03,
            max_marker_perimeter_rate: 4.0,
            polygonal_approx_accuracy_rate: 0.03,
            min_corner_distance_rate: 0.05,
            min_distance_to_border: 3,
            min_marker_distance_rate: 0.125,
            // OpenCV's 0.21f, widened to f64.
            min_group_distance: f64::from(0.21f32),
            perspective_remove_pixel_per_cell: 4,
            perspective_remove_ignored_margin_per_cell: 0.13,
            max_erroneous_bits_in_border_rate: 0.35,
            min_otsu_std_dev: 5.0,
            error_correction_rate: 0.6,
            // OpenCV's 0.49f, widened to f64 (it is narrowed back to f32 where it is used).
            valid_bit_id_threshold: f64::from(0.49f32),
            refine_corners: true,
            decimation: 1,
        }
    }
}

impl DetectorParams {
    /// Checks every parameter's range.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the first parameter out of range.
    pub fn validate(&self) -> Result<()> {
        let (min, max) = (
            self.adaptive_thresh_win_size_min,
            self.adaptive_thresh_win_size_max,
        );
        if min < 3 {
            return Err(VisionError::invalid(
                "adaptive_thresh_win_size_min",
                min,
                "at least 3 pixels",
            ));
        }
        if !(min..=255).contains(&max) {
            return Err(VisionError::invalid(
                "adaptive_thresh_win_size_max",
                max,
                format!("from adaptive_thresh_win_size_min ({min}) to 255 pixels"),
            ));
        }
        if self.adaptive_thresh_win_size_step == 0 {
            return Err(VisionError::invalid(
                "adaptive_thresh_win_size_step",
                0,
                "at least 1 pixel",
            ));
        }
        let ranges: [(&str, f64, f64, f64); 12] = [
            (
                "adaptive_thresh_constant",
                self.adaptive_thresh_constant,
                -255.0,
                255.0,
            ),
            (
                "min_marker_perimeter_rate",
                self.min_marker_perimeter_rate,
                0.0,
                4.0,
            ),
            (
                "max_marker_perimeter_rate",
                self.max_marker_perimeter_rate,
                0.0,
                4.0,
            ),
            (
                "polygonal_approx_accuracy_rate",
                self.polygonal_approx_accuracy_rate,
                0.0,
                1.0,
            ),
            (
                "min_corner_distance_rate",
                self.min_corner_distance_rate,
                0.0,
                1.0,
            ),
            (
                "min_marker_distance_rate",
                self.min_marker_distance_rate,
                0.0,
                1.0,
            ),
            ("min_group_distance", self.min_group_distance, 0.0, 6.0),
            (
                "perspective_remove_ignored_margin_per_cell",
                self.perspective_remove_ignored_margin_per_cell,
                0.0,
                0.49,
            ),
            (
                "max_erroneous_bits_in_border_rate",
                self.max_erroneous_bits_in_border_rate,
                0.0,
                1.25,
            ),
            ("min_otsu_std_dev", self.min_otsu_std_dev, 0.0, 255.0),
            (
                "error_correction_rate",
                self.error_correction_rate,
                0.0,
                1.0,
            ),
            (
                "valid_bit_id_threshold",
                self.valid_bit_id_threshold,
                0.0,
                1.0,
            ),
        ];
        for (name, v, lo, hi) in ranges {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(VisionError::invalid(
                    name,
                    v,
                    format!("a number from {lo} to {hi}"),
                ));
            }
        }
        if self.max_marker_perimeter_rate <= self.min_marker_perimeter_rate {
            return Err(VisionError::invalid(
                "max_marker_perimeter_rate",
                self.max_marker_perimeter_rate,
                format!(
                    "above min_marker_perimeter_rate ({})",
                    self.min_marker_perimeter_rate
                ),
            ));
        }
        if !(1..=MAX_FACTOR).contains(&self.decimation) {
            return Err(VisionError::invalid(
                "decimation",
                self.decimation,
                format!("1 to {MAX_FACTOR}"),
            ));
        }
        if self.decimation > 1 && !self.refine_corners {
            return Err(VisionError::invalid(
                "refine_corners",
                false,
                "true when decimation is above 1 (the shrunk contour's corners are a pixel off)",
            ));
        }
        if !(1..=64).contains(&self.perspective_remove_pixel_per_cell) {
            return Err(VisionError::invalid(
                "perspective_remove_pixel_per_cell",
                self.perspective_remove_pixel_per_cell,
                "1 to 64 pixels",
            ));
        }
        Ok(())
    }

    /// The odd window sizes of the adaptive threshold, OpenCV's: `min + k·step` up to `max`,
    /// each even one made odd by adding 1.
    pub fn window_sizes(&self) -> impl Iterator<Item = usize> + '_ {
        (self.adaptive_thresh_win_size_min..=self.adaptive_thresh_win_size_max)
            .step_by(self.adaptive_thresh_win_size_step.max(1))
            .map(|w| w | 1)
    }
}
