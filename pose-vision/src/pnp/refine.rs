//! Levenberg–Marquardt refinement of the reprojection error.

use argmin::core::Error;
use nalgebra::{Matrix6, U6, Vector2, Vector3, Vector6};
use sins_solvers::lm::{LeastSquaresProblem, LevenbergMarquardt, NormalEquations};

use super::{PnpError, PnpResult, check_input};
use crate::camera::Camera;
use crate::pose::Pose;

/// Reprojection error of a pose `[rx, ry, rz, tx, ty, tz]`: residuals `project(pose, Xᵢ) − uvᵢ`
/// in pixels, two per point.
///
/// Implements [`LeastSquaresProblem`] on the fixed dimension 6: `JᵀJ` and `Jᵀr` are accumulated
/// point by point from the camera's analytic 2×6 Jacobians in stack-allocated matrices, so an
/// evaluation allocates nothing. A pose that puts a point behind the camera has infinite cost,
/// which makes the solver reject that step.
#[derive(Debug, Clone, Copy)]
pub struct ReprojectionProblem<'a> {
    camera: &'a Camera,
    object: &'a [Vector3<f64>],
    image: &'a [Vector2<f64>],
}

impl<'a> ReprojectionProblem<'a> {
    /// The problem for matched object and image points.
    ///
    /// # Errors
    /// [`PnpError::CountMismatch`], [`PnpError::NonFinite`].
    pub fn new(
        camera: &'a Camera,
        object: &'a [Vector3<f64>],
        image: &'a [Vector2<f64>],
    ) -> Result<Self, PnpError> {
        check_input(object, image)?;
        Ok(Self {
            camera,
            object,
            image,
        })
    }
}

impl LeastSquaresProblem<U6> for ReprojectionProblem<'_> {
    fn normal_equations(&self, param: &Vector6<f64>) -> Result<NormalEquations<U6>, Error> {
        let projector = self.camera.projector(param);
        let mut jtj = Matrix6::zeros();
        let mut jtr = Vector6::zeros();
        let mut sum_sq = 0.0;
        for (xo, uv) in self.object.iter().zip(self.image) {
            let Ok(proj) = projector.project(xo) else {
                return Ok(NormalEquations {
                    cost: f64::INFINITY,
                    jtj,
                    jtr,
                });
            };
            let r = proj.uv - uv;
            sum_sq += r.norm_squared();
            // Upper triangle only (21 of 36 entries): this loop is a fifth of a PnP solve.
            let j = &proj.d_params;
            for a in 0..6 {
                let (j0, j1) = (j[(0, a)], j[(1, a)]);
                jtr[a] += j0 * r.x + j1 * r.y;
                for b in a..6 {
                    jtj[(a, b)] += j0 * j[(0, b)] + j1 * j[(1, b)];
                }
            }
        }
        jtj.fill_lower_triangle_with_upper_triangle();
        Ok(NormalEquations {
            cost: 0.5 * sum_sq,
            jtj,
            jtr,
        })
    }
}

/// Refines `start` with `lm` and assembles the result.
pub(super) fn refine_with(
    lm: &LevenbergMarquardt,
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    start: &Pose,
) -> Result<PnpResult, PnpError> {
    let problem = ReprojectionProblem::new(camera, object, image)?;
    if object.len() < 3 {
        return Err(PnpError::TooFewPoints {
            method: "the refinement",
            needed: 3,
            got: object.len(),
        });
    }
    let report = lm.minimize(&problem, start.params())?;
    let n = object.len() as f64;
    let sum_sq = 2.0 * report.cost;
    let dof = 2.0 * n - 6.0;
    let covariance = (dof > 0.0)
        .then(|| report.jtj.cholesky())
        .flatten()
        .map(|c| c.inverse() * (sum_sq / dof));
    Ok(PnpResult {
        pose: Pose::from_params(&report.param),
        rmse_px: (sum_sq / n).sqrt(),
        iterations: report.iterations,
        converged: report.converged(),
        termination: report.termination,
        covariance,
    })
}
