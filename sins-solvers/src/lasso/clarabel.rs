//! The LASSO / elastic net of one target as a quadratic program for Clarabel.
//!
//! Variables `z = [θ; t]` (p + p), cost `½θᵀ(Q + diag μ)θ − cᵀθ + Σ λ_j t_j`, constraints
//! `θ − t ≤ 0` and `−θ − t ≤ 0` as one nonnegative cone of size 2p (Clarabel's form is
//! `Az + s = b`, `s ≥ 0`). Only the upper triangle of P is passed, as Clarabel requires.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

use super::workspace::Workspace;
use super::{ClarabelOptions, Outcome, Subproblem, WarmStart};

impl Subproblem<'_> {
    /// Solves with Clarabel, snaps interior-point zeros and finishes with the exact active-set
    /// search (coordinate descent should that stall); falls back to coordinate descent (from the
    /// warm start) when Clarabel does not return a solution.
    pub(crate) fn clarabel(
        &self,
        theta: &mut [f64],
        options: &ClarabelOptions,
        zero_tol: f64,
        ws: &mut Workspace,
    ) -> Outcome {
        let p = theta.len();
        if p == 0 || self.lambda.iter().all(|&l| l == 0.0) {
            // No L1 term: a smooth problem the exact polish solves in one factorisation.
            return self.coordinate_descent(theta, WarmStart::Unknown, ws);
        }
        let settings = DefaultSettings {
            verbose: false,
            max_iter: options.max_iter,
            tol_gap_abs: options.eps_abs,
            tol_gap_rel: options.eps_rel,
            tol_feas: options.eps_rel,
            // The active-set finish below solves the final pattern exactly, so the interior
            // point only has to find the pattern (or a point close to it): its iterative
            // refinement of every KKT solve cost ~20 % of the time and changed no result.
            iterative_refinement_enable: false,
            ..DefaultSettings::default()
        };
        let (pm, q, a, b) = self.qp();
        let cones = [NonnegativeConeT(2 * p)];
        let mut solver = match DefaultSolver::new(&pm, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => {
                return self.fallback(theta, 0, format!("Clarabel setup failed ({e})"), ws);
            }
        };
        solver.solve();
        let sol = &solver.solution;
        let status = sol.status;
        let usable = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
            && sol.x[..p].iter().all(|v| v.is_finite());
        if !usable {
            return self.fallback(theta, sol.iterations as usize, format!("{status:?}"), ws);
        }
        let snap = zero_tol * self.y_scale;
        for (th, &x) in theta.iter_mut().zip(&sol.x[..p]) {
            *th = if x.abs() <= snap { 0.0 } else { x };
        }
        let mut iterations = sol.iterations as usize;
        let mut converged = true;
        // The interior point stops at its gap tolerance, which can leave would-be zeros above
        // the snap tolerance or a sign pattern off by a term; the active-set search repairs the
        // pattern from Clarabel's point (usually in one or two solves) and ends on its exact
        // solution. Coordinate descent, warm-started there, is the safety net should it stall.
        if self.polish(theta, ws).is_none() {
            let refine = self.coordinate_descent(theta, WarmStart::Unknown, ws);
            iterations += refine.iterations;
            converged = refine.converged;
        }
        Outcome {
            iterations,
            converged,
            status: (status != SolverStatus::Solved).then(|| format!("{status:?}")),
        }
    }

    /// Coordinate descent in place of a failed interior-point solve (after `spent` interior-point
    /// iterations, counted in), reported as a status; whether it converged is the outcome's.
    fn fallback(
        &self,
        theta: &mut [f64],
        spent: usize,
        why: String,
        ws: &mut Workspace,
    ) -> Outcome {
        // Clarabel's point is no solution at a known α: nothing to screen from.
        let mut out = self.coordinate_descent(theta, WarmStart::Unknown, ws);
        out.iterations += spent;
        out.status = Some(format!("{why}; continued by coordinate descent"));
        out
    }

    /// P (upper triangle), q, A, b of the quadratic program.
    fn qp(&self) -> (CscMatrix<f64>, Vec<f64>, CscMatrix<f64>, Vec<f64>) {
        let p = self.c.len();
        let nz = 2 * p;
        // P: columns 0..p hold the upper triangle of Q + diag μ; the t columns are empty.
        let mut colptr = Vec::with_capacity(nz + 1);
        let mut rowval = Vec::with_capacity(p * (p + 1) / 2);
        let mut nzval = Vec::with_capacity(p * (p + 1) / 2);
        colptr.push(0);
        for j in 0..p {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(self.q[(i, j)] + if i == j { self.mu[j] } else { 0.0 });
            }
            colptr.push(rowval.len());
        }
        for _ in 0..p {
            colptr.push(rowval.len());
        }
        let pm = CscMatrix::new(nz, nz, colptr, rowval, nzval);
        let mut q: Vec<f64> = self.c.iter().map(|c| -c).collect();
        q.extend_from_slice(self.lambda);
        // A: rows 2j (θ_j − t_j ≤ 0) and 2j+1 (−θ_j − t_j ≤ 0).
        let mut colptr = Vec::with_capacity(nz + 1);
        let mut rowval = Vec::with_capacity(4 * p);
        let mut nzval = Vec::with_capacity(4 * p);
        colptr.push(0);
        for j in 0..p {
            rowval.extend([2 * j, 2 * j + 1]);
            nzval.extend([1.0, -1.0]);
            colptr.push(rowval.len());
        }
        for j in 0..p {
            rowval.extend([2 * j, 2 * j + 1]);
            nzval.extend([-1.0, -1.0]);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * p, nz, colptr, rowval, nzval);
        (pm, q, a, vec![0.0; 2 * p])
    }
}
