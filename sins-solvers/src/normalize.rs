//! Column normalisation: the one preprocessing step every solver shares.
//!
//! As PySINDy's `normalize_columns`, each column ψ_j of Ψ is scaled by `d_j = 1/‖ψ_j‖₂` (the
//! Euclidean norm over the training rows, **not** divided by √m and not centred), so every
//! scaled column has unit norm. A column that is identically zero keeps `d_j = 1`: there is
//! nothing to scale and dividing by zero would poison the whole system.
//!
//! With `D = diag(d)`, the scaled problem is Ψ' = Ψ·D, so its normal equations are
//! `G' = D·G·D` and `b' = D·b` — computed from the Gram form, without touching the data again.
//! A solver thresholds and regularises in the scaled space and maps its coefficients back with
//! `φ = D·φ'` ([`ScaledProblem::to_user_units`]), so a model's coefficients are always in the
//! user's units and predict with the unscaled Ψ.
//!
//! Without normalisation, [`ScaledProblem`] is a zero-cost view of the problem (`D = I`, no
//! copies), so solvers have a single code path either way.

use faer::{Mat, MatRef};
use ndarray::Array2;
use sins_core::LinearProblem;

/// A problem seen in the space a solver works in: either the user's units (`D = I`) or with
/// unit-norm columns (`D = diag(1/‖ψ_j‖₂)`).
///
/// Every solver (STLSQ, OLS, ridge, LASSO and its unbias refit) builds one of these and hands it
/// to [`crate::linalg::LeastSquares`].
#[derive(Debug)]
pub(crate) struct ScaledProblem<'p, 'a> {
    problem: &'p LinearProblem<'a>,
    /// `Some((d, D·G·D, D·b))` when normalising; `None` means `D = I`.
    scaled: Option<Scaled>,
}

#[derive(Debug)]
struct Scaled {
    d: Vec<f64>,
    gram: Mat<f64>,
    xty: Mat<f64>,
}

impl<'p, 'a> ScaledProblem<'p, 'a> {
    /// Views `problem` with unit-norm columns when `normalize` is true, as is otherwise.
    pub(crate) fn new(problem: &'p LinearProblem<'a>, normalize: bool) -> Self {
        if !normalize {
            return Self {
                problem,
                scaled: None,
            };
        }
        let normal = problem.normal();
        let (g, b) = (normal.gram(), normal.xty());
        let n = g.nrows();
        let d: Vec<f64> = (0..n).map(|j| column_scale(g[(j, j)])).collect();
        let gram = Mat::from_fn(n, n, |i, j| d[i] * g[(i, j)] * d[j]);
        let xty = Mat::from_fn(n, b.ncols(), |i, t| d[i] * b[(i, t)]);
        Self {
            problem,
            scaled: Some(Scaled { d, gram, xty }),
        }
    }

    /// The Gram matrix in the working space, `D·ΨᵀΨ·D` (n × n, full symmetric).
    pub(crate) fn gram(&self) -> MatRef<'_, f64> {
        match &self.scaled {
            Some(s) => s.gram.as_ref(),
            None => self.problem.normal().gram(),
        }
    }

    /// The right-hand sides in the working space, `D·ΨᵀY` (n × k).
    pub(crate) fn xty(&self) -> MatRef<'_, f64> {
        match &self.scaled {
            Some(s) => s.xty.as_ref(),
            None => self.problem.normal().xty(),
        }
    }

    /// `d_j`, the factor column `j` of Ψ is multiplied by in the working space.
    pub(crate) fn scale(&self, j: usize) -> f64 {
        self.scaled.as_ref().map_or(1.0, |s| s.d[j])
    }

    /// Number of terms.
    pub(crate) fn n_terms(&self) -> usize {
        self.problem.n_terms()
    }

    /// Number of targets.
    pub(crate) fn n_targets(&self) -> usize {
        self.problem.n_targets()
    }

    /// Number of data rows.
    pub(crate) fn n_rows(&self) -> usize {
        self.problem.n_rows()
    }

    /// The triangular factor R of the **unscaled** `[Ψ | Y]` when the problem carries its data
    /// ([`LinearProblem::r_factor`]: computed on first use, then shared). The working space's
    /// factor is `R·diag(D, I)`: scaling columns commutes with QR.
    pub(crate) fn r_factor(&self) -> Option<MatRef<'p, f64>> {
        self.problem.r_factor()
    }

    /// Maps working-space coefficients (n × k) back to the user's units in place: `φ = D·φ'`.
    pub(crate) fn to_user_units(&self, coef: &mut Array2<f64>) {
        if let Some(s) = &self.scaled {
            for (mut row, &d) in coef.rows_mut().into_iter().zip(&s.d) {
                row *= d;
            }
        }
    }
}

/// `1/‖ψ_j‖₂` from the Gram diagonal `‖ψ_j‖₂²`; 1 for a zero (or non-finite) column.
fn column_scale(sq_norm: f64) -> f64 {
    let norm = sq_norm.sqrt();
    if norm > 0.0 && norm.is_finite() {
        1.0 / norm
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;
    use sins_core::NormalEquations;

    fn problem() -> LinearProblem<'static> {
        // Columns: norm 2, zero, norm 5.
        let psi = array![[2.0, 0.0, 3.0], [0.0, 0.0, 4.0]];
        let y = array![[1.0], [2.0]];
        let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        LinearProblem::from_normal(ne, vec![false; 3]).unwrap()
    }

    #[test]
    fn scales_to_unit_norm_and_leaves_zero_columns() {
        let p = problem();
        let s = ScaledProblem::new(&p, true);
        assert_eq!([s.scale(0), s.scale(1), s.scale(2)], [0.5, 1.0, 0.2]);
        assert!((s.gram()[(0, 0)] - 1.0).abs() < 1e-15);
        assert!((s.gram()[(2, 2)] - 1.0).abs() < 1e-15);
        assert_eq!(s.gram()[(1, 1)], 0.0);
        // G'_02 = d0 d2 G_02 = 0.5 · 0.2 · 6.
        assert!((s.gram()[(0, 2)] - 0.6).abs() < 1e-15);
        // b'_2 = 0.2 · (3 + 8).
        assert!((s.xty()[(2, 0)] - 2.2).abs() < 1e-15);
        let mut c = array![[1.0], [1.0], [1.0]];
        s.to_user_units(&mut c);
        assert_eq!(c, array![[0.5], [1.0], [0.2]]);
    }

    #[test]
    fn identity_without_normalisation() {
        let p = problem();
        let s = ScaledProblem::new(&p, false);
        assert_eq!(s.gram(), p.normal().gram());
        assert_eq!(s.scale(2), 1.0);
        let mut c = array![[3.0], [1.0], [2.0]];
        s.to_user_units(&mut c);
        assert_eq!(c, array![[3.0], [1.0], [2.0]]);
        assert!(s.r_factor().is_none());
    }
}
