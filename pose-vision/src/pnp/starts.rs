//! Which closed-form starts a case gets, from the shape of its object points and from how the
//! DLT fared.
//!
//! | case | starts refined |
//! |---|---|
//! | planar (`σ3/σ2 <` the planarity threshold, 1e-3) | the two IPPE rotations of the plane |
//! | a trusted DLT start | the DLT's; the best-fit plane's two IPPE rotations as well if its refinement does not converge |
//! | any other non-planar case | the DLT's (if usable) and the two IPPE rotations of the best-fit plane |
//! | 4 or 5 non-planar points (too few for the DLT) | the two best P3P solutions over every triple; the best-fit plane's two IPPE rotations if neither is usable or their refinement does not converge |
//!
//! The DLT's start is trusted when the points are not nearly planar (`σ3/σ2 ≥` [`NEAR_PLANAR`]),
//! there are at least [`WELL_DETERMINED_POINTS`], its 3×3 block is not a reflection and its pose
//! has every point in front of the camera. Each start's translation is fitted to every point at
//! its rotation ([`translation_given_rotation`]); starts that put a point behind the camera are
//! dropped.
//!
//! # Why these starts (measured)
//! On 17 000 seeded views of the paper's target at 2–3 m, fx 600–1000 px, 0.3–1 px noise,
//! visible markers only — near head-on to a face, and from every direction within 90° of the
//! axis, `σ3/σ2` from 0 to 0.8 — the old single start (homography if planar, else the DLT with
//! its sign from the determinant) failed or stopped in the worse minimum in 16 % of the near
//! head-on views (46 % of those showing 5 markers, `σ3/σ2` ≈ 0.15). With these starts, every
//! view converges and none ends above the minimum the refinement from the true pose reaches.
//! On 20 000 seeded random slabs (6–60 points over 250 mm, relief 0–100 %, 0.5–5 m, fx
//! 400–2000 px, ≤ 1 px noise), trusting the DLT down to `σ3/σ2` = 0 leaves 81 views in the worse
//! flip minimum, 77 of them below `σ3/σ2` = 0.05; with [`NEAR_PLANAR`] at 0.1, 2 views (a
//! planar one 0.2 % above the truth's minimum, and one in a flat valley 4e-7 above it).

use nalgebra::{Rotation3, Vector2, Vector3};

use super::PnpError;
use super::dlt::{WELL_DETERMINED_POINTS, dlt_start};
use super::init::{check_count, check_image_spread, normalised_image};
use super::ippe::{plane_rotations, through_camera};
use super::linalg::translation_given_rotation;
use super::p3p::p3p_rotations;
use super::shape::PointShape;
use crate::camera::Camera;
use crate::pose::Pose;

/// `σ3/σ2` below which the points are nearly planar: the DLT's start is not trusted alone,
/// because such sets have the plane's flip ambiguity and the DLT picks a side by the noise in
/// its weakest column. At 0.1 the common views of the paper's target (5 markers near head-on,
/// `σ3/σ2` ≈ 0.15; 8–10 markers over two faces, ≈ 0.22) keep the single start and its cost, and
/// setting it to 0.2 changes no outcome in the measurements of the module docs.
pub(super) const NEAR_PLANAR: f64 = 0.1;

/// The fewest points the DLT's 11 unknowns need (two equations a point).
const DLT_POINTS: usize = 6;

/// The closed-form starts of one case: the poses to refine, and what is needed to add the
/// plane's starts later.
pub(super) struct Starts<'a> {
    object: &'a [Vector3<f64>],
    /// Undistorted normalised image coordinates.
    normalised: Vec<Vector2<f64>>,
    shape: PointShape,
    /// Every start accepted so far has all points in front of the camera.
    poses: Vec<Pose>,
    /// Whether the plane's starts have been offered.
    plane_offered: bool,
    /// The most informative refusal so far: the start with the fewest points behind the camera,
    /// else a failed translation fit.
    refused: PnpError,
    /// When the DLT's projective fit is a mirror image: its RMS reprojection error in pixels (the
    /// normalised residuals times the focal lengths), for the solver to compare with the refined
    /// pose's (see [`is_mirror_image`](super::dlt::is_mirror_image)).
    pub mirror_rmse_px: Option<f64>,
}

impl<'a> Starts<'a> {
    /// The starts for checked points in internal units (see the module docs); planar when
    /// `σ3/σ2 < planarity_threshold`.
    ///
    /// # Errors
    /// [`PnpError`] for too few or degenerate points, image points that cannot be undistorted or
    /// lie on a line, singular systems, and when no start has every point in front of the
    /// camera.
    pub fn new(
        camera: &Camera,
        object: &'a [Vector3<f64>],
        image: &[Vector2<f64>],
        planarity_threshold: f64,
    ) -> Result<Self, PnpError> {
        let n = object.len();
        check_count(n)?;
        let shape = PointShape::analyse(object)?;
        let planar = shape.flatness() < planarity_threshold;
        let normalised = normalised_image(camera, image)?;
        check_image_spread(&normalised)?;
        let mut starts = Self {
            object,
            normalised,
            shape,
            poses: Vec::with_capacity(3),
            plane_offered: false,
            refused: PnpError::Singular("the translation fit"),
            mirror_rmse_px: None,
        };
        if planar {
            let pair = plane_rotations(object, &starts.normalised, &starts.shape)?;
            starts.plane_offered = true;
            pair.into_iter().for_each(|r| {
                starts.offer_plane(r);
            });
        } else if n < DLT_POINTS {
            // Too few for the DLT's 11 unknowns: the triples' exact solutions; the best-fit
            // plane's starts if none is usable, and otherwise only if their refinement does not
            // converge (as for a trusted DLT).
            for rotation in p3p_rotations(object, &starts.normalised) {
                starts.offer(rotation);
            }
            if starts.poses.is_empty() {
                starts.add_plane_starts();
            }
        } else {
            let dlt = dlt_start(object, &starts.normalised)?;
            starts.mirror_rmse_px = dlt.mirror_residuals.map(|(sx, sy)| {
                let (fx, fy) = (camera.fx(), camera.fy());
                ((fx * fx * sx + fy * fy * sy) / n as f64).sqrt()
            });
            let trusted = starts.offer(dlt.rotation)
                && starts.mirror_rmse_px.is_none()
                && n >= WELL_DETERMINED_POINTS
                && starts.shape.flatness() >= NEAR_PLANAR;
            if !trusted {
                starts.add_plane_starts();
            }
        }
        if starts.poses.is_empty() {
            return Err(std::mem::replace(
                &mut starts.refused,
                PnpError::Singular("the closed-form start"),
            ));
        }
        Ok(starts)
    }

    /// The starts accepted so far (at least one), in the order to refine them.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// Offers the best-fit plane's two IPPE starts unless they were offered before; whether any
    /// was accepted. For non-planar points the plane is a second opinion, so a plane that yields
    /// no start is no error.
    pub fn add_plane_starts(&mut self) -> bool {
        if std::mem::replace(&mut self.plane_offered, true) {
            return false;
        }
        match plane_rotations(self.object, &self.normalised, &self.shape) {
            // Both, whether or not the first is kept.
            Ok([a, b]) => {
                let first = self.offer_plane(a);
                let second = self.offer_plane(b);
                first || second
            }
            Err(_) => false,
        }
    }

    /// [`Starts::offer`] for a plane's rotation, and if it puts points behind the camera, the
    /// same image's pose in front ([`through_camera`]) instead; whether one was kept.
    fn offer_plane(&mut self, rotation: Rotation3<f64>) -> bool {
        self.offer(rotation) || self.offer(through_camera(&rotation, &self.shape))
    }

    /// Completes `rotation` with its translation and keeps the pose if every point is in front
    /// of the camera; whether it was kept.
    fn offer(&mut self, rotation: Rotation3<f64>) -> bool {
        let pose = match translation_given_rotation(&rotation, self.object, &self.normalised) {
            Ok(translation) => Pose::new(rotation, translation),
            Err(e) => {
                if !matches!(self.refused, PnpError::BehindCamera { .. }) {
                    self.refused = e;
                }
                return false;
            }
        };
        let behind = self
            .object
            .iter()
            .filter(|p| {
                let z = pose.transform_point(p).z;
                !(z.is_finite() && z > 0.0)
            })
            .count();
        if behind == 0 {
            self.poses.push(pose);
            return true;
        }
        match self.refused {
            PnpError::BehindCamera { behind: fewest, .. } if fewest <= behind => {}
            _ => {
                self.refused = PnpError::BehindCamera {
                    behind,
                    total: self.object.len(),
                };
            }
        }
        false
    }
}
