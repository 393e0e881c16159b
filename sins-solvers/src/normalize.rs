//! Column normalisation: the one preprocessing step every solver shares.
//!
//! Each column ψ_j of Ψ is scaled by a factor `d_j`, by one of two rules ([`Normalization`]):
//! - [`Normalization::L2`], as PySINDy's `normalize_columns`: `d_j = 1/‖ψ_j‖₂` (the Euclidean
//!   norm over the training rows, not centred), so every scaled column has unit norm. A
//!   scaled coefficient then grows with √m: a threshold that suits 1 000 rows does not suit
//!   60 000;
//! - [`Normalization::Rms`]: `d_j = √m/‖ψ_j‖₂ = 1/rms(ψ_j)`, so every scaled column has unit
//!   root mean square, and a scaled coefficient is the change of the target per typical
//!   (RMS-sized) value of the term, independent of the number of rows.
//!
//! The two differ by the constant factor √m: the RMS-scaled coefficients are the 2-norm-scaled
//! ones divided by √m. So STLSQ at threshold λ with RMS scaling keeps the same support as at
//! √m·λ with 2-norm scaling (ridge: α·m against α), and the LASSO at α with RMS scaling
//! solves the problem of α/√m with 2-norm scaling.
//!
//! A column that is identically zero keeps `d_j = 1`: there is nothing to scale and dividing by
//! zero would poison the whole system.
//!
//! With `D = diag(d)`, the scaled problem is Ψ' = Ψ·D, so its normal equations are
//! `G' = D·G·D` and `b' = D·b` — computed from the Gram form, without touching the data again.
//! A solver thresholds and regularises in the scaled space and maps its coefficients back with
//! `φ = D·φ'` ([`ScaledProblem::to_user_units`]), so a model's coefficients are always in the
//! user's units and predict with the unscaled Ψ.
//!
//! Without normalisation, [`ScaledProblem`] is a zero-cost view of the problem (`D = I`, no
//! copies), so solvers have a single code path either way.
//!
//! # Example: a solver of another crate on the shared steps
//! ```
//! use ndarray::array;
//! use sins_core::{LinearProblem, NormalEquations};
//! use sins_solvers::linalg::LeastSquares;
//! use sins_solvers::normalize::{Normalization, ScaledProblem};
//!
//! // y = 2 + 0.5·x, with x in the thousands.
//! let psi = array![[1.0, 1000.0], [1.0, 2000.0], [1.0, 4000.0]];
//! let y = array![[502.0], [1002.0], [2002.0]];
//! let ne = NormalEquations::from_design(psi.view(), y.view())?;
//! let problem = LinearProblem::from_normal(ne, vec![true, false])?;
//!
//! let scaled = ScaledProblem::new(&problem, Normalization::Rms);
//! // Least squares on both terms, in the scaled space, then back to the user's units.
//! let fit = LeastSquares::new(&scaled).solve(0, &[0, 1], 0.0)?;
//! let mut coef = fit.coef.clone();
//! scaled.column_to_user_units(&[0, 1], &mut coef);
//! assert!((coef[0] - 2.0).abs() < 1e-9 && (coef[1] - 0.5).abs() < 1e-12);
//! # Ok::<(), sins_core::CoreError>(())
//! ```

use faer::{Mat, MatRef};
use ndarray::Array2;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use sins_core::LinearProblem;

/// How the library columns are scaled before a solver thresholds or penalises (see the
/// [module documentation](self)).
///
/// In JSON (a solver's configuration in a model file) it keeps the form of the older boolean
/// `normalize` field: `false` (none), `true` (2-norm), and `"rms"`; reading accepts those and
/// `"none"`, `"l2"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Normalization {
    /// The user's units (`D = I`): the paper's configuration.
    #[default]
    None,
    /// Unit 2-norm columns, `d_j = 1/‖ψ_j‖₂` (PySINDy's `normalize_columns`).
    L2,
    /// Unit root-mean-square columns, `d_j = √m/‖ψ_j‖₂`: independent of the number of rows.
    Rms,
}

impl Normalization {
    /// Whether the columns are scaled at all.
    pub fn is_some(self) -> bool {
        self != Self::None
    }

    /// The scale factor `d_j` of a column with squared 2-norm `sq_norm` over `n_rows` rows;
    /// 1 for a zero (or non-finite) column and without normalisation.
    pub fn column_scale(self, sq_norm: f64, n_rows: usize) -> f64 {
        let norm = match self {
            Self::None => return 1.0,
            Self::L2 => sq_norm.sqrt(),
            Self::Rms => (sq_norm / n_rows.max(1) as f64).sqrt(),
        };
        if norm > 0.0 && norm.is_finite() {
            1.0 / norm
        } else {
            1.0
        }
    }
}

/// `false` and `true` mean none and 2-norm, as the boolean `normalize` always did.
impl From<bool> for Normalization {
    fn from(normalize: bool) -> Self {
        if normalize { Self::L2 } else { Self::None }
    }
}

impl Serialize for Normalization {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::None => s.serialize_bool(false),
            Self::L2 => s.serialize_bool(true),
            Self::Rms => s.serialize_str("rms"),
        }
    }
}

impl<'de> Deserialize<'de> for Normalization {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Flag(bool),
            Name(String),
        }
        match Repr::deserialize(d)? {
            Repr::Flag(b) => Ok(b.into()),
            Repr::Name(n) => match n.as_str() {
                "none" => Ok(Self::None),
                "l2" => Ok(Self::L2),
                "rms" => Ok(Self::Rms),
                other => Err(serde::de::Error::custom(format!(
                    "unknown normalisation \"{other}\"; expected false, true, \"none\", \"l2\" \
                     or \"rms\""
                ))),
            },
        }
    }
}

/// A problem seen in the space a solver works in: either the user's units (`D = I`) or with
/// scaled columns (`D = diag(d_j)`, see [`Normalization`]).
///
/// Every solver of this crate (STLSQ, OLS, ridge, LASSO and its unbias refit) builds one of
/// these and hands it to [`crate::linalg::LeastSquares`]; a solver of another crate can do the
/// same (see the [module example](self#example-a-solver-of-another-crate-on-the-shared-steps)).
#[derive(Debug)]
pub struct ScaledProblem<'p, 'a> {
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
    /// Views `problem` with its columns scaled by `normalization` (as is for
    /// [`Normalization::None`], without a copy).
    pub fn new(problem: &'p LinearProblem<'a>, normalization: impl Into<Normalization>) -> Self {
        let normalization = normalization.into();
        if !normalization.is_some() {
            return Self {
                problem,
                scaled: None,
            };
        }
        let normal = problem.normal();
        let (g, b) = (normal.gram(), normal.xty());
        let n = g.nrows();
        let m = problem.n_rows();
        let d: Vec<f64> = (0..n)
            .map(|j| normalization.column_scale(g[(j, j)], m))
            .collect();
        let gram = Mat::from_fn(n, n, |i, j| d[i] * g[(i, j)] * d[j]);
        let xty = Mat::from_fn(n, b.ncols(), |i, t| d[i] * b[(i, t)]);
        Self {
            problem,
            scaled: Some(Scaled { d, gram, xty }),
        }
    }

    /// The problem as given.
    pub fn problem(&self) -> &'p LinearProblem<'a> {
        self.problem
    }

    /// The Gram matrix in the working space, `D·ΨᵀΨ·D` (n × n, full symmetric).
    pub fn gram(&self) -> MatRef<'_, f64> {
        match &self.scaled {
            Some(s) => s.gram.as_ref(),
            None => self.problem.normal().gram(),
        }
    }

    /// The right-hand sides in the working space, `D·ΨᵀY` (n × k).
    pub fn xty(&self) -> MatRef<'_, f64> {
        match &self.scaled {
            Some(s) => s.xty.as_ref(),
            None => self.problem.normal().xty(),
        }
    }

    /// `d_j`, the factor column `j` of Ψ is multiplied by in the working space.
    ///
    /// # Panics
    /// If `j` is not a term index (with normalisation).
    pub fn scale(&self, j: usize) -> f64 {
        self.scaled.as_ref().map_or(1.0, |s| s.d[j])
    }

    /// Number of terms.
    pub fn n_terms(&self) -> usize {
        self.problem.n_terms()
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.problem.n_targets()
    }

    /// Number of data rows.
    pub fn n_rows(&self) -> usize {
        self.problem.n_rows()
    }

    /// The triangular factor R of the **unscaled** `[Ψ | Y]` when the problem carries its data
    /// ([`LinearProblem::r_factor`]: computed on first use, then shared). The working space's
    /// factor is `R·diag(D, I)`: scaling columns commutes with QR.
    pub fn r_factor(&self) -> Option<MatRef<'p, f64>> {
        self.problem.r_factor()
    }

    /// Maps working-space coefficients (n × k) back to the user's units in place: `φ = D·φ'`.
    ///
    /// # Panics
    /// If `coef` does not have one row per term (with normalisation).
    pub fn to_user_units(&self, coef: &mut Array2<f64>) {
        if let Some(s) = &self.scaled {
            for (mut row, &d) in coef.rows_mut().into_iter().zip(&s.d) {
                row *= d;
            }
        }
    }

    /// Maps the working-space coefficients of the terms `support` (one per entry, as
    /// [`crate::linalg::LeastSquares::solve`] returns them) back to the user's units in place.
    ///
    /// # Panics
    /// If a support entry is not a term index (with normalisation).
    pub fn column_to_user_units(&self, support: &[usize], coef: &mut [f64]) {
        if self.scaled.is_some() {
            for (&j, c) in support.iter().zip(coef) {
                *c *= self.scale(j);
            }
        }
    }
}

/// The largest over the smallest 2-norm of the columns `penalised` marks, among those that are
/// neither zero nor constant terms (the intercept is never penalised); `None` with fewer than
/// two such columns.
///
/// This is what makes a penalty scale-dependent: without normalisation a column 10³ times
/// smaller needs a coefficient 10³ times larger for the same effect, and pays 10³ (L1) or 10⁶
/// (ridge) times the penalty for it. See [`sins_core::Diagnostic::ScaleDependentPenalty`].
pub fn column_norm_ratio(problem: &LinearProblem<'_>, penalised: &[bool]) -> Option<f64> {
    let g = problem.normal().gram();
    let constant = problem.constant_terms();
    let norms: Vec<f64> = (0..problem.n_terms())
        .filter(|&j| penalised.get(j).copied().unwrap_or(false) && !constant[j])
        .map(|j| g[(j, j)].sqrt())
        .filter(|v| *v > 0.0 && v.is_finite())
        .collect();
    if norms.len() < 2 {
        return None;
    }
    let hi = norms.iter().copied().fold(0.0, f64::max);
    let lo = norms.iter().copied().fold(f64::INFINITY, f64::min);
    Some(hi / lo)
}

/// [`sins_core::Diagnostic::ScaleDependentPenalty`] for target `target` when the problem is
/// not normalised and the penalised columns' norms differ by more than
/// [`sins_core::SCALE_RATIO_LIMIT`].
pub(crate) fn scale_warning(
    problem: &LinearProblem<'_>,
    normalization: Normalization,
    penalised: &[bool],
    solver: &str,
    target: usize,
) -> Option<sins_core::Diagnostic> {
    if normalization.is_some() {
        return None;
    }
    column_norm_ratio(problem, penalised)
        .filter(|&r| r > sins_core::SCALE_RATIO_LIMIT)
        .map(|norm_ratio| sins_core::Diagnostic::ScaleDependentPenalty {
            target,
            norm_ratio,
            solver: solver.to_owned(),
        })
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
        let s = ScaledProblem::new(&p, Normalization::L2);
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
    fn rms_scaling_is_the_l2_scaling_times_root_m() {
        let p = problem();
        let (l2, rms) = (
            ScaledProblem::new(&p, Normalization::L2),
            ScaledProblem::new(&p, Normalization::Rms),
        );
        // m = 2 rows: d_rms = √2·d_l2 for nonzero columns, and unit mean square.
        for j in [0, 2] {
            assert!((rms.scale(j) - 2f64.sqrt() * l2.scale(j)).abs() < 1e-15);
            assert!((rms.gram()[(j, j)] / 2.0 - 1.0).abs() < 1e-15);
        }
        assert_eq!(rms.scale(1), 1.0);
        let mut c = vec![1.0, 1.0];
        rms.column_to_user_units(&[2, 0], &mut c);
        assert_eq!(c, [rms.scale(2), rms.scale(0)]);
    }

    #[test]
    fn json_keeps_the_boolean_form() {
        for (n, text) in [
            (Normalization::None, "false"),
            (Normalization::L2, "true"),
            (Normalization::Rms, "\"rms\""),
        ] {
            assert_eq!(serde_json::to_string(&n).unwrap(), text);
            assert_eq!(serde_json::from_str::<Normalization>(text).unwrap(), n);
        }
        assert_eq!(
            serde_json::from_str::<Normalization>("\"l2\"").unwrap(),
            Normalization::L2
        );
        assert!(serde_json::from_str::<Normalization>("\"max\"").is_err());
    }

    #[test]
    fn norm_ratio_skips_constant_zero_and_unpenalised_columns() {
        // Columns: constant, x (norm 5), 0, 1000·x, and x/10 (unpenalised).
        let psi = array![[1.0, 3.0, 0.0, 6000.0, 0.3], [1.0, 4.0, 0.0, 8000.0, 0.4]];
        let y = array![[1.0], [2.0]];
        let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        let p = LinearProblem::from_normal(ne, vec![true, false, false, false, false]).unwrap();
        let r = column_norm_ratio(&p, &[true, true, true, true, false]).unwrap();
        assert!((r - 2000.0).abs() < 1e-9, "{r}");
        assert_eq!(
            column_norm_ratio(&p, &[true, true, true, false, false]),
            None
        );
        assert!(scale_warning(&p, Normalization::None, &[true; 5], "ridge", 0).is_some());
        assert!(scale_warning(&p, Normalization::L2, &[true; 5], "ridge", 0).is_none());
        assert!(
            scale_warning(
                &p,
                Normalization::None,
                &[true, true, false, false, true],
                "ridge",
                0
            )
            .is_none()
        );
    }

    #[test]
    fn identity_without_normalisation() {
        let p = problem();
        let s = ScaledProblem::new(&p, Normalization::None);
        assert_eq!(s.gram(), p.normal().gram());
        assert_eq!(s.scale(2), 1.0);
        let mut c = array![[3.0], [1.0], [2.0]];
        s.to_user_units(&mut c);
        assert_eq!(c, array![[3.0], [1.0], [2.0]]);
        assert!(s.r_factor().is_none());
    }
}
