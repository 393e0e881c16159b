//! Perspective-n-point: the pose of a known rigid point set from its image, as OpenCV's
//! `SOLVEPNP_ITERATIVE` does it, refined by the workspace's Levenberg–Marquardt solver.
//!
//! 1. **Closed-form start** ([`initial_pose`]): image points are undistorted to normalised
//!    coordinates; the object points are tested for planarity by the singular values of their
//!    centred coordinates (`σ3/σ2 <` [`PnpParams::planarity_threshold`]).
//!    - non-planar, ≥ 6 points: the 12-parameter DLT with Hartley normalisation; `R` is the
//!      nearest rotation (SVD, det +1) to the left 3×3 block and the scale is the mean of its
//!      singular values;
//!    - planar, ≥ 4 points: a homography (normalised DLT) from the plane's own 2-D frame,
//!      decomposed into `R` (orthonormalised) and `t`.
//! 2. **Refinement** ([`PnpSolver::refine`], [`ReprojectionProblem`]): Levenberg–Marquardt on the reprojection error in pixels, with
//!    the camera's analytic Jacobian (distortion included), over `[rvec; tvec]`.
//!
//! The result carries the reprojection RMSE, the iterations, the termination reason and the
//! covariance `σ²·(JᵀJ)⁻¹` of `[rvec; tvec]` with `σ² = ‖r‖²/(2N − 6)`.
//!
//! Degenerate input is an error ([`PnpError`]), never a panic.

mod init;
mod refine;

use nalgebra::{Matrix6, Vector2, Vector3};
use sins_solvers::lm::{LevenbergMarquardt, LmError, LmParams, LmTermination};

use crate::camera::Camera;
use crate::error::VisionError;
use crate::pose::Pose;

pub use init::initial_pose;
pub use refine::ReprojectionProblem;

/// Why PnP could not produce a pose. Each message names the fix.
#[derive(Debug, thiserror::Error)]
pub enum PnpError {
    /// Fewer correspondences than the method needs.
    #[error(
        "{method} needs at least {needed} point correspondences, got {got}; detect more markers"
    )]
    TooFewPoints {
        /// The method that was selected (by the planarity test).
        method: &'static str,
        /// Its minimum.
        needed: usize,
        /// Correspondences given.
        got: usize,
    },
    /// Object and image point lists of different lengths.
    #[error(
        "{object} object points but {image} image points; every object point needs exactly one \
         image point, in the same order"
    )]
    CountMismatch {
        /// Number of object points.
        object: usize,
        /// Number of image points.
        image: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("{which} point {index} has a non-finite coordinate")]
    NonFinite {
        /// `"object"` or `"image"`.
        which: &'static str,
        /// Index of the point.
        index: usize,
    },
    /// Point geometry that does not determine a pose.
    #[error("degenerate correspondences: {0}")]
    Degenerate(String),
    /// An image point that the distortion model cannot invert.
    #[error("image point {index} cannot be undistorted: {source}")]
    Undistort {
        /// Index of the point.
        index: usize,
        /// The camera's error.
        source: VisionError,
    },
    /// The closed-form pose puts object points behind the camera.
    #[error(
        "the closed-form pose puts {behind} of {total} object points behind the camera; the \
         correspondences are inconsistent (check their order and the camera intrinsics)"
    )]
    BehindCamera {
        /// Points with depth ≤ 0.
        behind: usize,
        /// All points.
        total: usize,
    },
    /// A linear system of the method was (numerically) singular.
    #[error("singular system in {0}; the correspondences are (nearly) degenerate")]
    Singular(&'static str),
    /// The Levenberg–Marquardt solver failed.
    #[error(transparent)]
    Solver(#[from] LmError),
}

impl From<PnpError> for VisionError {
    /// `VisionError` has no PnP variant; invalid input and degenerate geometry map onto the
    /// closest ones, with the full PnP message.
    fn from(err: PnpError) -> Self {
        let message = err.to_string();
        match err {
            PnpError::TooFewPoints { .. }
            | PnpError::CountMismatch { .. }
            | PnpError::NonFinite { .. }
            | PnpError::Undistort { .. }
            | PnpError::Solver(_) => VisionError::InvalidInput(message),
            PnpError::Degenerate(_) | PnpError::BehindCamera { .. } | PnpError::Singular(_) => {
                VisionError::Degenerate(message)
            }
        }
    }
}

/// Hyperparameters of PnP.
#[derive(Debug, Clone, PartialEq)]
pub struct PnpParams {
    /// Object points count as planar when `σ3/σ2` of their centred coordinates is below this.
    pub planarity_threshold: f64,
    /// The Levenberg–Marquardt settings of the refinement.
    pub lm: LmParams,
}

impl Default for PnpParams {
    fn default() -> Self {
        Self {
            planarity_threshold: 1e-3,
            // A relative cost decrease of 1e-8 is far below what the corner noise resolves (it
            // stops about one confirming evaluation earlier than 1e-12, ~15 % of a solve);
            // noise-free data still converge to rounding because their cost falls quadratically
            // and they stop on the step or gradient test instead.
            //
            // The solver's predicted-decrease test (`ftol_predicted`) stays off: at 1e-10 it
            // saves ~0.7 of ~4.6 evaluations per solve at the same RMSE (to 5e-11), but stops
            // ~1e-7 rad short of the minimum the tests pin the pose to; at 1e-14 it saves ~1 %.
            lm: LmParams {
                ftol: 1e-8,
                ..LmParams::default()
            },
        }
    }
}

impl PnpParams {
    /// Validates the parameters.
    ///
    /// # Errors
    /// [`PnpError::Solver`] with [`LmError::InvalidParameter`] naming the bad setting (the
    /// planarity threshold included, so that one variant covers every setting).
    pub fn check(self) -> Result<PnpSolver, PnpError> {
        if !(self.planarity_threshold.is_finite()
            && self.planarity_threshold > 0.0
            && self.planarity_threshold < 1.0)
        {
            return Err(LmError::InvalidParameter {
                name: "planarity_threshold",
                value: self.planarity_threshold,
                requirement: "in (0, 1)",
            }
            .into());
        }
        Ok(PnpSolver {
            planarity_threshold: self.planarity_threshold,
            lm: self.lm.check()?,
        })
    }
}

/// A validated PnP configuration (build it with [`PnpParams::check`]).
#[derive(Debug, Clone)]
pub struct PnpSolver {
    planarity_threshold: f64,
    lm: LevenbergMarquardt,
}

/// The estimated pose with its quality figures.
#[derive(Debug, Clone, PartialEq)]
pub struct PnpResult {
    /// `p_cam = R·p_obj + t`.
    pub pose: Pose,
    /// Root-mean-square reprojection error over all points, `sqrt(‖r‖²/N)`, in pixels.
    pub rmse_px: f64,
    /// Levenberg–Marquardt iterations.
    pub iterations: u64,
    /// Whether a convergence test stopped the refinement.
    pub converged: bool,
    /// Why the refinement stopped.
    pub termination: LmTermination,
    /// Covariance of `[rx, ry, rz, tx, ty, tz]` (rad, units of the points): `σ²·(JᵀJ)⁻¹` with
    /// `σ² = ‖r‖²/(2N − 6)`. `None` when `JᵀJ` is singular or `N = 3`.
    pub covariance: Option<Matrix6<f64>>,
}

impl PnpSolver {
    /// Closed-form start, then refinement.
    ///
    /// # Errors
    /// See [`PnpError`]: counts, non-finite values, degenerate geometry, points behind the
    /// camera, singular systems.
    pub fn solve(
        &self,
        camera: &Camera,
        object: &[Vector3<f64>],
        image: &[Vector2<f64>],
    ) -> Result<PnpResult, PnpError> {
        let start = init::initial_pose_with(camera, object, image, self.planarity_threshold)?;
        self.refine(camera, object, image, &start)
    }

    /// Refines `start` by Levenberg–Marquardt (e.g. to explore another local minimum).
    ///
    /// # Errors
    /// As [`PnpSolver::solve`] for the input checks; [`PnpError::Solver`] if `start` puts a point
    /// behind the camera.
    pub fn refine(
        &self,
        camera: &Camera,
        object: &[Vector3<f64>],
        image: &[Vector2<f64>],
        start: &Pose,
    ) -> Result<PnpResult, PnpError> {
        refine::refine_with(&self.lm, camera, object, image, start)
    }
}

/// [`PnpSolver::solve`] with [`PnpParams::default`].
///
/// # Errors
/// As [`PnpSolver::solve`].
pub fn solve_pnp(
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Result<PnpResult, PnpError> {
    PnpParams::default().check()?.solve(camera, object, image)
}

/// Shared input checks: equal counts and finite coordinates.
fn check_input(object: &[Vector3<f64>], image: &[Vector2<f64>]) -> Result<(), PnpError> {
    if object.len() != image.len() {
        return Err(PnpError::CountMismatch {
            object: object.len(),
            image: image.len(),
        });
    }
    if let Some(index) = object.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(PnpError::NonFinite {
            which: "object",
            index,
        });
    }
    if let Some(index) = image.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(PnpError::NonFinite {
            which: "image",
            index,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests;
