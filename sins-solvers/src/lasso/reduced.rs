//! The reduced problem both LASSO algorithms solve, built once from the normal equations.
//!
//! 1. The unpenalised columns U are eliminated exactly: their optimal coefficients are a linear
//!    function of the others. For the intercept — a constant column among U — this elimination
//!    *is* centring: the penalised columns enter through their centred second moments
//!    `Σ(ψ_i − ψ̄_i)(ψ_j − ψ̄_j)` and the intercept follows from the means,
//!    `φ_0 = (ȳ − Σ_j ψ̄_j·φ_j)/ψ̄_0`. The centred moments come from the accumulator
//!    ([`NormalEquations::centered_gram`](sins_core::NormalEquations::centered_gram)), which
//!    centres every block of rows before summing; forming them here as `ΨᵀΨ/m − ψ̄ψ̄ᵀ` would
//!    cancel catastrophically at the product's offsets (positions ~10³ mm, squares ~10⁶). Any
//!    other unpenalised column is eliminated by a Schur complement of those moments,
//!    `A_PP − A_PU·A_UU⁻¹·A_UP`.
//! 2. The remaining columns are scaled to unit variance (θ_j = φ_j/s_j), so the problem handed to
//!    the inner solver is well scaled whatever the units of the inputs. The penalty is carried
//!    over exactly (weights α·s_j): a change of variables, not a change of the problem.

use faer::{Mat, Side};
use sins_core::{CoreError, Diagnostic, LinearProblem, Result};

use crate::normalize::{Normalization, ScaledProblem};

/// The reduced, scaled problem shared by every target, α and algorithm:
/// minimise `½θᵀQθ − c_tᵀθ + Σ_j λ_j|θ_j| + ½Σ_j μ_j θ_j²` with `φ_P = s∘θ`.
#[derive(Debug, Clone)]
pub(crate) struct Reduced {
    pub(super) n_terms: usize,
    /// d_j of the shared normalisation (1 without it): user-unit φ_j = d_j·(working φ_j).
    pub(super) user_units: Vec<f64>,
    /// Original indices of the free (penalised, non-degenerate) columns.
    pub(super) free: Vec<usize>,
    /// Original indices of the unpenalised columns (the intercept, if any, last).
    pub(super) unpen: Vec<usize>,
    /// s_j: φ_j = s_j·θ_j (the inverse standard deviation of the centred column).
    pub(super) scale: Vec<f64>,
    /// Q = S·(A_PP − A_PU A_UU⁻¹ A_UP)·S, unit diagonal (A centred when there is an intercept).
    pub(super) q: Mat<f64>,
    /// c = S·(b_P − A_PU A_UU⁻¹ b_U), one column per target.
    pub(super) c: Mat<f64>,
    /// φ_U = base − H·θ (per target), one row per unpenalised column.
    pub(super) base: Mat<f64>,
    pub(super) h: Mat<f64>,
    /// Standard deviation of each target after the unpenalised columns (the scale of θ and of
    /// the KKT residuals).
    pub(super) y_scale: Vec<f64>,
}

/// Below this share of its raw second moment, a column's variance is rounding noise (a
/// coefficient of variation below 10⁻¹², a few thousand units in the last place of its values):
/// the column is constant. A penalised constant column gets coefficient 0; an unpenalised one is
/// the intercept.
const DEGENERATE: f64 = 1e-24;

impl Reduced {
    /// Builds the reduced problem from the normal equations (moments divided by m), in the
    /// shared normalisation's working space, with the columns `unpenalised` marks (the
    /// constant terms, the kept ones) eliminated.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when the unpenalised columns are linearly dependent
    /// (two constant terms, or a kept term that repeats another).
    pub(crate) fn new(
        problem: &LinearProblem<'_>,
        normalization: Normalization,
        unpenalised: &[bool],
    ) -> Result<Self> {
        let ne = problem.normal();
        let working = ScaledProblem::new(problem, normalization);
        let (n, k) = (ne.n_terms(), ne.n_targets());
        let m = ne.n_rows() as f64;
        let d: Vec<f64> = (0..n).map(|j| working.scale(j)).collect();
        let raw_second = |j: usize| ne.gram()[(j, j)];
        let constant = unpenalised;
        let flagged: Vec<usize> = (0..n).filter(|&j| constant[j]).collect();
        // The intercept: the first unpenalised column whose values are all the same (nonzero).
        let intercept = flagged.iter().copied().find(|&j| {
            raw_second(j) > 0.0 && ne.centered_gram()[(j, j)] <= DEGENERATE * raw_second(j)
        });
        let (gram, xty, yty) = match intercept {
            Some(_) => (ne.centered_gram(), ne.centered_xty(), ne.centered_yty()),
            None => (ne.gram(), ne.xty(), ne.yty()),
        };
        let a = |i: usize, j: usize| d[i] * d[j] * gram[(i, j)] / m;
        let b = |i: usize, t: usize| d[i] * xty[(i, t)] / m;
        let mut unpen: Vec<usize> = flagged
            .into_iter()
            .filter(|&j| Some(j) != intercept)
            .collect();
        let cand: Vec<usize> = (0..n).filter(|&j| !constant[j]).collect();
        let nu = unpen.len();
        // A_UU⁻¹ [A_UP | b_U]: one small Cholesky solve.
        let mut rhs = Mat::<f64>::zeros(nu, cand.len() + k);
        for (r, &u) in unpen.iter().enumerate() {
            for (col, &j) in cand.iter().enumerate() {
                rhs[(r, col)] = a(u, j);
            }
            for t in 0..k {
                rhs[(r, cand.len() + t)] = b(u, t);
            }
        }
        let sol = if nu == 0 {
            rhs
        } else {
            let auu = Mat::<f64>::from_fn(nu, nu, |r, c| a(unpen[r], unpen[c]));
            let llt = auu.llt(Side::Lower).map_err(|_| {
                CoreError::invalid(
                    "library",
                    format!(
                        "{} unpenalised terms",
                        nu + usize::from(intercept.is_some())
                    ),
                    "the LASSO's unpenalised terms (the constant and the `keep` terms) must be \
                     linearly independent: a repeated constant or kept term leaves them \
                     undetermined; remove the repeat",
                )
            })?;
            faer::linalg::solvers::Solve::solve(&llt, rhs.as_ref())
        };
        // Second moments after the elimination decide which candidates are free.
        let reduced = |ci: usize, cj: usize| {
            let mut v = a(cand[ci], cand[cj]);
            for r in 0..nu {
                v -= a(cand[ci], unpen[r]) * sol[(r, cj)];
            }
            v
        };
        let mut free_pos = Vec::new();
        let mut scale = Vec::new();
        for (ci, &j) in cand.iter().enumerate() {
            let var = reduced(ci, ci);
            if var > DEGENERATE * d[j] * d[j] * raw_second(j) / m && var > 0.0 {
                free_pos.push(ci);
                scale.push(1.0 / var.sqrt());
            }
        }
        let p = free_pos.len();
        let q = Mat::<f64>::from_fn(p, p, |i, j| {
            if i == j {
                1.0
            } else {
                reduced(free_pos[i], free_pos[j]) * scale[i] * scale[j]
            }
        });
        let c = Mat::<f64>::from_fn(p, k, |i, t| {
            let j = cand[free_pos[i]];
            let mut v = b(j, t);
            for r in 0..nu {
                v -= a(j, unpen[r]) * sol[(r, cand.len() + t)];
            }
            v * scale[i]
        });
        let mut base = Mat::<f64>::from_fn(nu, k, |r, t| sol[(r, cand.len() + t)]);
        let mut h = Mat::<f64>::from_fn(nu, p, |r, i| sol[(r, free_pos[i])] * scale[i]);
        let y_scale = (0..k)
            .map(|t| {
                let mut ss = yty[t] / m;
                for r in 0..nu {
                    ss -= b(unpen[r], t) * base[(r, t)];
                }
                let sd = ss.max(0.0).sqrt();
                if sd > 0.0 { sd } else { 1.0 }
            })
            .collect();
        if let Some(c0) = intercept {
            // φ_0 = (ȳ − Σ_j ψ̄_j φ_j)/ψ̄_0 over the other unpenalised and the free columns,
            // with working-space means d_j·ψ̄_j: one more row of `base − H·θ`.
            let mean = |j: usize| d[j] * ne.means()[j];
            let mean0 = mean(c0);
            let base0: Vec<f64> = (0..k)
                .map(|t| {
                    let mut v = ne.target_means()[t];
                    for (r, &u) in unpen.iter().enumerate() {
                        v -= mean(u) * base[(r, t)];
                    }
                    v / mean0
                })
                .collect();
            let h0: Vec<f64> = (0..p)
                .map(|i| {
                    let mut v = mean(cand[free_pos[i]]) * scale[i];
                    for (r, &u) in unpen.iter().enumerate() {
                        v -= mean(u) * h[(r, i)];
                    }
                    v / mean0
                })
                .collect();
            base = Mat::from_fn(
                nu + 1,
                k,
                |r, t| if r < nu { base[(r, t)] } else { base0[t] },
            );
            h = Mat::from_fn(nu + 1, p, |r, i| if r < nu { h[(r, i)] } else { h0[i] });
            unpen.push(c0);
        }
        Ok(Self {
            n_terms: n,
            user_units: d,
            free: free_pos.iter().map(|&ci| cand[ci]).collect(),
            unpen,
            scale,
            q,
            c,
            base,
            h,
            y_scale,
        })
    }
}

impl Reduced {
    /// The smallest α at which every penalised coefficient of `target` is zero:
    /// `max_j |Ψ_jᵀ(y − ȳ)|/m / l1_ratio` (scikit-learn's `alpha_max`).
    pub(crate) fn alpha_max(&self, target: usize, l1_ratio: f64) -> f64 {
        let mut best = 0.0_f64;
        for i in 0..self.n_free() {
            best = best.max((self.c[(i, target)] / self.scale[i]).abs());
        }
        best / l1_ratio.max(f64::MIN_POSITIVE)
    }

    /// [`Diagnostic::PenaltyZeroesEveryTerm`] when target `t`'s solution `theta` at `alpha`
    /// (≥ its `alpha_max`) has no penalised term, and there are penalised terms.
    pub(crate) fn zeroed(
        &self,
        t: usize,
        alpha: f64,
        l1_ratio: f64,
        theta: &[f64],
    ) -> Option<Diagnostic> {
        let alpha_max = self.alpha_max(t, l1_ratio);
        (self.n_free() > 0 && alpha >= alpha_max && theta.iter().all(|&v| v == 0.0)).then_some(
            Diagnostic::PenaltyZeroesEveryTerm {
                target: t,
                alpha,
                alpha_max,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LassoMethod, LassoParams};
    use ndarray::{Array2, Axis};
    use sins_core::{Features, Solver, Term};

    /// Inputs at offsets 10⁶ (spread 0.5) and 10³ (spread 300); terms 1, x0, x1, x1².
    fn offset_data(shift: f64) -> (Features, Array2<f64>, Array2<f64>) {
        let f = Features::new(
            vec![
                Term::Constant,
                Term::linear(0),
                Term::linear(1),
                Term::Monomial {
                    factors: vec![(1, 2)],
                },
            ],
            2,
        )
        .unwrap();
        let x = Array2::from_shape_fn((1500, 2), |(i, j)| {
            let t = i as f64;
            [
                shift + 0.5 * (t / 13.0).sin(),
                1000.0 + 300.0 * (t / 29.0).cos(),
            ][j]
        });
        let y = Array2::from_shape_fn((1500, 2), |(i, t)| {
            let (a, b) = (x[(i, 0)] - shift, x[(i, 1)]);
            [
                4.0 * a - 0.01 * b + 0.1 * ((i * 7) % 5) as f64,
                2.0 - a + 1e-5 * b * b,
            ][t]
        });
        (f, x, y)
    }

    #[test]
    fn reduced_problem_equals_a_two_pass_centring_of_the_materialised_design() {
        let (f, x, y) = offset_data(1e6);
        let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
        let psi = f.eval(x.view()).unwrap();
        let m = psi.nrows() as f64;
        // Reference: centre the materialised penalised columns and the targets (two passes),
        // then Q = correlation matrix and c = covariance with y over the standard deviation.
        let cols = psi.select(Axis(1), &[1, 2, 3]);
        let pc = &cols - &cols.mean_axis(Axis(0)).unwrap();
        let yc = &y - &y.mean_axis(Axis(0)).unwrap();
        let cov = pc.t().dot(&pc) / m;
        let cross = pc.t().dot(&yc) / m;
        let sd: Vec<f64> = (0..3).map(|j| cov[(j, j)].sqrt()).collect();
        for normalize in [false, true] {
            let r = Reduced::new(&p, normalize.into(), p.constant_terms()).unwrap();
            assert_eq!(r.free, [1, 2, 3]);
            assert_eq!(r.unpen, [0]);
            for i in 0..3 {
                for j in 0..3 {
                    let want = cov[(i, j)] / (sd[i] * sd[j]);
                    assert!(
                        (r.q[(i, j)] - want).abs() < 1e-9,
                        "Q {i},{j}: {} vs {want}",
                        r.q[(i, j)]
                    );
                }
                for t in 0..2 {
                    let want = cross[(i, t)] / sd[i];
                    let scale = (yc.column(t).dot(&yc.column(t)) / m).sqrt();
                    assert!((r.c[(i, t)] - want).abs() < 1e-9 * scale, "c {i},{t}");
                }
            }
        }
        // The variance from raw moments (ΨᵀΨ/m − ψ̄²), as before, keeps three or four digits of
        // x0's (ε·ψ̄²/σ² ≈ 2·10⁻³); the reduced problem above agreed to 10⁻⁹.
        let g = p.normal().gram();
        let mean1 = p.normal().means()[1];
        let naive = g[(1, 1)] / m - mean1 * mean1;
        assert!(
            (naive / cov[(0, 0)] - 1.0).abs() > 1e-5,
            "naive variance {naive} vs {}",
            cov[(0, 0)]
        );
    }

    #[test]
    fn lasso_coefficients_do_not_depend_on_the_inputs_offset() {
        // Shifting x0 by 10⁶ changes only the intercept (by −φ_x0·10⁶): the penalised
        // coefficients, support and the fitted values stay the same.
        let (f, x, y) = offset_data(1e6);
        let (_, x0, y0) = offset_data(0.0);
        for method in [LassoMethod::CoordinateDescent, LassoMethod::Clarabel] {
            let lasso = LassoParams::new(0.02).method(method).check().unwrap();
            let far = lasso
                .solve(&LinearProblem::new(&f, x.view(), y.view()).unwrap())
                .unwrap();
            let near = lasso
                .solve(&LinearProblem::new(&f, x0.view(), y0.view()).unwrap())
                .unwrap();
            assert_eq!(far.support, near.support);
            for t in 0..2 {
                for j in 1..4 {
                    let (a, b) = (far.coefficients[(j, t)], near.coefficients[(j, t)]);
                    assert!(
                        (a - b).abs() <= 1e-8 * (1.0 + b.abs()),
                        "{method:?} term {j} target {t}: {a} vs {b}"
                    );
                }
                let intercept = near.coefficients[(0, t)] - far.coefficients[(1, t)] * 1e6;
                assert!(
                    (far.coefficients[(0, t)] - intercept).abs() <= 1e-6 * (1.0 + intercept.abs())
                );
            }
        }
    }
}
