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
//!
//! The systems are at most p × p (27 for the paper's library), so they are factored in the
//! [`Workspace`]'s buffers by a plain Cholesky rather than through faer, whose setup for a
//! matrix this small cost more than the factorisation; and the line search prices each
//! candidate step in O(s) from the objective's exact quadratic along the search direction,
//! not by evaluating the objective (O(p·s)) at every candidate.

use super::Subproblem;
use super::workspace::Workspace;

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
            support,
            factor,
            rhs,
            z,
            residual: d,
            ..
        } = ws;
        x.copy_from_slice(theta);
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
            support.clear();
            support.extend((0..p).filter(|&j| sigma[j] != 0.0));
            let s = support.len();
            let factor = &mut factor[..s * s];
            if !self.factor_pattern(support, factor) {
                return None;
            }
            for (a, &j) in support.iter().enumerate() {
                rhs[a] = self.c[j] - self.lambda[j] * sigma[j];
            }
            z[..s].copy_from_slice(&rhs[..s]);
            solve_factored(factor, &mut z[..s]);
            // One step of iterative refinement: the Gram matrix of raw-unit data is ill
            // conditioned, and the KKT test downstream is strict.
            self.pattern_residual(support, &rhs[..s], &z[..s], &mut d[..s]);
            solve_factored(factor, &mut d[..s]);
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

    /// The Cholesky factor L (row-major s × s, lower triangle) of `Q_SS + diag μ_S` for the
    /// coordinates `support`, into `l`; `false` when the system is not positive definite.
    fn factor_pattern(&self, support: &[usize], l: &mut [f64]) -> bool {
        let s = support.len();
        for (a, &i) in support.iter().enumerate() {
            let col = self.q.col_as_slice(i);
            for (b, &j) in support[..=a].iter().enumerate() {
                l[a * s + b] = col[j];
            }
            l[a * s + a] += self.mu[i];
        }
        for k in 0..s {
            let (done, rest) = l.split_at_mut(k * s);
            let row_k = &mut rest[..s];
            // Row k of L from the rows above it (left-looking, contiguous dot products).
            for b in 0..k {
                let row_b = &done[b * s..b * s + b + 1];
                let dot: f64 = row_k[..b].iter().zip(&row_b[..b]).map(|(u, v)| u * v).sum();
                row_k[b] = (row_k[b] - dot) / row_b[b];
            }
            let pivot = row_k[k] - row_k[..k].iter().map(|v| v * v).sum::<f64>();
            if !pivot.is_finite() || pivot <= 0.0 {
                return false;
            }
            row_k[k] = pivot.sqrt();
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

/// Solves `L·Lᵀ·x = b` in place, L the row-major lower factor of [`Subproblem::factor_pattern`].
fn solve_factored(l: &[f64], b: &mut [f64]) {
    let s = b.len();
    for i in 0..s {
        let row = &l[i * s..i * s + i];
        let mut v = b[i];
        for (m, &lm) in row.iter().enumerate() {
            v -= lm * b[m];
        }
        b[i] = v / l[i * s + i];
    }
    for i in (0..s).rev() {
        let mut v = b[i];
        for m in i + 1..s {
            v -= l[m * s + i] * b[m];
        }
        b[i] = v / l[i * s + i];
    }
}

#[cfg(test)]
mod tests {
    use super::solve_factored;

    #[test]
    fn factored_solve_inverts_a_known_factor() {
        // L = [[2, 0], [1, 3]]: L·Lᵀ = [[4, 2], [2, 10]], and [[4, 2], [2, 10]]·[1, −1] = [2, −8].
        let l = [2.0, 0.0, 1.0, 3.0];
        let mut b = [2.0, -8.0];
        solve_factored(&l, &mut b);
        assert!(
            (b[0] - 1.0).abs() < 1e-15 && (b[1] + 1.0).abs() < 1e-15,
            "{b:?}"
        );
    }
}
