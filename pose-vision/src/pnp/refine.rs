//! Levenberg–Marquardt refinement of the reprojection error.

use argmin::core::Error;
use nalgebra::{Matrix3, Matrix6, U6, Vector2, Vector3, Vector6};
use sins_solvers::lm::{LeastSquaresProblem, LevenbergMarquardt, NormalEquations};

use super::{PnpError, PnpResult, check_input};
use crate::camera::Camera;
use crate::pose::{Pose, rotation_from_rodrigues};

/// Reprojection error of a pose `[rx, ry, rz, tx, ty, tz]`: residuals `project(pose, Xᵢ) − uvᵢ`
/// in pixels, two per point.
///
/// Implements [`LeastSquaresProblem`] on the fixed dimension 6: residuals, `JᵀJ` and `Jᵀr` come
/// from one fused pass over the points on the stack (no allocation), with the exact analytic
/// Jacobian of `[rvec; tvec]` (distortion included; the distortion polynomial is skipped when
/// every coefficient is zero). It equals [`Camera::project_params`]' per-point Jacobians to
/// rounding (tested), at about a third of the cost; see `normal_equations`. A pose that puts a point behind the camera has infinite cost,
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
        Ok(Self::new_checked(camera, object, image))
    }

    /// The problem for points that have passed [`check_input`].
    fn new_checked(
        camera: &'a Camera,
        object: &'a [Vector3<f64>],
        image: &'a [Vector2<f64>],
    ) -> Self {
        Self {
            camera,
            object,
            image,
        }
    }
}

impl LeastSquaresProblem<U6> for ReprojectionProblem<'_> {
    /// One fused pass over the points: residuals, cost, `JᵀJ` (upper triangle) and `Jᵀr`.
    ///
    /// The rotation columns are not differentiated through the Rodrigues map per point. With
    /// `q = R(r)·p`, `∂q/∂r = −[q]×·Jₗ(r)`, where `Jₗ` is the left Jacobian of SO(3), which does
    /// not depend on the point. So the pass accumulates the normal equations of the *local*
    /// parametrisation `[δω; t]` (whose rotation columns are the cheap `q × ∂uv/∂p_cam`), and
    /// they are carried over to `[r; t]` once, by `T = diag(Jₗ, I)`: `JᵀJ = TᵀAT`, `Jᵀr = Tᵀg`.
    /// The result is the exact Jacobian of `[rvec; tvec]` (the parameters, the solver's steps
    /// and the covariance keep their meaning), at a fraction of the cost.
    fn normal_equations(&self, param: &Vector6<f64>) -> Result<NormalEquations<U6>, Error> {
        let r: Vector3<f64> = param.fixed_rows::<3>(0).into();
        let t: Vector3<f64> = param.fixed_rows::<3>(3).into();
        let rot = rotation_from_rodrigues(&r).into_inner();
        let acc = if self.camera.distortion().iter().all(|&k| k == 0.0) {
            accumulate::<false>(self.camera, &rot, &t, self.object, self.image)
        } else {
            accumulate::<true>(self.camera, &rot, &t, self.object, self.image)
        };
        let Some(acc) = acc else {
            return Ok(NormalEquations {
                cost: f64::INFINITY,
                jtj: Matrix6::zeros(),
                jtr: Vector6::zeros(),
            });
        };
        Ok(acc.to_rodrigues(&left_jacobian(&r)))
    }
}

/// Upper triangle of the local `JᵀJ` (row-major, 21 entries), local `Jᵀr` and `‖r‖²`.
struct Accumulated {
    upper: [f64; 21],
    jtr: [f64; 6],
    sum_sq: f64,
}

/// Index of `(a, b)`, `a ≤ b < 6`, in the row-major upper triangle.
const fn upper_index(a: usize, b: usize) -> usize {
    a * 6 - a * (a + 1) / 2 + b
}

impl Accumulated {
    /// Adds the normal equations of a chunk of residual rows stored by column (`rows` a multiple
    /// of 4, padded with zeros): 27 dot products over contiguous columns, which vectorise and
    /// keep their accumulators in registers (per-row rank-1 updates of 27 accumulators do not).
    #[inline(always)]
    fn add_chunk(&mut self, chunk: &Chunk, rows: usize) {
        let col = |a: usize| &chunk.cols[a][..rows];
        let res = &chunk.res[..rows];
        for a in 0..6 {
            self.jtr[a] += dot4(col(a), res);
            for b in a..6 {
                self.upper[upper_index(a, b)] += dot4(col(a), col(b));
            }
        }
        self.sum_sq += dot4(res, res);
    }

    /// Normal equations over `[rvec; tvec]` from the local ones, with `jl = Jₗ(r)`.
    fn to_rodrigues(&self, jl: &Matrix3<f64>) -> NormalEquations<U6> {
        let mut a = Matrix6::zeros();
        for i in 0..6 {
            for k in i..6 {
                a[(i, k)] = self.upper[upper_index(i, k)];
                a[(k, i)] = self.upper[upper_index(i, k)];
            }
        }
        let rr = jl.transpose() * a.fixed_view::<3, 3>(0, 0) * jl;
        let rt = jl.transpose() * a.fixed_view::<3, 3>(0, 3);
        let mut jtj = a;
        jtj.fixed_view_mut::<3, 3>(0, 0).copy_from(&rr);
        jtj.fixed_view_mut::<3, 3>(0, 3).copy_from(&rt);
        jtj.fixed_view_mut::<3, 3>(3, 0).copy_from(&rt.transpose());
        let g = Vector3::new(self.jtr[0], self.jtr[1], self.jtr[2]);
        let gr = jl.transpose() * g;
        let jtr = Vector6::new(gr.x, gr.y, gr.z, self.jtr[3], self.jtr[4], self.jtr[5]);
        NormalEquations {
            cost: 0.5 * self.sum_sq,
            jtj,
            jtr,
        }
    }
}

/// The fused pass; `None` when a point is not in front of the camera. `DISTORTED = false`
/// skips the distortion polynomial (all coefficients zero), chosen once outside the loop.
#[inline(always)]
fn accumulate<const DISTORTED: bool>(
    camera: &Camera,
    rot: &Matrix3<f64>,
    t: &Vector3<f64>,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Option<Accumulated> {
    let (fx, fy, cx, cy) = (camera.fx(), camera.fy(), camera.cx(), camera.cy());
    let mut acc = Accumulated {
        upper: [0.0; 21],
        jtr: [0.0; 6],
        sum_sq: 0.0,
    };
    let mut chunk = Chunk {
        cols: [[0.0; CHUNK_ROWS]; 6],
        res: [0.0; CHUNK_ROWS],
    };
    for (objects, images) in object
        .chunks(CHUNK_ROWS / 2)
        .zip(image.chunks(CHUNK_ROWS / 2))
    {
        for (k, (xo, uv)) in objects.iter().zip(images).enumerate() {
            let q = rot * xo;
            let pc = q + t;
            // Also false for a NaN depth; the image is finite (checked), so a non-finite x or
            // y makes the cost non-finite, which the solver rejects as well.
            if pc.z.is_nan() || pc.z <= 0.0 {
                return None;
            }
            let iz = 1.0 / pc.z;
            let (x, y) = (pc.x * iz, pc.y * iz);
            // Rows of ∂uv/∂p_cam.
            let (u, v, du, dv) = if DISTORTED {
                let (xd, jd) = camera.distort_with_jacobian(&Vector2::new(x, y));
                // f·jd·∂xn/∂p_cam with ∂xn/∂p_cam = iz·[[1, 0, −x], [0, 1, −y]].
                let row = |f: f64, j0: f64, j1: f64| {
                    let (s0, s1) = (f * iz * j0, f * iz * j1);
                    Vector3::new(s0, s1, -(s0 * x + s1 * y))
                };
                (
                    fx * xd.x + cx,
                    fy * xd.y + cy,
                    row(fx, jd[(0, 0)], jd[(0, 1)]),
                    row(fy, jd[(1, 0)], jd[(1, 1)]),
                )
            } else {
                let (fxz, fyz) = (fx * iz, fy * iz);
                (
                    fx * x + cx,
                    fy * y + cy,
                    Vector3::new(fxz, 0.0, -fxz * x),
                    Vector3::new(0.0, fyz, -fyz * y),
                )
            };
            // Local rotation columns: du·(−[q]×) = (q × du)ᵀ.
            let (wu, wv) = (q.cross(&du), q.cross(&dv));
            let (i, j) = (2 * k, 2 * k + 1);
            for (a, (eu, ev)) in [wu.x, wu.y, wu.z, du.x, du.y, du.z]
                .into_iter()
                .zip([wv.x, wv.y, wv.z, dv.x, dv.y, dv.z])
                .enumerate()
            {
                chunk.cols[a][i] = eu;
                chunk.cols[a][j] = ev;
            }
            chunk.res[i] = u - uv.x;
            chunk.res[j] = v - uv.y;
        }
        // Zero the padding up to a multiple of 4 rows (at most two).
        let rows = 2 * objects.len();
        let padded = rows.next_multiple_of(4);
        for r in rows..padded {
            for c in &mut chunk.cols {
                c[r] = 0.0;
            }
            chunk.res[r] = 0.0;
        }
        acc.add_chunk(&chunk, padded);
    }
    Some(acc)
}

/// Residual rows per chunk of the fused pass (a multiple of 4).
const CHUNK_ROWS: usize = 64;

/// The Jacobian rows (by column, over `[δω; t]`) and residuals of up to `CHUNK_ROWS / 2` points.
struct Chunk {
    cols: [[f64; CHUNK_ROWS]; 6],
    res: [f64; CHUNK_ROWS],
}

/// `a·b` over a length that is a multiple of 4, with four independent partial sums.
#[inline(always)]
fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    for (x, y) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for l in 0..4 {
            s[l] += x[l] * y[l];
        }
    }
    (s[0] + s[2]) + (s[1] + s[3])
}

/// Left Jacobian of SO(3) at the Rodrigues vector `r`:
/// `Jₗ = I + (1 − cosθ)/θ²·[r]× + (θ − sinθ)/θ³·[r]×²`, so that
/// `R(r + δ) ≈ exp([Jₗ·δ]×)·R(r)` and `∂(R(r)·p)/∂r = −[R(r)·p]×·Jₗ`.
pub(crate) fn left_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = r.norm_squared();
    // Taylor series below θ² = 1e-4 (truncation ≤ θ⁶/8! relative), closed forms above.
    let (b, c) = if t2 < 1e-4 {
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        let th = t2.sqrt();
        let (s, co) = th.sin_cos();
        ((1.0 - co) / t2, (th - s) / (t2 * th))
    };
    let k = r.cross_matrix();
    Matrix3::identity() + k * b + k * k * c
}

/// Refines `start` with `lm` and assembles the result, for points that have passed
/// [`check_input`] (both callers check once, before any start is refined).
pub(super) fn refine_with(
    lm: &LevenbergMarquardt,
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    start: &Pose,
) -> Result<PnpResult, PnpError> {
    let problem = ReprojectionProblem::new_checked(camera, object, image);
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
