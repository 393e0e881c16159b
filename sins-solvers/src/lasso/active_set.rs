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
//! 2. the pattern's linear system is solved (one Cholesky factorisation, one step of iterative
//!    refinement), and a discrete line search from θ towards that solution takes whichever of
//!    the solution and the points where an active coefficient crosses zero has the least
//!    objective, so the objective never increases and coefficients leave the pattern exactly.
//!
//! Every step lowers the objective on a new pattern, so the search ends in a finite number of
//! steps; from a good warm start it takes one or two. It reports failure (and leaves θ alone)
//! only for a singular system or when rounding stalls it, and its result is accepted only when
//! it satisfies every KKT condition within the tolerance — the same test coordinate descent
//! stops on.

use faer::{Mat, Side};

use super::Subproblem;

impl Subproblem<'_> {
    /// The objective `½θᵀ(Q + diag μ)θ − cᵀθ + Σ λ_j|θ_j|` (up to the constant ½yᵀy/m).
    fn objective(&self, theta: &[f64]) -> f64 {
        let mut f = 0.0;
        for (j, &tj) in theta.iter().enumerate() {
            if tj == 0.0 {
                continue;
            }
            let col = self.q.col_as_slice(j);
            let mut qt = 0.0;
            for (i, &ti) in theta.iter().enumerate() {
                qt += col[i] * ti;
            }
            f += tj * (0.5 * (qt + self.mu[j] * tj) - self.c[j]) + self.lambda[j] * tj.abs();
        }
        f
    }

    /// Runs the feature-sign search (see the [module documentation](self)) from `theta`.
    /// On success `theta` holds the optimum, exactly sparse, and the number of linear solves is
    /// returned; on failure `theta` is unchanged.
    pub(crate) fn polish(&self, theta: &mut [f64]) -> Option<usize> {
        let p = theta.len();
        let tol = self.control.tol;
        let mut x = theta.to_vec();
        let mut f = self.objective(&x);
        // Signs of the pattern: those of x, plus the coordinate activated at this step.
        let mut sigma: Vec<f64> = vec![0.0; p];
        let mut candidate = vec![0.0; p];
        let mut full_step = false;
        for step in 0..(4 * p + 16) {
            let g = self.gradient(&x);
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
                        theta.copy_from_slice(&x);
                        return Some(step);
                    }
                    _ => {}
                }
            }
            // The pattern's solution z.
            let support: Vec<usize> = (0..p).filter(|&j| sigma[j] != 0.0).collect();
            let s = support.len();
            let lhs = Mat::<f64>::from_fn(s, s, |a, b| {
                let (i, j) = (support[a], support[b]);
                self.q[(i, j)] + if a == b { self.mu[i] } else { 0.0 }
            });
            let llt = lhs.llt(Side::Lower).ok()?;
            let rhs = Mat::<f64>::from_fn(s, 1, |a, _| {
                let j = support[a];
                self.c[j] - self.lambda[j] * sigma[j]
            });
            let mut z = faer::linalg::solvers::Solve::solve(&llt, rhs.as_ref());
            // One step of iterative refinement: the Gram matrix of raw-unit data is ill
            // conditioned, and the KKT test downstream is strict.
            let residual = &rhs - &lhs * &z;
            z += faer::linalg::solvers::Solve::solve(&llt, residual.as_ref());
            if !(0..s).all(|a| z[(a, 0)].is_finite()) {
                return None;
            }
            // Discrete line search over t = 1 and the zero crossings of x + t·(z − x).
            let mut best: Option<(f64, f64, Option<usize>)> = None;
            let mut consider = |t: f64, zeroed: Option<usize>, candidate: &mut [f64]| {
                candidate.fill(0.0);
                for (a, &j) in support.iter().enumerate() {
                    candidate[j] = x[j] + t * (z[(a, 0)] - x[j]);
                }
                if let Some(j) = zeroed {
                    candidate[j] = 0.0;
                }
                let fc = self.objective(candidate);
                if best.is_none_or(|(fb, _, _)| fc < fb) {
                    best = Some((fc, t, zeroed));
                }
            };
            consider(1.0, None, &mut candidate);
            for (a, &j) in support.iter().enumerate() {
                let (xj, zj) = (x[j], z[(a, 0)]);
                if xj != 0.0 && (zj == 0.0 || zj.signum() != xj.signum()) {
                    consider(xj / (xj - zj), Some(j), &mut candidate);
                }
            }
            let (fb, t, zeroed) = best?;
            // Rounding can make a step at the optimum look a hair worse; a real increase means
            // the search has stalled.
            if fb > f + 1e-12 * f.abs().max(1e-300) {
                return None;
            }
            for (a, &j) in support.iter().enumerate() {
                x[j] = x[j] + t * (z[(a, 0)] - x[j]);
            }
            if let Some(j) = zeroed {
                x[j] = 0.0;
            }
            f = fb;
            // Landing on z with the pattern's own signs solves the pattern: the next test of its
            // KKT conditions can fail only by rounding.
            full_step = zeroed.is_none() && support.iter().all(|&j| x[j].signum() == sigma[j]);
        }
        None
    }
}
