//! Ordinary least squares and ridge regression on all terms.
//!
//! One type, [`Ols`], covers both: ridge is OLS with a Tikhonov parameter α > 0,
//! `(ΨᵀΨ + αI)φ = Ψᵀy` (α on every term, the constant included; with `normalize` on, α acts on
//! the unit-norm columns, as PySINDy). The solver reports its name as `"ols"` for α = 0 and
//! `"ridge"` otherwise. Both go through the shared kernel
//! `LeastSquares` on the full support, so OLS is bit-identical to
//! STLSQ with λ = 0.

use ndarray::Array2;
use serde_json::json;
use sins_core::{LinearProblem, Result, Solution, Solver};

use crate::linalg::{LeastSquares, check_ridge_alpha};
use crate::normalize::ScaledProblem;

/// Unchecked OLS/ridge parameters: [`OlsParams::new`] (plain OLS) or [`OlsParams::ridge`],
/// adjusted with the builder methods, then [`OlsParams::check`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OlsParams {
    alpha: f64,
    normalize: bool,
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
    pub fn normalize(mut self, normalize: bool) -> Self {
        self.normalize = normalize;
        self
    }

    /// Validates the parameters.
    ///
    /// # Errors
    /// [`sins_core::CoreError::InvalidParameter`] naming `--alpha` when α is negative or not
    /// finite.
    pub fn check(self) -> Result<Ols> {
        check_ridge_alpha("--alpha", self.alpha)?;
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

    /// Whether columns are normalised before solving.
    pub fn normalize(&self) -> bool {
        self.params.normalize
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
            "normalize": self.params.normalize,
        })
    }

    fn solve(&self, problem: &LinearProblem<'_>) -> Result<Solution> {
        let system = ScaledProblem::new(problem, self.params.normalize);
        let (n, k) = (system.n_terms(), system.n_targets());
        let all: Vec<usize> = (0..n).collect();
        let mut coefficients = Array2::<f64>::zeros((n, k));
        let mut diagnostics = Vec::new();
        let mut kernel = LeastSquares::new(&system);
        for t in 0..k {
            let fit = kernel.solve(t, &all, self.params.alpha)?;
            for (j, c) in fit.coef.into_iter().enumerate() {
                coefficients[(j, t)] = c;
            }
            diagnostics.extend(fit.diagnostic);
        }
        system.to_user_units(&mut coefficients);
        Ok(Solution {
            coefficients,
            support: Array2::from_elem((n, k), true),
            iterations: vec![1; k],
            converged: vec![true; k],
            diagnostics,
        })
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
                Err(CoreError::InvalidParameter {
                    name: "--alpha",
                    ..
                })
            ));
        }
    }
}
