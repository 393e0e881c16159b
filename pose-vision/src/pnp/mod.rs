//! Perspective-n-point: the pose of a known rigid point set from its image, as OpenCV's
//! `SOLVEPNP_ITERATIVE` does it, made robust for nearly planar point sets, refined by the
//! workspace's Levenberg–Marquardt solver.
//!
//! 1. **Closed-form starts** ([`initial_pose`], module `starts`): image points are undistorted
//!    to normalised coordinates; the shape of the object points is measured by the singular
//!    values of their centred coordinates, `σ3/σ2`:
//!    - planar (`<` [`PnpParams::planarity_threshold`]), ≥ 4 points: the two rotations IPPE
//!      (Collins & Bartoli 2014) reads from the plane's homography, one per side of the flip
//!      ambiguity;
//!    - non-planar, ≥ 6 points: the 12-parameter DLT with Hartley normalisation, its sign chosen
//!      by the points' depths; `R` is the nearest rotation (SVD, det +1) to the left 3×3 block;
//!      the best-fit plane's two IPPE rotations join it when the DLT is not to be trusted alone
//!      (nearly planar points, `σ3/σ2 < 0.1`; fewer than 11 points; a reflected block; points
//!      behind the camera) or its refinement does not converge;
//!    - non-planar, 4 or 5 points (too few for the DLT): the two best of every triple's P3P
//!      solutions (Grunert's quartic), scored over all the points; the best-fit plane's two
//!      IPPE rotations when neither is usable or their refinement does not converge.
//!
//!    Every start's translation is the least-squares fit to all points at its rotation.
//! 2. **Refinement** ([`PnpSolver::refine`], [`ReprojectionProblem`]): Levenberg–Marquardt on the
//!    reprojection error in pixels, with the camera's analytic Jacobian (distortion included),
//!    over `[rvec; tvec]`, from every start; the lowest reprojection error wins (ties: the first
//!    start). The solver works in units where the object points are of size one (a power of two,
//!    so exact) and reports in the caller's units.
//! 3. **Batches** ([`batch`]): the `sins pnp` input file, parsed and validated, solved case by
//!    case with one outcome per case.
//!
//! The result carries the reprojection RMSE, the iterations, the termination reason and the
//! covariance `σ²·(JᵀJ)⁻¹` of `[rvec; tvec]` with `σ² = ‖r‖²/(2N − 6)`.
//!
//! Degenerate or out-of-range input is an error ([`PnpError`]), never a panic or a hang: object
//! and image coordinates must be finite and at most [`MAX_COORDINATE`] in absolute value, and
//! the object points must reach at least [`MIN_OBJECT_SIZE`] from their origin.

pub mod batch;
mod dlt;
mod init;
mod ippe;
mod linalg;
mod multistart;
mod p3p;
mod refine;
mod roots;
mod scale;
mod shape;
mod starts;

use nalgebra::{Matrix6, SVector, Vector2, Vector3};
use sins_solvers::lm::{LevenbergMarquardt, LmError, LmParams, LmTermination};

use crate::camera::Camera;
use crate::error::VisionError;
use crate::pose::Pose;

pub use init::initial_pose;
pub use refine::ReprojectionProblem;
use scale::UnitScale;
use starts::Starts;

/// Largest absolute object or image coordinate PnP accepts. Squares of every intermediate
/// quantity then stay far inside `f64` (1e200 of 1.8e308), including the covariance of a
/// translation of this size.
pub const MAX_COORDINATE: f64 = 1e100;

/// Smallest largest-absolute-coordinate of the object points PnP accepts: below it the
/// covariance of the translation (its square) would underflow.
pub const MIN_OBJECT_SIZE: f64 = 1e-100;

/// Why PnP could not produce a pose. Each message names the fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PnpError {
    /// Fewer correspondences than the method needs.
    #[error(
        "{method} needs at least {needed} point correspondences, got {got} (each marker gives 4)"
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
    /// A coordinate beyond [`MAX_COORDINATE`].
    #[error(
        "{which} point {index} has a coordinate of magnitude {value:e}, outside the supported \
         range (absolute values up to {MAX_COORDINATE:e}); express the points in other units or \
         check the file"
    )]
    TooLarge {
        /// `"object"`, `"image"` or `"normalised image"` (pixels over the focal length).
        which: &'static str,
        /// Index of the point.
        index: usize,
        /// The offending coordinate.
        value: f64,
    },
    /// Object points all within [`MIN_OBJECT_SIZE`] of their origin.
    #[error(
        "the object points' largest coordinate is {size:e}, below the supported magnitude \
         {MIN_OBJECT_SIZE:e}; express the points in smaller units (e.g. µm instead of m)"
    )]
    TooSmall {
        /// The largest absolute object coordinate.
        size: f64,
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
    /// Every closed-form start puts object points behind the camera.
    #[error(
        "the closed-form pose puts {behind} of {total} object points behind the camera; the \
         correspondences are inconsistent (check their order, the camera intrinsics and that the \
         object coordinates are right-handed)"
    )]
    BehindCamera {
        /// Points with depth ≤ 0 at the start with the fewest.
        behind: usize,
        /// All points.
        total: usize,
    },
    /// The image fits a mirror image of the (non-planar) object points far better than any pose.
    #[error(
        "the image points fit a mirror image of the object points ({mirror_rmse_px:.3} px) far \
         better than any pose ({rmse_px:.3} px): as if the points were behind the camera or the \
         object coordinates left-handed; check the object coordinates' handedness and that the \
         image points are in the order of the object points"
    )]
    MirrorImage {
        /// Reprojection RMSE of the best pose found, pixels.
        rmse_px: f64,
        /// Reprojection RMSE of the DLT's mirror-image fit, pixels.
        mirror_rmse_px: f64,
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
            | PnpError::TooLarge { .. }
            | PnpError::TooSmall { .. }
            | PnpError::Undistort { .. }
            | PnpError::Solver(_) => VisionError::InvalidInput(message),
            PnpError::Degenerate(_)
            | PnpError::BehindCamera { .. }
            | PnpError::MirrorImage { .. }
            | PnpError::Singular(_) => VisionError::Degenerate(message),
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
    /// Closed-form starts, then the refinement of each; the lowest reprojection error wins.
    ///
    /// # Errors
    /// See [`PnpError`]: counts, non-finite or out-of-range values, degenerate geometry, points
    /// behind the camera, singular systems.
    pub fn solve(
        &self,
        camera: &Camera,
        object: &[Vector3<f64>],
        image: &[Vector2<f64>],
    ) -> Result<PnpResult, PnpError> {
        check_input(object, image)?;
        let unit = UnitScale::of(object);
        let scaled = unit.points(object);
        let mut starts = Starts::new(camera, &scaled, image, self.planarity_threshold)?;
        let best = multistart::refine_starts(&self.lm, camera, &scaled, image, &mut starts)?;
        if let Some(mirror_rmse_px) = starts.mirror_rmse_px
            && dlt::is_mirror_image(best.rmse_px, mirror_rmse_px, object.len())
        {
            return Err(PnpError::MirrorImage {
                rmse_px: best.rmse_px,
                mirror_rmse_px,
            });
        }
        Ok(unit.result_out(best))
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
        check_input(object, image)?;
        let unit = UnitScale::of(object);
        let scaled = unit.points(object);
        let result = refine::refine_with(&self.lm, camera, &scaled, image, &unit.pose_in(start))?;
        Ok(unit.result_out(result))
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

/// Shared input checks: equal counts, then [`check_object_values`], then finite image
/// coordinates within [`MAX_COORDINATE`].
fn check_input(object: &[Vector3<f64>], image: &[Vector2<f64>]) -> Result<(), PnpError> {
    if object.len() != image.len() {
        return Err(PnpError::CountMismatch {
            object: object.len(),
            image: image.len(),
        });
    }
    check_object_values(object)?;
    check_points("image", image).map(|_| ())
}

/// Finite object coordinates within [`MAX_COORDINATE`], reaching [`MIN_OBJECT_SIZE`] (unless all
/// at the origin, which the shape analysis reports as coincident).
fn check_object_values(object: &[Vector3<f64>]) -> Result<(), PnpError> {
    let size = check_points("object", object)?;
    if size > 0.0 && size < MIN_OBJECT_SIZE {
        return Err(PnpError::TooSmall { size });
    }
    Ok(())
}

/// [`PnpError::NonFinite`] or [`PnpError::TooLarge`] for the first point with a non-finite
/// coordinate or one beyond [`MAX_COORDINATE`]; else the largest absolute coordinate. One pass,
/// as it runs on every solve.
fn check_points<const D: usize>(
    which: &'static str,
    points: &[SVector<f64, D>],
) -> Result<f64, PnpError> {
    let mut size = 0.0_f64;
    for (index, p) in points.iter().enumerate() {
        let mut largest = 0.0_f64;
        for &v in p.iter() {
            if !v.is_finite() {
                return Err(PnpError::NonFinite { which, index });
            }
            largest = largest.max(v.abs());
        }
        if largest > MAX_COORDINATE {
            return Err(PnpError::TooLarge {
                which,
                index,
                value: largest,
            });
        }
        size = size.max(largest);
    }
    Ok(size)
}

#[cfg(test)]
mod tests;
