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
//! 2. the pattern's linear system is solved (a Cholesky factor), and a discrete line search
//!    from θ towards that solution takes whichever of the solution and the points where an
//!    active coefficient crosses zero has the least objective, so the objective never increases
//!    and coefficients leave the pattern exactly. Only a step that lands on the solution with
//!    the pattern's own signs — the only kind that can end the search — gets a step of
//!    iterative refinement.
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
//! that plain loops beat faer's setup; the products with the pattern's columns of Q run down
//! whole contiguous columns (they vectorise, a gather of the pattern's rows does not); and the
//! line search prices every candidate step in one sweep over the sorted zero crossings, from
//! the objective's exact quadratic along the search direction and its piecewise-linear L1 part.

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
            product: w,
            crossings: breakpoints,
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
            // The pattern's solution z, and the direction d = z − x towards it.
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
            if !z[..s].iter().all(|v| v.is_finite()) {
                return None;
            }
            let mut slope = 0.0;
            for (a, &j) in support.iter().enumerate() {
                d[a] = z[a] - x[j];
                slope += d[a] * (self.mu[j] * x[j] - g[j]);
            }
            let curvature = self.pattern_curvature(support, &d[..s], w);
            let (fb, t, zeroed) = self.line_search(
                support,
                x,
                &z[..s],
                &d[..s],
                (slope, curvature),
                breakpoints,
            );
            // Rounding can make a step at the optimum look a hair worse; a real increase means
            // the search has stalled.
            if fb.is_nan() || fb > 1e-12 * f.abs().max(1e-300) {
                return None;
            }
            // Landing on z with the pattern's own signs solves the pattern: the next test of its
            // KKT conditions can fail only by rounding. Only such a z can be the result, so only
            // it gets the step of iterative refinement the strict KKT test needs on an
            // ill-conditioned Gram matrix; a step to a zero crossing only needs the direction.
            full_step = t == 1.0
                && zeroed.is_none()
                && support
                    .iter()
                    .zip(&z[..s])
                    .all(|(&j, &za)| za * sigma[j] > 0.0);
            if full_step {
                self.pattern_residual(support, &rhs[..s], &z[..s], w, &mut d[..s]);
                factor.solve_in_place(&mut d[..s]);
                for (a, &j) in support.iter().enumerate() {
                    x[j] = z[a] + d[a];
                }
                full_step = support.iter().all(|&j| x[j] * sigma[j] > 0.0);
            } else {
                for (a, &j) in support.iter().enumerate() {
                    x[j] = if zeroed == Some(a) {
                        0.0
                    } else if t == 1.0 {
                        z[a]
                    } else {
                        x[j] + t * d[a]
                    };
                }
            }
        }
        None
    }

    /// The discrete line search from x along d = z − x (`support` in the factor's order, x
    /// zero off it): of t = 1 and the zero crossings of x + t·d in (0, 1], the step with the
    /// least objective, as (objective change, t, the coordinate that crosses zero there).
    ///
    /// The smooth part changes by `t·slope + ½t²·curvature` (exactly: it is quadratic). The L1
    /// part is piecewise linear in t with a kink at each crossing, so it is priced at every
    /// candidate in one sweep over the crossings sorted by t — O(s log s) rather than a sum
    /// over the pattern per candidate, which cost O(s²) at the first steps from a warm start
    /// with many wrong signs.
    fn line_search(
        &self,
        support: &[usize],
        x: &[f64],
        z: &[f64],
        d: &[f64],
        (slope, curvature): (f64, f64),
        crossings: &mut Vec<(f64, usize)>,
    ) -> (f64, f64, Option<usize>) {
        crossings.clear();
        // The L1 part's slope at t = 0⁺: a coordinate moves away from zero (|d_a|) or along
        // its sign.
        let mut l1_slope = 0.0;
        for (a, &j) in support.iter().enumerate() {
            let (xj, za) = (x[j], z[a]);
            if xj == 0.0 {
                l1_slope += self.lambda[j] * d[a].abs();
            } else {
                l1_slope += self.lambda[j] * xj.signum() * d[a];
                if za == 0.0 || za.signum() != xj.signum() {
                    crossings.push((xj / (xj - za), a));
                }
            }
        }
        crossings.sort_unstable_by(|u, v| u.0.total_cmp(&v.0));
        let smooth = |t: f64| t * slope + 0.5 * t * t * curvature;
        let (mut l1, mut at) = (0.0, 0.0);
        let mut best = (f64::INFINITY, 1.0, None);
        for &(t, a) in crossings.iter() {
            l1 += l1_slope * (t - at);
            at = t;
            let v = smooth(t) + l1;
            if v < best.0 {
                best = (v, t, Some(a));
            }
            // Past its crossing the coordinate moves away from zero again.
            l1_slope += 2.0 * self.lambda[support[a]] * d[a].abs();
        }
        let full = smooth(1.0) + l1 + l1_slope * (1.0 - at);
        if full <= best.0 {
            (full, 1.0, None)
        } else {
            best
        }
    }

    /// Brings `factor` to the Cholesky factor of `Q_SS + diag μ_S` for the pattern S of σ (in
    /// the factor's order): the members off the pattern leave, then the pattern's other
    /// coordinates join in index order — or, from an empty factor to the whole set, a copy of
    /// the shared [`whole_factor`](Self::whole_factor), which is that same factorisation. `false`
    /// when the system is not positive definite.
    fn factor_pattern(&self, sigma: &[f64], factor: &mut IncrementalCholesky) -> bool {
        if factor.members().is_empty() && sigma.iter().all(|&s| s != 0.0) {
            return match self.whole_factor() {
                Some(whole) => {
                    factor.copy_from(whole);
                    true
                }
                None => false,
            };
        }
        // From the back, so the positions still to visit stay put.
        for r in (0..factor.members().len()).rev() {
            if sigma[factor.members()[r]] == 0.0 {
                factor.remove(r);
            }
        }
        for (j, &sj) in sigma.iter().enumerate() {
            if sj != 0.0 && !factor.contains(j) && !self.push_coordinate(factor, j) {
                return false;
            }
        }
        true
    }

    /// Adds coordinate j to `factor` (column j of `Q + diag μ`); `false` when that leaves the
    /// system not positive definite.
    fn push_coordinate(&self, factor: &mut IncrementalCholesky, j: usize) -> bool {
        let col = self.q.col_as_slice(j);
        factor.push(j, |i| if i == j { col[i] + self.mu[j] } else { col[i] })
    }

    /// The Cholesky factor of the whole free system `Q + diag μ` (coordinates in index order),
    /// `None` when it is not positive definite. Q and μ do not depend on the target, so the
    /// targets of one α share it: it is factored once, by the first target that asks.
    fn whole_factor(&self) -> Option<&IncrementalCholesky> {
        self.whole
            .get_or_init(|| {
                let p = self.c.len();
                let mut factor = IncrementalCholesky::new(p);
                (0..p)
                    .all(|j| self.push_coordinate(&mut factor, j))
                    .then_some(factor)
            })
            .as_ref()
    }

    /// Runs the polish from the minimiser of the smooth part, `(Q + diag μ)⁻¹c` (least squares,
    /// ridge for the elastic net), when its objective is below that of `theta` (gradient `g`);
    /// on success `theta` holds the optimum and the result is `true`, otherwise `theta` is
    /// unchanged.
    ///
    /// At a small α the solution is dense and close to that minimiser: the search from it
    /// follows the solution path from α = 0 and crosses only that path's events, while coordinate
    /// descent's point after a few sweeps has about every sign of a correlated library wrong
    /// (on `sins fit --solver lasso --alpha 0.00169 --normalize rms`, 41 polish steps for the
    /// 6 targets against 61, and no sweeps). A sparse warm start (a large α, or the previous
    /// point of a path) has the lower objective and keeps coordinate descent.
    pub(super) fn polish_from_smooth_minimiser(
        &self,
        theta: &mut [f64],
        g: &[f64],
        ws: &mut Workspace,
    ) -> bool {
        let Some(whole) = self.whole_factor() else {
            return false;
        };
        let mut start = std::mem::take(&mut ws.start);
        start.copy_from_slice(self.c);
        whole.solve_in_place(&mut start);
        let better = start.iter().all(|v| v.is_finite()) && {
            self.gradient_into(&start, &mut ws.gx);
            self.objective_at(&start, &ws.gx) < self.objective_at(theta, g)
        };
        let solved = better && self.polish(&mut start, ws).is_some();
        if solved {
            theta.copy_from_slice(&start);
        }
        ws.start = start;
        solved
    }

    /// `w ← Q_{·S}·v` (every row of Q, v in the factor's order): a sum of the pattern's columns,
    /// contiguous and independent row by row, so it vectorises — the pattern's rows gathered
    /// entry by entry ran at one dependent multiply-add per entry, and this product is needed
    /// twice per step.
    fn pattern_product(&self, support: &[usize], v: &[f64], w: &mut [f64]) {
        w.fill(0.0);
        for (&j, &vj) in support.iter().zip(v) {
            for (wi, &qi) in w.iter_mut().zip(self.q.col_as_slice(j)) {
                *wi += qi * vj;
            }
        }
    }

    /// `rhs − (Q_SS + diag μ_S)·z` into `out`, `w` the scratch for `Q_{·S}·z`.
    fn pattern_residual(
        &self,
        support: &[usize],
        rhs: &[f64],
        z: &[f64],
        w: &mut [f64],
        out: &mut [f64],
    ) {
        self.pattern_product(support, z, w);
        for (a, &i) in support.iter().enumerate() {
            out[a] = rhs[a] - self.mu[i] * z[a] - w[i];
        }
    }

    /// `dᵀ(Q_SS + diag μ_S)d`, `w` the scratch for `Q_{·S}·d`.
    fn pattern_curvature(&self, support: &[usize], d: &[f64], w: &mut [f64]) -> f64 {
        self.pattern_product(support, d, w);
        support
            .iter()
            .zip(d)
            .map(|(&i, &da)| da * (w[i] + self.mu[i] * da))
            .sum()
    }
}
