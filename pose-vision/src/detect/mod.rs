//! An ArUco marker detector with OpenCV's pipeline and default parameters
//! (`cv::aruco::ArucoDetector` with `DetectorParameters()`), plus sub-pixel corners.
//!
//! 1. `threshold`: adaptive mean threshold at window sizes 3, 13, 23 (constant 7), all three
//!    in one pass from running box sums, each window one bit of one image.
//! 2. `contour`: border following on each window's thresholded image (one scan for all).
//! 3. `quad`: OpenCV's geometric gates and corner order; `group`: near-duplicates across
//!    thresholds grouped as OpenCV groups them, the largest of a group read first.
//! 4. `decode`: the cells through the perspective, Otsu's threshold, each cell's white
//!    fraction against `validBitIdThreshold`, the border check and
//!    [`Dictionary::identify_cells`]; the corners rotated so that corner 0 is the marker's
//!    top-left.
//! 5. `refine`: corners from lines fitted to sub-pixel edge points of the four sides.
//!
//! [`DetectorParams::decimation`] above 1 is the decimated mode (module `decimate`, OpenCV's
//! "Aruco3" idea): steps 1–3 on the image shrunk by that factor, steps 4–5 on the full image;
//! then the small candidates that could not be read are traced again at full resolution, each
//! in a crop around it (module `small`).
//!
//! Corners are in pixel-centre coordinates (the centre of pixel (0, 0) is (0, 0)), TL, TR, BR,
//! BL of the marker — OpenCV's convention.
//!
//! ```
//! use pose_vision::aruco::{DICT_4X4_100, marker_image};
//! use pose_vision::detect::{Detector, DetectorParams};
//! // Marker 7, 60 px, inside a 20 px white margin.
//! let image = marker_image(&DICT_4X4_100, 7, 60, 1).unwrap().with_margin(20, 255);
//! let mut detector = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
//! let found = detector.detect(&image);
//! assert_eq!(found.len(), 1);
//! assert_eq!(found[0].id, 7);
//! // The black square's top-left corner is the left edge of pixel 20: x = 19.5.
//! assert!((found[0].corners[0] - nalgebra::Vector2::new(19.5, 19.5)).norm() < 0.1);
//! ```

mod bilinear;
mod contour;
mod decimate;
mod decode;
mod farthest;
mod group;
mod hidden_strip;
mod params;
mod quad;
mod refine;
mod region;
mod small;
mod threshold;

use nalgebra::Vector2;
use serde::Serialize;

use crate::aruco::Dictionary;
use crate::error::Result;
use crate::image::GrayImage;
use contour::BorderFollower;
use decimate::Decimator;
use decode::{Reading, Sampling};
use group::Grouper;
use quad::{Candidate, Gates};
use region::Region;
use threshold::{MAX_WINDOWS, Thresholder};

pub use hidden_strip::{HiddenStrip, hidden_strip};
pub use params::DetectorParams;

/// A marker found in an image.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectedMarker {
    /// Its id in the detector's dictionary.
    pub id: u32,
    /// TL, TR, BR, BL of the marker (clockwise on screen), pixel-centre coordinates.
    pub corners: [Vector2<f64>; 4],
}

/// Buffers reused from one image to the next, so that a video costs no allocation per frame.
#[derive(Debug, Default)]
struct Scratch {
    /// The shrunk image of the decimated mode.
    decimator: Decimator,
    tracer: Tracer,
    candidates: Vec<Candidate>,
    /// The decimated mode's small candidates that were not read (module `small`).
    small_regions: Vec<Region>,
    /// The candidates of a crop of the second look, before those outside its exact zone are
    /// left out.
    crop_candidates: Vec<Candidate>,
    grouper: Grouper,
    canonical: Vec<u8>,
    edge_points: Vec<Vector2<f64>>,
}

/// Steps 1–3 on one image: its thresholds, borders and candidates.
#[derive(Debug, Default)]
struct Tracer {
    thresholder: Thresholder,
    /// Up to [`MAX_WINDOWS`] thresholded images, one per bit (see `contour`).
    binary: Vec<u8>,
    borders: BorderFollower,
    /// The candidates of each window of a pass, appended to the output in window order.
    window_candidates: [Vec<Candidate>; MAX_WINDOWS],
}

impl Tracer {
    /// Every candidate of `zone` of `image` (its thresholds the whole image's, its borders cut
    /// at its edges) at each of `windows` through `gates`, appended to `candidates`, in
    /// `image`'s coordinates.
    fn trace(
        &mut self,
        image: &GrayImage,
        zone: &Region,
        windows: &[usize],
        idelta: i32,
        gates: &Gates,
        candidates: &mut Vec<Candidate>,
    ) {
        let (w, h) = (zone.width(), zone.height());
        if w == 0 || h == 0 {
            return;
        }
        let Self {
            thresholder,
            binary,
            borders,
            window_candidates,
        } = self;
        binary.resize((w + 2) * (h + 2), 0);
        // OpenCV's candidate order — window by window, each in raster order of its borders —
        // is kept, as the grouping's ties depend on it.
        for windows in windows.chunks(MAX_WINDOWS) {
            thresholder.threshold(image, zone, windows, idelta, binary);
            let layers = windows.len() as u32;
            let origin = [zone.x0, zone.y0];
            borders.for_each_border(binary, w, h, layers, |k, border| {
                window_candidates[k].extend(quad::candidate(border, origin, gates));
            });
            for found in &mut window_candidates[..windows.len()] {
                candidates.append(found);
            }
        }
    }
}

/// The detector: a dictionary, validated parameters and reusable buffers.
#[derive(Debug)]
pub struct Detector {
    dictionary: Dictionary,
    params: DetectorParams,
    /// [`DetectorParams::window_sizes`].
    windows: Vec<usize>,
    scratch: Scratch,
}

impl Detector {
    /// A detector of `dictionary`'s markers.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`](crate::VisionError::InvalidParameter) for a parameter out of range
    /// ([`DetectorParams::validate`]).
    pub fn new(dictionary: &Dictionary, params: DetectorParams) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            dictionary: *dictionary,
            windows: params.window_sizes().collect(),
            params,
            scratch: Scratch::default(),
        })
    }

    /// The dictionary the markers are read from.
    pub fn dictionary(&self) -> &Dictionary {
        &self.dictionary
    }

    /// The parameters.
    pub fn params(&self) -> &DetectorParams {
        &self.params
    }

    /// Allocates the buffers for images of `width × height` pixels, so that the first
    /// [`detect`](Self::detect) of that size costs what the next ones do (it detects in a
    /// uniform image of that size).
    pub fn prepare(&mut self, width: usize, height: usize) {
        self.detect(&GrayImage::filled(width, height, 128));
    }

    /// The markers in `image`, in id order (a marker seen twice is reported twice). Any image
    /// is accepted; one too small for a marker gives none.
    pub fn detect(&mut self, image: &GrayImage) -> Vec<DetectedMarker> {
        let (w, h) = (image.width(), image.height());
        // Every corner must lie `min_distance_to_border` or more inside the image, so an image
        // narrower than twice that plus a pixel holds no marker. Returning at once keeps a
        // 1 × 67 108 864 strip (within the pixel limit) from costing each of its rows' fixed
        // work three times over: 7.9 s for nothing.
        let d = self.params.min_distance_to_border;
        if w.min(h) < d.saturating_mul(2).saturating_add(1).max(1) {
            return Vec::new();
        }
        self.find_candidates(image);
        let factor = self.params.decimation;
        let mut found = self.identify(image, factor);
        if factor > 1 {
            self.look_closer(image, &mut found);
        }
        found.sort_by_key(|m| m.id);
        found
    }

    /// The gates for `image`'s size, its borders traced on an image shrunk by `factor`.
    fn gates(&self, image: &GrayImage, factor: usize) -> Gates {
        let p = &self.params;
        let side = image.width().max(image.height()) as f64;
        Gates {
            min_perimeter: (p.min_marker_perimeter_rate * side) as usize,
            max_perimeter: (p.max_marker_perimeter_rate * side) as usize,
            approx_rate: p.polygonal_approx_accuracy_rate,
            min_corner_distance_rate: p.min_corner_distance_rate,
            min_distance_to_border: p.min_distance_to_border as f64,
            width: image.width(),
            height: image.height(),
            factor,
        }
    }

    /// OpenCV's integer constant: ⌊C⌋ for THRESH_BINARY_INV.
    fn idelta(&self) -> i32 {
        self.params.adaptive_thresh_constant.floor() as i32
    }

    /// Every candidate quadrilateral of every threshold into `scratch.candidates`.
    fn find_candidates(&mut self, image: &GrayImage) {
        let factor = self.params.decimation;
        let gates = self.gates(image, factor);
        let idelta = self.idelta();
        let Scratch {
            decimator,
            tracer,
            candidates,
            ..
        } = &mut self.scratch;
        candidates.clear();
        if factor > 1 {
            decimator.shrink(image, factor);
            let shrunk = &decimator.image;
            let whole = Region::whole(shrunk.width(), shrunk.height());
            tracer.trace(shrunk, &whole, &self.windows, idelta, &gates, candidates);
        } else {
            let whole = Region::whole(image.width(), image.height());
            tracer.trace(image, &whole, &self.windows, idelta, &gates, candidates);
        }
    }

    /// The decimated mode's second look (module `small`): the regions of the small candidates
    /// that were not read and that no marker of `found` covers, traced at full resolution and
    /// read as the default mode reads; their markers appended to `found`.
    fn look_closer(&mut self, image: &GrayImage, found: &mut Vec<DetectedMarker>) {
        let (w, h) = (image.width(), image.height());
        let covered: Vec<[Vector2<f64>; 4]> = found.iter().map(|m| m.corners).collect();
        let crops = small::crops(&self.scratch.small_regions, &covered, w, h);
        if crops.is_empty() {
            return;
        }
        let idelta = self.idelta();
        let gates = self.gates(image, 1);
        let Scratch {
            tracer,
            candidates,
            crop_candidates,
            ..
        } = &mut self.scratch;
        candidates.clear();
        for crop in &crops {
            crop_candidates.clear();
            tracer.trace(image, crop, &self.windows, idelta, &gates, crop_candidates);
            small::keep_exact(crop_candidates, crop, w, h, candidates);
        }
        let closer = self.identify(image, 1);
        // A merged crop may reach over a marker of the first look: it is not reported twice.
        found.extend(
            closer
                .into_iter()
                .filter(|m| !covered.iter().any(|q| small::inside(q, centre(&m.corners)))),
        );
    }

    /// Groups near-duplicate candidates and reads each group, largest first, until one is a
    /// marker; `factor` is the decimation of the image the candidates were traced on.
    fn identify(&mut self, image: &GrayImage, factor: usize) -> Vec<DetectedMarker> {
        let p = &self.params;
        let Scratch {
            candidates,
            small_regions,
            grouper,
            canonical,
            edge_points,
            ..
        } = &mut self.scratch;
        let cell = p.perspective_remove_pixel_per_cell;
        let reading = Reading {
            pixels_per_cell: cell,
            margin: (p.perspective_remove_ignored_margin_per_cell * cell as f64) as usize,
            min_std_dev: p.min_otsu_std_dev,
            max_border_errors: (16.0 * p.max_erroneous_bits_in_border_rate) as usize,
            valid_bit_threshold: p.valid_bit_id_threshold as f32,
            sampling: Sampling::Warp,
        };
        // The decimated mode's second reading, through refined corners: those are exact enough
        // for the cells' middles alone (the shrunk contour's are not: a small marker's cells
        // are then missed).
        let confirming = Reading {
            sampling: Sampling::CellCentres,
            ..reading
        };
        // Largest first, as OpenCV's stable sort by outline (f32, never NaN: corners are
        // finite), so that each group's first member is its largest.
        candidates.sort_by(|a, b| b.perimeter.total_cmp(&a.perimeter));
        let groups =
            grouper.reading_orders(candidates, p.min_marker_distance_rate, p.min_group_distance);
        // The decimated mode's time budget: a profile every other pixel along the sides.
        let spacing = if factor > 1 { 2.0 } else { 1.0 };
        let read = |corners: &[Vector2<f64>; 4], how: &Reading, canonical: &mut Vec<u8>| {
            decode::read_bits(image, corners, how, canonical).and_then(|cells| {
                self.dictionary
                    .identify_cells(cells, p.error_correction_rate)
            })
        };
        let read_marker = |c: &Candidate, canonical: &mut Vec<u8>, edge_points: &mut Vec<_>| {
            read(&c.corners, &reading, canonical).and_then(|m| {
                // OpenCV's std::rotate by 4 − rotation: corner 0 becomes the marker's top-left.
                let r = m.rotation as usize;
                let corners: [Vector2<f64>; 4] =
                    std::array::from_fn(|k| c.corners[(k + 4 - r) % 4]);
                if !p.refine_corners {
                    return Some(DetectedMarker { id: m.id, corners });
                }
                let refined = refine::refine(image, &corners, spacing, edge_points);
                // A shrunk contour's candidate is confirmed at full resolution: its four edges
                // found, and the same marker read through the refined corners.
                let confirmed = |r: &[Vector2<f64>; 4], canonical: &mut Vec<u8>| {
                    read(r, &confirming, canonical).is_some_and(|a| a.id == m.id && a.rotation == 0)
                };
                if factor > 1 && !refined.is_some_and(|r| confirmed(&r, canonical)) {
                    return None;
                }
                Some(DetectedMarker {
                    id: m.id,
                    corners: refined.unwrap_or(corners),
                })
            })
        };
        small_regions.clear();
        let mut found = Vec::new();
        for group in groups {
            for c in group.iter().map(|&i| &candidates[i]) {
                if let Some(marker) = read_marker(c, canonical, edge_points) {
                    found.push(marker);
                    break;
                }
                if factor > 1 && small::is_small(&c.corners) {
                    small_regions.push(small::around(&c.corners));
                }
            }
        }
        found
    }
}

/// The mean of a quadrilateral's corners.
fn centre(q: &[Vector2<f64>; 4]) -> Vector2<f64> {
    q.iter().sum::<Vector2<f64>>() / 4.0
}
