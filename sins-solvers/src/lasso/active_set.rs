//! The exact finish both LASSO algorithms share: an active-set (feature-sign) search.
//!
//! On a fixed sign pattern σ the elastic-net KKT conditions are linear,
//! `(Q_SS + diag μ_S)·θ_S = c_S − λ_S∘σ_S`, so once the pattern is right one small Cholesky solve
//! gives the optimum to rounding error. A warm start's pattern is often off by a few terms,
//! though: coordinate descent on the ill-conditioned Gram matrix of raw-unit data (x and x² at an
//! offset of 1000 mm) takes thousands of sweeps to let a coefficient die or to settle a sign, and
//! an interior point leaves would-be zeros at ~1e-9. So instead of accepting or rejecting the
//! pattern, the polish repairs it, by the *feature-sign search* of Lee, Battle, Raina & Ng
//! ("Efficient sparse coding algorithms", NIPS 2006):
//!
//! 1. if the active coefficients satisfy their KKT conditions, the zero coefficient that
//!    violates `|g_j| ≤ λ_j` most (g = c − Qθ) is activated with the sign of `g_j`; if none does,
//!    θ is optimal;
//! 2. the pattern's linear system is solved (a Cholesky factor, one step of iterative
//!    refinement), and a discrete line search from θ towards that solution takes whichever of
//!    the solution and the points where an active coefficient crosses zero has the least
//!    objective, so the objective never increases and coefficients leave the pattern exactly.
//!
//! Every step lowers the objective on a new pattern, so the search ends in a finite number of
//! steps; from a good warm start it takes one or two. It reports failure (and leaves θ alone)
//! only for a singular system or when rounding stalls it, and its result is accepted only when
//! it satisfies every KKT condition within the tolerance — the same test coordinate descent
//! stops on.
//!
//! Consecutive patterns differ by a term or two, so the factor is not recomputed per step: the
//! [`Workspace`] holds an [`IncrementalCholesky`] of the pattern's system that drops the
//! coordinates leaving the pattern (a Givens update) and borders itself with those joining
//! (a forward substitution), O(s²) per change instead of the O(s³) of a fresh factorisation —
//! the fresh factorisations were about a third of the solve on `sins fit --solver lasso
//! --normalize rms`. The systems are at most p × p (27 for the paper's library), small enough
//! that plain loops beat faer's setup; and the line search prices each candidate step in O(s)
//! from the objective's exact quadratic along the search direction, not by evaluating the
//! objective (O(p·s)) at every candidate.

use super::Subproblem;
use super::workspace::Workspace;
use crate::linalg::IncrementalCholesky;

impl Subproblem<'_> {
    /// The objective `½θᵀ(Q + diag μ)θ − cᵀθ + Σ λ_j|θ_j|` (up to the constant ½yᵀy/m) at θ with
    /// gradient `g = c − Qθ`, in O(p): `θᵀQθ = θᵀ(c − g)`.
    fn objective_at(&self, theta: &[f64], g: &[f64]) -> f64 {
        let mut f = 0.0;
        for (j, &tj) in theta.iter().enumerate() {
            if tj != 0.0 {
                f += tj * (0.5 * (self.mu[j] * tj - self.c[j] - g[j])) + self.lambda[j] * tj.abs();
            }
        }
        f
    }

    /// Runs the feature-sign search (see the [module documentation](self)) from `theta`.
    /// On success `theta` holds the optimum, exactly sparse, and the number of linear solves is
    /// returned; on failure `theta` is unchanged.
    pub(crate) fn polish(&self, theta: &mut [f64], ws: &mut Workspace) -> Option<usize> {
        let p = theta.len();
        let tol = self.control.tol;
        let Workspace {
            x,
            gx: g,
            sigma,
            factor,
            rhs,
            z,
            residual: d,
            ..
        } = ws;
        x.copy_from_slice(theta);
        factor.clear();
        let mut full_step = false;
        for step in 0..(4 * p + 16) {
            self.gradient_into(x, g);
            let f = self.objective_at(x, g);
            for j in 0..p {
                sigma[j] = if x[j] == 0.0 { 0.0 } else { x[j].signum() };
            }
            let active_ok = (0..p)
                .filter(|&j| x[j] != 0.0)
                .all(|j| (g[j] - self.mu[j] * x[j] - self.lambda[j] * sigma[j]).abs() <= tol);
            if !active_ok && full_step {
                // A full step solved this very pattern: rounding, not the pattern, is at fault.
                return None;
            }
            if active_ok {
                let worst = (0..p)
                    .filter(|&j| x[j] == 0.0)
                    .map(|j| (j, g[j].abs() - self.lambda[j]))
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                match worst {
                    Some((j, v)) if v > tol => sigma[j] = g[j].signum(),
                    // Optimal within the tolerance; it ends on the pattern's exact solution, so
                    // an interior point's approximate coefficients are replaced too.
                    _ if full_step => {
                        theta.copy_from_slice(x);
                        return Some(step);
                    }
                    _ => {}
                }
            }
            // The pattern's solution z.
            if !self.factor_pattern(sigma, factor) {
                return None;
            }
            let support = factor.members();
            let s = support.len();
            for (a, &j) in support.iter().enumerate() {
                rhs[a] = self.c[j] - self.lambda[j] * sigma[j];
            }
            z[..s].copy_from_slice(&rhs[..s]);
            factor.solve_in_place(&mut z[..s]);
            // One step of iterative refinement: the Gram matrix of raw-unit data is ill
            // conditioned, and the KKT test downstream is strict.
            self.pattern_residual(support, &rhs[..s], &z[..s], &mut d[..s]);
            factor.solve_in_place(&mut d[..s]);
            for a in 0..s {
                z[a] += d[a];
            }
            if !z[..s].iter().all(|v| v.is_finite()) {
                return None;
            }
            // Discrete line search over t = 1 and the zero crossings of x + t·d, d = z − x: the
            // smooth part changes by t·slope + ½t²·curvature (exactly: it is quadratic), the L1
            // part is summed over the pattern (x is zero off it).
            let mut slope = 0.0;
            for (a, &j) in support.iter().enumerate() {
                d[a] = z[a] - x[j];
                slope += d[a] * (self.mu[j] * x[j] - g[j]);
            }
            let curvature = self.pattern_curvature(support, &d[..s]);
            let change = |t: f64, zeroed: Option<usize>| {
                let mut v = t * slope + 0.5 * t * t * curvature;
                for (a, &j) in support.iter().enumerate() {
                    let new = if zeroed == Some(a) {
                        0.0
                    } else {
                        x[j] + t * d[a]
                    };
                    v += self.lambda[j] * (new.abs() - x[j].abs());
                }
                v
            };
            let mut best = (change(1.0, None), 1.0, None);
            for (a, &j) in support.iter().enumerate() {
                let (xj, zj) = (x[j], z[a]);
                if xj != 0.0 && (zj == 0.0 || zj.signum() != xj.signum()) {
                    let t = xj / (xj - zj);
                    let v = change(t, Some(a));
                    if v < best.0 {
                        best = (v, t, Some(a));
                    }
                }
            }
            let (fb, t, zeroed) = best;
            // Rounding can make a step at the optimum look a hair worse; a real increase means
            // the search has stalled.
            if fb.is_nan() || fb > 1e-12 * f.abs().max(1e-300) {
                return None;
            }
            for (a, &j) in support.iter().enumerate() {
                x[j] = if zeroed == Some(a) {
                    0.0
                } else if t == 1.0 {
                    z[a]
                } else {
                    x[j] + t * d[a]
                };
            }
            // Landing on z with the pattern's own signs solves the pattern: the next test of its
            // KKT conditions can fail only by rounding.
            full_step = zeroed.is_none() && support.iter().all(|&j| x[j] * sigma[j] > 0.0);
        }
        None
    }

    /// Brings `factor` to the Cholesky factor of `Q_SS + diag μ_S` for the pattern S of σ (in
    /// the factor's order): the members off the pattern leave, then the pattern's other
    /// coordinates join in index order. `false` when the system is not positive definite.
    fn factor_pattern(&self, sigma: &[f64], factor: &mut IncrementalCholesky) -> bool {
        // From the back, so the positions still to visit stay put.
        for r in (0..factor.members().len()).rev() {
            if sigma[factor.members()[r]] == 0.0 {
                factor.remove(r);
            }
        }
        for (j, &sj) in sigma.iter().enumerate() {
            if sj != 0.0 && !factor.contains(j) {
                let col = self.q.col_as_slice(j);
                let entry = |i: usize| if i == j { col[i] + self.mu[j] } else { col[i] };
                if !factor.push(j, entry) {
                    return false;
                }
            }
        }
        true
    }

    /// `rhs − (Q_SS + diag μ_S)·z` into `out`.
    fn pattern_residual(&self, support: &[usize], rhs: &[f64], z: &[f64], out: &mut [f64]) {
        for (a, &i) in support.iter().enumerate() {
            let col = self.q.col_as_slice(i);
            let mut v = rhs[a] - self.mu[i] * z[a];
            for (b, &j) in support.iter().enumerate() {
                v -= col[j] * z[b];
            }
            out[a] = v;
        }
    }

    /// `dᵀ(Q_SS + diag μ_S)d`.
    fn pattern_curvature(&self, support: &[usize], d: &[f64]) -> f64 {
        let mut total = 0.0;
        for (a, &i) in support.iter().enumerate() {
            let col = self.q.col_as_slice(i);
            let mut v = self.mu[i] * d[a];
            for (b, &j) in support.iter().enumerate() {
                v += col[j] * d[b];
            }
            total += d[a] * v;
        }
        total
    }
}
