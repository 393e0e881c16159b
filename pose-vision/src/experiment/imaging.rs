//! The image path of a simulated frame: the printed target rendered through the true camera
//! ([`crate::render`]), then found by the detector ([`crate::detect`]) — instead of the true
//! corners projected and jittered by a noise model.
//!
//! On this path the corner errors are whatever the pixels make of the geometry: sampling,
//! blur, sensor noise, the detector's thresholds and its sub-pixel refinement, and markers the
//! detector misses at grazing angles or small sizes. The scenario's `errors.corner_noise` does
//! not apply; every other error source (calibration, registration, printing, timing, tracker)
//! does, exactly as on the projected path.

use nalgebra::Vector2;

use super::printed::PrintedTarget;
use super::simulate::ImagedMarker;
use crate::aruco::DICT_4X4_100;
use crate::camera::Camera;
use crate::detect::{Detector, DetectorParams};
use crate::error::Result;
use crate::frame::Correspondences;
use crate::pose::Pose;
use crate::render::{RenderParams, render};
use crate::target::Target;

/// How the frames' images are made and read.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePath {
    /// The renderer's settings; each frame's noise seed is drawn from the simulation's seed.
    pub render: RenderParams,
    /// The detector's settings.
    pub detector: DetectorParams,
}

impl Default for ImagePath {
    /// Our assumptions for a cheap industrial camera, not the paper's (it gives none): a
    /// slight defocus (σ = 0.6 px) and sensor noise of σ = 2 gray levels on a clean backdrop.
    fn default() -> Self {
        Self {
            render: RenderParams {
                blur_sigma_px: 0.6,
                noise_sigma: 2.0,
                ..RenderParams::default()
            },
            detector: DetectorParams::default(),
        }
    }
}

impl ImagePath {
    /// Checks both settings.
    ///
    /// # Errors
    /// [`crate::VisionError::InvalidParameter`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        self.render.check()?;
        self.detector.validate()
    }
}

/// A checked image path with the printed target it renders.
#[derive(Debug, Clone)]
pub(super) struct Imaging {
    path: ImagePath,
    printed: Target,
}

impl Imaging {
    /// The image path of `printed`.
    pub fn new(path: ImagePath, printed: &PrintedTarget) -> Result<Self> {
        path.validate()?;
        Ok(Self {
            printed: printed.as_target()?,
            path,
        })
    }

    /// The markers the detector finds in the image `camera` takes of the printed target at
    /// `pose`, in the printed target's marker order; `noise_seed` seeds the image's noise. A
    /// marker seen twice (which one is real cannot be told) is dropped.
    pub fn markers(
        &self,
        camera: &Camera,
        pose: &Pose,
        noise_seed: u64,
    ) -> Result<Vec<ImagedMarker>> {
        let params = RenderParams {
            seed: noise_seed,
            ..self.path.render.clone()
        };
        let image = render(&self.printed, &DICT_4X4_100, camera, pose, &params)?.image;
        let mut detector = Detector::new(&DICT_4X4_100, self.path.detector.clone())?;
        let pairs = Correspondences::match_target(&self.printed, &detector.detect(&image));
        let mut markers: Vec<ImagedMarker> = pairs
            .markers
            .iter()
            .zip(pairs.image.chunks_exact(4))
            .map(|(&index, corners)| {
                let corners_px = [corners[0], corners[1], corners[2], corners[3]];
                ImagedMarker {
                    index,
                    id: self.printed.markers()[index].id,
                    side_px: shortest_side(&corners_px),
                    corners_px,
                }
            })
            .collect();
        markers.sort_by_key(|m| m.index);
        Ok(markers)
    }
}

fn shortest_side(c: &[Vector2<f64>; 4]) -> f64 {
    (0..4)
        .map(|k| (c[(k + 1) % 4] - c[k]).norm())
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::super::scenario::Scenario;
    use super::super::simulate::Simulator;
    use super::*;

    /// A few frames of the ideal scenario (no error source but the pixels) through a longer
    /// lens than the paper scenario's, so that the markers are large enough to read.
    fn ideal(samples: usize, images: bool) -> Simulator {
        let mut scenario = Scenario::ideal();
        scenario.trajectory.samples = samples;
        scenario.camera = Camera::ideal(1000.0, 640, 480).unwrap();
        let sim = Simulator::new(&scenario, 7).unwrap();
        if images {
            sim.with_images(ImagePath::default()).unwrap()
        } else {
            sim
        }
    }

    #[test]
    fn rendered_frames_give_the_projected_markers_and_pose() {
        let (projected, rendered) = (ideal(60, false), ideal(60, true));
        let (mut corners, mut poses) = (Vec::new(), 0);
        for index in (0..60).step_by(6) {
            let (p, r) = (
                projected.view(index).unwrap(),
                rendered.view(index).unwrap(),
            );
            for m in &r.markers {
                if let Some(q) = p.markers.iter().find(|q| q.id == m.id) {
                    corners.extend((0..4).map(|k| (m.corners_px[k] - q.corners_px[k]).norm()));
                }
            }
            let (Ok(ep), Ok(er)) = (projected.estimate(&p, index), rendered.estimate(&r, index))
            else {
                continue;
            };
            // A view of one or two planes is ambiguous to PnP whatever the corners; several
            // planes pin it.
            if r.planes < 3 {
                continue;
            }
            let mm = (ep.pnp.pose.translation - er.pnp.pose.translation).norm();
            let deg = ep.pnp.pose.angular_distance_deg(&er.pnp.pose);
            // The image path solves from every marker read, as OpenCV's pipeline does; in
            // frame 48 one is seen 6 px across its slant, two of its corners 2–3 px off, and
            // with the markers read in part it turns that frame's pose by 0.52° (the other
            // frames: under 0.05°).
            assert!(mm < 3.0 && deg < 0.6, "frame {index}: {mm} mm, {deg}°");
            poses += 1;
        }
        // The detected corners are the projected true corners to a fraction of a pixel.
        let mean = corners.iter().sum::<f64>() / corners.len() as f64;
        assert!(
            corners.len() >= 100 && mean < 0.3,
            "{} corners, mean {mean} px",
            corners.len()
        );
        assert!(poses >= 3, "{poses} multi-plane poses compared");
    }
}
