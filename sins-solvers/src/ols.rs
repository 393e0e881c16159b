//! Ordinary least squares and ridge regression on all terms.
//!
//! One type, [`Ols`], covers both: ridge is OLS with a Tikhonov parameter α > 0,
//! `(ΨᵀΨ + αI)φ = Ψᵀy` (α on every term, the constant included; with a normalisation, α acts on
//! the scaled columns, as PySINDy). Ridge without normalisation on columns whose norms differ
//! by more than [`sins_core::SCALE_RATIO_LIMIT`] reports
//! [`Diagnostic::ScaleDependentPenalty`](sins_core::Diagnostic::ScaleDependentPenalty). The solver reports its name as `"ols"` for α = 0 and
//! `"ridge"` otherwise. Both go through the shared kernel
//! `LeastSquares` on the full support, so OLS is bit-identical to
//! STLSQ with λ = 0.

use serde_json::json;
use sins_core::{LinearProblem, Result, Solution, Solver, TargetSolution, check_target};

use crate::linalg::{LeastSquares, check_ridge_alpha};
use crate::normalize::{Normalization, ScaledProblem, scale_warning};

/// Unchecked OLS/ridge parameters: [`OlsParams::new`] (plain OLS) or [`OlsParams::ridge`],
/// adjusted with the builder methods, then [`OlsParams::check`].
#[derive(Debug, Clone, PartialEq, Default)]
#[must_use]
pub struct OlsParams {
    alpha: f64,
    normalization: Normalization,
}

impl OlsParams {
    /// Plain least squares (α = 0), no normalisation.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ridge regression with parameter α.
    pub fn ridge(alpha: f64) -> Self {
        Self::new().alpha(alpha)
    }

    /// Sets the ridge parameter α ≥ 0 (0 = plain OLS).
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// Normalise the library columns to unit norm before solving (default off). Without ridge
    /// this changes only rounding; with ridge it makes the penalty scale-free.
    pub fn normalize(self, normalize: bool) -> Self {
        self.normalization(normalize.into())
    }

    /// How the library columns are scaled before solving (default none).
    pub fn normalization(mut self, normalization: Normalization) -> Self {
        self.normalization = normalization;
        self
    }

    /// Validates the parameters.
    ///
    /// # Errors
    /// [`sins_core::CoreError::InvalidParameter`] naming `alpha` when α is negative or not
    /// finite.
    pub fn check(self) -> Result<Ols> {
        check_ridge_alpha("alpha", self.alpha)?;
        Ok(Ols { params: self })
    }
}

/// Least squares on every term (OLS, or ridge when α > 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ols {
    params: OlsParams,
}

impl Ols {
    /// Plain OLS (infallible: it has no parameter to get wrong).
    pub fn new() -> Self {
        Self::default()
    }

    /// Ridge regression with parameter α.
    ///
    /// # Errors
    /// As [`OlsParams::check`].
    pub fn ridge(alpha: f64) -> Result<Self> {
        OlsParams::ridge(alpha).check()
    }

    /// The ridge parameter α (0 for OLS).
    pub fn alpha(&self) -> f64 {
        self.params.alpha
    }

    /// Whether columns are normalised (either way) before solving.
    pub fn normalize(&self) -> bool {
        self.params.normalization.is_some()
    }

    /// How columns are scaled before solving.
    pub fn normalization(&self) -> Normalization {
        self.params.normalization
    }

    /// One target, with a kernel shared by the targets of one problem.
    fn fit_target(
        &self,
        kernel: &mut LeastSquares<'_, '_, '_>,
        target: usize,
    ) -> Result<TargetSolution> {
        let system = kernel.system();
        let n = system.n_terms();
        let all: Vec<usize> = (0..n).collect();
        let fit = kernel.solve(target, &all, self.params.alpha)?;
        let mut coefficients = fit.coef;
        system.column_to_user_units(&all, &mut coefficients);
        let mut diagnostics: Vec<_> = fit.diagnostic.into_iter().collect();
        if self.params.alpha > 0.0 {
            diagnostics.extend(scale_warning(
                system.problem(),
                self.params.normalization,
                &vec![true; n],
                self.name(),
                target,
            ));
        }
        Ok(TargetSolution {
            coefficients,
            support: vec![true; n],
            iterations: 1,
            converged: true,
            diagnostics,
        })
    }
}

impl Solver for Ols {
    fn name(&self) -> &'static str {
        if self.params.alpha > 0.0 {
            "ridge"
        } else {
            "ols"
        }
    }

    fn config(&self) -> serde_json::Value {
        json!({
            "solver": self.name(),
            "ridge_alpha": self.params.alpha,
            "normalize": self.params.normalization,
        })
    }

    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let system = ScaledProblem::new(problem, self.params.normalization);
        let mut kernel = LeastSquares::new(&system);
        let targets = (0..system.n_targets())
            .map(|t| self.fit_target(&mut kernel, t))
            .collect::<Result<Vec<_>>>()?;
        Solution::from_targets(system.n_terms(), targets)
    }

    fn solve_target(&self, problem: &LinearProblem<'_>, target: usize) -> Result<TargetSolution> {
        check_target(problem, target)?;
        let system = ScaledProblem::new(problem, self.params.normalization);
        self.fit_target(&mut LeastSquares::new(&system), target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;
    use sins_core::{CoreError, NormalEquations};

    fn problem() -> LinearProblem<'static> {
        let psi = array![[1.0, 0.0], [1.0, 1.0], [1.0, 2.0], [1.0, 3.0]];
        let y = array![[1.0, 0.0], [3.0, 1.0], [5.0, 0.0], [7.0, 1.0]];
        let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        LinearProblem::from_normal(ne, vec![true, false]).unwrap()
    }

    #[test]
    fn ols_fits_a_line() {
        let sol = Ols::new().solve(&problem()).unwrap();
        // y0 = 1 + 2x exactly; y1: mean 0.5, slope 0.2 (Σ(x−1.5)(y−0.5) = 1, Σ(x−1.5)² = 5).
        let expect = array![[1.0, 0.2], [2.0, 0.2]];
        assert!(
            sol.coefficients
                .iter()
                .zip(&expect)
                .all(|(a, b)| (a - b).abs() < 1e-13),
            "{}",
            sol.coefficients
        );
        assert_eq!(sol.iterations, [1, 1]);
        assert!(sol.support.iter().all(|&s| s) && sol.diagnostics.is_empty());
        let normalised = OlsParams::new()
            .normalize(true)
            .check()
            .unwrap()
            .solve(&problem())
            .unwrap();
        assert!(
            normalised
                .coefficients
                .iter()
                .zip(&expect)
                .all(|(a, b)| (a - b).abs() < 1e-13)
        );
    }

    #[test]
    fn ridge_shrinks_and_is_named() {
        let p = problem();
        let ridge = Ols::ridge(1.0).unwrap();
        assert_eq!(ridge.name(), "ridge");
        assert_eq!(Ols::new().name(), "ols");
        let sol = ridge.solve(&p).unwrap();
        // (G + I)φ = b for target 0: G = [[4, 6], [6, 14]], b = [16, 34].
        let (a11, a12, a22, b1, b2) = (5.0, 6.0, 15.0, 16.0, 34.0);
        let det: f64 = a11 * a22 - a12 * a12;
        let expect = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        assert!((sol.coefficients[(0, 0)] - expect[0]).abs() < 1e-13);
        assert!((sol.coefficients[(1, 0)] - expect[1]).abs() < 1e-13);
        assert_eq!(
            ridge.config(),
            json!({"solver": "ridge", "ridge_alpha": 1.0, "normalize": false})
        );
    }

    #[test]
    fn bad_alpha_names_the_option() {
        for a in [-1.0, f64::NAN] {
            assert!(matches!(
                Ols::ridge(a),
                Err(CoreError::InvalidParameter { name: "alpha", .. })
            ));
        }
    }
}
