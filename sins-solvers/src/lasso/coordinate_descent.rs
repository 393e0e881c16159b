//! Cyclic coordinate descent on the reduced Gram form, with covariance updates, strong-rule
//! screening and an exact active-set polish.
//!
//! The gradient `g = c − Qθ` is kept up to date for every coordinate (one column of Q per
//! changed coordinate), so a sweep costs O(p·|W|) whatever the number of data rows, and the
//! KKT conditions can be checked anywhere in O(p). The stopping rule is the largest violation
//! of those conditions, which — unlike the largest coefficient change — cannot stop early on a
//! slowly converging, ill-conditioned problem.
//!
//! Sweeps run over a *working set* W (Tibshirani et al., "Strong rules for discarding
//! predictors in lasso-type problems", JRSS B 2012): when the warm start is the solution at
//! α' ≥ α (the previous point of a path, or θ = 0, which solves every α ≥ α_max), the
//! sequential strong rule leaves out each zero coordinate with `|g_j| < (2α − α')·λ_j/α`.
//! The rule is a heuristic, so it is checked: once W meets the KKT conditions, every screened
//! coordinate is tested, the violators join W and descent resumes. The result therefore
//! satisfies the full problem's KKT conditions whatever the rule discarded.
//!
//! Before the first sweep from such a start, the exact polish is tried from the smooth part's
//! minimiser when that point's objective is lower (a dense solution at a small α, see
//! `Subproblem::polish_from_smooth_minimiser`); a solve it finishes reports 0 sweeps.

use super::workspace::Workspace;
use super::{Outcome, Subproblem};

/// Coordinate-descent stopping rule.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CdControl {
    /// Largest allowed KKT violation, in the target's units.
    pub(crate) tol: f64,
    /// Sweep limit.
    pub(crate) max_sweeps: usize,
}

/// What is known about a warm start, which decides whether the strong rule may screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum WarmStart {
    /// The warm start is the solution at α' = `ratio`·α (ratio ≥ 1): the sequential strong rule
    /// screens.
    SolutionAt {
        /// α'/α.
        ratio: f64,
    },
    /// Nothing is known (an interior point's approximation, an unconverged point): every
    /// coordinate is swept.
    Unknown,
}

/// Soft thresholding S(z, λ) = sign(z)·max(|z| − λ, 0).
fn soft(z: f64, lambda: f64) -> f64 {
    if z > lambda {
        z - lambda
    } else if z < -lambda {
        z + lambda
    } else {
        0.0
    }
}

impl Subproblem<'_> {
    /// g ← c − Qθ.
    pub(super) fn gradient_into(&self, theta: &[f64], g: &mut [f64]) {
        g.copy_from_slice(self.c);
        for (j, &th) in theta.iter().enumerate() {
            if th != 0.0 {
                let col = self.q.col_as_slice(j);
                for (gi, &qi) in g.iter_mut().zip(col) {
                    *gi -= qi * th;
                }
            }
        }
    }

    /// The violation of coordinate j's KKT condition at θ_j with gradient g_j:
    /// `g_j − μ_jθ_j = λ_j·sign(θ_j)` for θ_j ≠ 0, `|g_j| ≤ λ_j` for θ_j = 0.
    fn violation(&self, j: usize, theta_j: f64, g_j: f64) -> f64 {
        if theta_j == 0.0 {
            (g_j.abs() - self.lambda[j]).max(0.0)
        } else {
            (g_j - self.mu[j] * theta_j - self.lambda[j] * theta_j.signum()).abs()
        }
    }

    /// The largest violation of the KKT conditions at θ with gradient `g`.
    pub(crate) fn kkt_violation(&self, theta: &[f64], g: &[f64]) -> f64 {
        (0..theta.len())
            .map(|j| self.violation(j, theta[j], g[j]))
            .fold(0.0, f64::max)
    }

    /// α_max/α for this target: θ = 0 is the solution for every α down to `ratio`·α.
    pub(crate) fn zero_solution_ratio(&self) -> f64 {
        self.c
            .iter()
            .zip(self.lambda)
            .filter(|(_, l)| **l > 0.0)
            .map(|(c, l)| c.abs() / l)
            .fold(0.0, f64::max)
    }

    /// Fills the working set: the nonzero coordinates, and the zero ones the strong rule keeps
    /// (all of them without a known solution to screen from).
    fn screen(&self, theta: &[f64], warm: WarmStart, ws: &mut Workspace) {
        ws.working.clear();
        for (j, &theta_j) in theta.iter().enumerate() {
            let keep = theta_j != 0.0
                || self.lambda[j] == 0.0
                || match warm {
                    WarmStart::SolutionAt { ratio } => {
                        ws.g[j].abs() >= (2.0 - ratio) * self.lambda[j]
                    }
                    WarmStart::Unknown => true,
                };
            ws.in_working[j] = keep;
            if keep {
                ws.working.push(j);
            }
        }
    }

    /// Adds the screened-out coordinates that violate their KKT condition to the working set;
    /// `false` when there are none.
    fn admit_violators(&self, theta: &[f64], ws: &mut Workspace) -> bool {
        let before = ws.working.len();
        for (j, &theta_j) in theta.iter().enumerate() {
            if !ws.in_working[j] && self.violation(j, theta_j, ws.g[j]) > self.control.tol {
                ws.in_working[j] = true;
                ws.working.push(j);
            }
        }
        ws.working.len() > before
    }

    /// One cyclic sweep over the working set; whether any sign changed (a coordinate entering,
    /// leaving or flipping).
    fn sweep(&self, theta: &mut [f64], ws: &mut Workspace) -> bool {
        let mut pattern_changed = false;
        let Workspace { g, working, .. } = ws;
        for &j in working.iter() {
            let old = theta[j];
            let qjj = self.q[(j, j)];
            let new = soft(g[j] + qjj * old, self.lambda[j]) / (qjj + self.mu[j]);
            if new != old {
                if (new == 0.0) != (old == 0.0) || new.signum() != old.signum() {
                    pattern_changed = true;
                }
                let d = new - old;
                let col = self.q.col_as_slice(j);
                for (gi, &qi) in g.iter_mut().zip(col) {
                    *gi -= qi * d;
                }
                theta[j] = new;
            }
        }
        pattern_changed
    }

    /// Replaces a point that meets the KKT tolerance by the exact solution of its sign pattern
    /// when the polish verifies it (it keeps `theta` otherwise): the tolerance bounds the
    /// gradient, not the coefficients, which could still be ~tol/λ_min(Q) off.
    fn finish(&self, theta: &mut [f64], ws: &mut Workspace) {
        // Failure leaves θ as it was, which already meets the tolerance.
        let _ = self.polish(theta, ws);
    }

    /// Coordinate descent from the warm start `theta` (updated in place), screening by what is
    /// known of it; a point that meets the tolerance ends on its pattern's exact solution (the
    /// active-set polish).
    pub(crate) fn coordinate_descent(
        &self,
        theta: &mut [f64],
        warm: WarmStart,
        ws: &mut Workspace,
    ) -> Outcome {
        let converged = |iterations| Outcome {
            iterations,
            converged: true,
            status: None,
        };
        self.gradient_into(theta, &mut ws.g);
        if self.kkt_violation(theta, &ws.g) <= self.control.tol {
            self.finish(theta, ws);
            return converged(0);
        }
        // A start that solves some α' ≥ α (θ = 0, a path's previous point) may be further from
        // the solution than the smooth part's minimiser; an unknown one (an interior point's
        // approximation, which Clarabel polishes itself) is kept.
        if matches!(warm, WarmStart::SolutionAt { .. }) {
            let g = std::mem::take(&mut ws.g);
            let shortcut = self.polish_from_smooth_minimiser(theta, &g, ws);
            ws.g = g;
            if shortcut {
                return converged(0);
            }
        }
        self.screen(theta, warm, ws);
        // The polish is tried once the sign pattern has held for `wait` sweeps; each failure
        // doubles the wait, so a hopeless pattern costs O(log sweeps) factorisations.
        let mut wait = 1;
        let mut stable = 0;
        for sweep in 1..=self.control.max_sweeps {
            let mut pattern_changed = self.sweep(theta, ws);
            let working_violation = ws
                .working
                .iter()
                .map(|&j| self.violation(j, theta[j], ws.g[j]))
                .fold(0.0, f64::max);
            if working_violation <= self.control.tol {
                if !self.admit_violators(theta, ws) {
                    self.finish(theta, ws);
                    return converged(sweep);
                }
                pattern_changed = true;
            }
            stable = if pattern_changed { 0 } else { stable + 1 };
            if stable >= wait {
                if self.polish(theta, ws).is_some() {
                    return converged(sweep);
                }
                wait *= 2;
                stable = 0;
            }
        }
        Outcome {
            iterations: self.control.max_sweeps,
            converged: false,
            status: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::soft;

    #[test]
    fn soft_threshold() {
        assert_eq!(soft(3.0, 1.0), 2.0);
        assert_eq!(soft(-3.0, 1.0), -2.0);
        assert_eq!(soft(0.5, 1.0), 0.0);
        assert_eq!(soft(-1.0, 1.0), 0.0);
    }
}
