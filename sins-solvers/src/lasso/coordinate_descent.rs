//! Cyclic coordinate descent on the reduced Gram form, with covariance updates and an exact
//! active-set polish.
//!
//! The gradient `g = c − Qθ` is kept up to date (one column of Q per changed coordinate), so a
//! sweep costs O(p²) whatever the number of data rows. The stopping rule is the largest
//! violation of the KKT conditions, which — unlike the largest coefficient change — cannot stop
//! early on a slowly converging, ill-conditioned problem.

use super::{Outcome, Subproblem};

/// Coordinate-descent stopping rule.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CdControl {
    /// Largest allowed KKT violation, in the target's units.
    pub(crate) tol: f64,
    /// Sweep limit.
    pub(crate) max_sweeps: usize,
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
    /// g = c − Qθ.
    pub(super) fn gradient(&self, theta: &[f64]) -> Vec<f64> {
        let p = theta.len();
        let mut g = self.c.to_vec();
        for (j, &th) in theta.iter().enumerate() {
            if th != 0.0 {
                let col = self.q.col_as_slice(j);
                for i in 0..p {
                    g[i] -= col[i] * th;
                }
            }
        }
        g
    }

    /// The largest violation of the KKT conditions at θ with gradient `g`:
    /// `g_j − μ_jθ_j = λ_j·sign(θ_j)` for θ_j ≠ 0, `|g_j| ≤ λ_j` for θ_j = 0.
    pub(crate) fn kkt_violation(&self, theta: &[f64], g: &[f64]) -> f64 {
        let mut worst = 0.0_f64;
        for j in 0..theta.len() {
            let v = if theta[j] == 0.0 {
                (g[j].abs() - self.lambda[j]).max(0.0)
            } else {
                (g[j] - self.mu[j] * theta[j] - self.lambda[j] * theta[j].signum()).abs()
            };
            worst = worst.max(v);
        }
        worst
    }

    /// Replaces a point that meets the KKT tolerance by the exact solution of its sign pattern
    /// when the polish verifies it (it keeps `theta` otherwise): the tolerance bounds the
    /// gradient, not the coefficients, which could still be ~tol/λ_min(Q) off.
    fn finish(&self, theta: &mut [f64]) {
        // Failure leaves θ as it was, which already meets the tolerance.
        let _ = self.polish(theta);
    }

    /// Coordinate descent from the warm start `theta` (updated in place); a point that meets the
    /// tolerance ends on its pattern's exact solution (the active-set polish).
    pub(crate) fn coordinate_descent(&self, theta: &mut [f64]) -> Outcome {
        let p = theta.len();
        let mut g = self.gradient(theta);
        if self.kkt_violation(theta, &g) <= self.control.tol {
            self.finish(theta);
            return Outcome {
                iterations: 0,
                converged: true,
                status: None,
            };
        }
        // The polish is tried once the sign pattern has held for `wait` sweeps; each failure
        // doubles the wait, so a hopeless pattern costs O(log sweeps) factorisations.
        let mut wait = 1;
        let mut stable = 0;
        for sweep in 1..=self.control.max_sweeps {
            let mut pattern_changed = false;
            for j in 0..p {
                let old = theta[j];
                let qjj = self.q[(j, j)];
                let new = soft(g[j] + qjj * old, self.lambda[j]) / (qjj + self.mu[j]);
                if new != old {
                    if (new == 0.0) != (old == 0.0) || new.signum() != old.signum() {
                        pattern_changed = true;
                    }
                    let d = new - old;
                    let col = self.q.col_as_slice(j);
                    for i in 0..p {
                        g[i] -= col[i] * d;
                    }
                    theta[j] = new;
                }
            }
            if self.kkt_violation(theta, &g) <= self.control.tol {
                self.finish(theta);
                return Outcome {
                    iterations: sweep,
                    converged: true,
                    status: None,
                };
            }
            stable = if pattern_changed { 0 } else { stable + 1 };
            if stable >= wait {
                if self.polish(theta).is_some() {
                    return Outcome {
                        iterations: sweep,
                        converged: true,
                        status: None,
                    };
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
