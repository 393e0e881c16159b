//! From one image to the camera target's pose: the markers the [`Detector`] finds, matched by
//! id to the target's corners, then PnP ([`PnpSolver`]) with the calibrated camera.
//!
//! This is the per-frame path of a real rig (and of `sins pose`): what it returns for a frame
//! is either a pose with its reprojection error, or the reason there is none — too few
//! markers of the target, an ambiguous id, a PnP failure — never a panic. Markers whose
//! corners disagree with the pose the others give are left out of it ([`OutlierRule`]).

mod outliers;

use std::time::Instant;

use nalgebra::{Vector2, Vector3};

use crate::camera::Camera;
use crate::detect::{DetectedMarker, Detector, hidden_strip};
use crate::error::{Result, VisionError};
use crate::image::GrayImage;
use crate::pnp::{PnpError, PnpResult, PnpSolver};
use crate::target::Target;
pub use outliers::OutlierRule;

/// The detected markers of one image matched to the target: PnP's point pairs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Correspondences {
    /// The target's corners (target frame, mm), four per matched marker, TL, TR, BR, BL.
    pub object: Vec<Vector3<f64>>,
    /// The detected corners (px), in the same order.
    pub image: Vec<Vector2<f64>>,
    /// Each matched marker's index in the target's markers, in detection order.
    pub markers: Vec<usize>,
    /// Detected ids the target does not carry (another object's markers), ascending.
    pub foreign: Vec<u32>,
    /// Ids detected more than once, so not used (which one is the target's cannot be told).
    pub ambiguous: Vec<u32>,
}

impl Correspondences {
    /// Matches `detected` to `target` by id: an id the target does not carry is listed in
    /// [`Correspondences::foreign`], an id seen twice in [`Correspondences::ambiguous`] and
    /// neither is used.
    ///
    /// ```
    /// use nalgebra::Vector2;
    /// use pose_vision::{DetectedMarker, Target};
    /// use pose_vision::frame::Correspondences;
    /// let target = Target::paper();
    /// let id = target.markers()[0].id;
    /// let corners = [Vector2::new(10.0, 10.0), Vector2::new(20.0, 10.0),
    ///                Vector2::new(20.0, 20.0), Vector2::new(10.0, 20.0)];
    /// let seen = [DetectedMarker { id, corners }, DetectedMarker { id: 99, corners }];
    /// let pairs = Correspondences::match_target(&target, &seen);
    /// assert_eq!(pairs.markers, vec![0]);
    /// assert_eq!(pairs.object.len(), 4);
    /// assert_eq!(pairs.foreign, vec![99]);
    /// ```
    pub fn match_target(target: &Target, detected: &[DetectedMarker]) -> Self {
        let mut pairs = Self::default();
        for m in detected {
            if detected.iter().filter(|o| o.id == m.id).count() > 1 {
                if !pairs.ambiguous.contains(&m.id) {
                    pairs.ambiguous.push(m.id);
                }
                continue;
            }
            let Some(index) = target.markers().iter().position(|t| t.id == m.id) else {
                pairs.foreign.push(m.id);
                continue;
            };
            pairs.object.extend(target.markers()[index].corners);
            pairs.image.extend(m.corners);
            pairs.markers.push(index);
        }
        pairs.foreign.sort_unstable();
        pairs.ambiguous.sort_unstable();
        pairs
    }
}

/// What one image gave.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// Every marker found, in id order.
    pub detected: Vec<DetectedMarker>,
    /// The matched markers and their point pairs.
    pub correspondences: Correspondences,
    /// The target's pose in the camera frame (`p_cam = R·p_target + t`), or why there is none.
    pub pose: std::result::Result<PnpResult, String>,
    /// Ids of the matched markers left out of the pose, their corners out of line with the
    /// others' ([`OutlierRule`]), ascending.
    pub outliers: Vec<u32>,
    /// Detection time (s).
    pub detect_seconds: f64,
    /// PnP time (s), 0 when PnP did not run.
    pub pnp_seconds: f64,
}

/// The per-frame pipeline: a detector, the target, the calibrated camera and PnP.
#[derive(Debug)]
pub struct FrameSolver {
    detector: Detector,
    target: Target,
    camera: Camera,
    solver: PnpSolver,
    min_markers: usize,
    outliers: Option<OutlierRule>,
}

impl FrameSolver {
    /// A pipeline that estimates a pose from `min_markers` or more of `target`'s markers.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for `min_markers` of 0.
    pub fn new(
        detector: Detector,
        target: Target,
        camera: Camera,
        solver: PnpSolver,
        min_markers: usize,
    ) -> Result<Self> {
        if min_markers == 0 {
            return Err(VisionError::invalid(
                "min_markers",
                min_markers,
                "at least 1 marker (4 corners) for PnP",
            ));
        }
        Ok(Self {
            detector,
            target,
            camera,
            solver,
            min_markers,
            outliers: Some(OutlierRule::default()),
        })
    }

    /// Leaves out of the pose the markers `rule` finds out of line (the default rule, unless
    /// told), or, with `None`, takes every marker matched, as OpenCV's pipeline does.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for a rule [`OutlierRule::check`] refuses.
    pub fn with_outlier_rule(mut self, rule: Option<OutlierRule>) -> Result<Self> {
        self.outliers = rule.map(OutlierRule::check).transpose()?;
        Ok(self)
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The target.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// Detection and PnP on `image`. A frame without a pose is not an error: its
    /// [`FrameResult::pose`] says why.
    ///
    /// # Errors
    /// [`VisionError::InvalidInput`] when the image is not the camera's size (the calibration
    /// holds for that size only).
    pub fn solve(&mut self, image: &GrayImage) -> Result<FrameResult> {
        let size = (self.camera.width() as usize, self.camera.height() as usize);
        if (image.width(), image.height()) != size {
            return Err(VisionError::InvalidInput(format!(
                "the image is {} × {} pixels but the camera is calibrated for {} × {}; give \
                 the camera file of the images' size",
                image.width(),
                image.height(),
                size.0,
                size.1
            )));
        }
        let clock = Instant::now();
        let detected = self.detector.detect(image);
        let detect_seconds = clock.elapsed().as_secs_f64();
        Ok(FrameResult {
            detect_seconds,
            ..self.solve_detected(image, detected)
        })
    }

    /// PnP on markers found beforehand in `image` (by this pipeline's detector or another), as
    /// [`solve`](Self::solve) runs it after detecting; [`FrameResult::detect_seconds`] is 0.
    /// The image is where the outlier rule measures each marker's frame
    /// ([`OutlierRule::hidden_strip_cells`]).
    pub fn solve_detected(&self, image: &GrayImage, detected: Vec<DetectedMarker>) -> FrameResult {
        let correspondences = Correspondences::match_target(&self.target, &detected);
        let found = correspondences.markers.len();
        let (pose, pnp_seconds) = if found < self.min_markers {
            (
                Err(format!(
                    "{found} of the target's markers found, {} needed",
                    self.min_markers
                )),
                0.0,
            )
        } else {
            let clock = Instant::now();
            let kept = self.markers_with_whole_frames(image, &correspondences);
            let (object, pixels) = (&correspondences.object, &correspondences.image);
            let pose = self
                .solver
                .solve(
                    &self.camera,
                    &outliers::corners_of(object, &kept),
                    &outliers::corners_of(pixels, &kept),
                )
                .map_err(frame_pnp_error)
                .map(|first| match &self.outliers {
                    Some(rule) => outliers::refine_without_outliers(
                        &self.solver,
                        &self.camera,
                        object,
                        pixels,
                        first,
                        rule,
                        kept,
                    ),
                    None => (first, Vec::new()),
                });
            (pose, clock.elapsed().as_secs_f64())
        };
        let (pose, outliers) = match pose {
            Ok((pose, left_out)) => {
                let markers = self.target.markers();
                let mut ids: Vec<u32> = left_out
                    .iter()
                    .map(|&k| markers[correspondences.markers[k]].id)
                    .collect();
                ids.sort_unstable();
                (Ok(pose), ids)
            }
            Err(why) => (Err(why), Vec::new()),
        };
        FrameResult {
            detected,
            correspondences,
            pose,
            outliers,
            detect_seconds: 0.0,
            pnp_seconds,
        }
    }

    /// The positions (in `pairs.markers`) of the markers PnP starts from: all of them, less
    /// those whose frame the outlier rule finds cut ([`OutlierRule::hidden_strip_cells`])
    /// when enough others remain.
    fn markers_with_whole_frames(&self, image: &GrayImage, pairs: &Correspondences) -> Vec<usize> {
        let all: Vec<usize> = (0..pairs.markers.len()).collect();
        let Some(rule) = &self.outliers else {
            return all;
        };
        let dictionary = self.detector.dictionary();
        let whole: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&k| {
                let id = self.target.markers()[pairs.markers[k]].id;
                let corners: [Vector2<f64>; 4] = std::array::from_fn(|c| pairs.image[4 * k + c]);
                let strip = dictionary
                    .bits(id)
                    .and_then(|bits| hidden_strip(image, &corners, bits));
                !strip.is_some_and(|t| outliers::is_hidden_in_part(rule, t))
            })
            .collect();
        if whole.len() >= rule.min_kept.max(self.min_markers) {
            whole
        } else {
            all
        }
    }
}

/// A PnP failure in the words of a frame: the correspondences come from the detector and the
/// target, not from the user, so inconsistent ones mean that the markers seen are not laid out
/// as on the camera target (another print, a sheet of loose markers) or that the camera file
/// is not this camera's.
fn frame_pnp_error(e: PnpError) -> String {
    let what = match e {
        PnpError::BehindCamera { behind, total } => {
            format!("every closed-form pose puts {behind} of the {total} corners behind the camera")
        }
        PnpError::MirrorImage {
            rmse_px,
            mirror_rmse_px,
        } => format!(
            "the corners fit a mirror image of the target ({mirror_rmse_px:.2} px RMS) better \
             than the target ({rmse_px:.2} px)"
        ),
        e => return format!("PnP failed: {e}"),
    };
    format!(
        "PnP failed: {what}, so the markers found are not laid out as on the camera target seen \
         through this camera; is the image of the paper's target, and the camera file this \
         camera's?"
    )
}

#[cfg(test)]
mod tests;
