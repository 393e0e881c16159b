//! The linear least-squares problem `Y ≈ Ψ(X)·Φ` in the form solvers work on.
//!
//! Solvers see the normal equations — the Gram matrix ΨᵀΨ, ΨᵀY and the targets' sums of
//! squares — so after one pass over the data their cost does not depend on the number of rows.
//! Ψ is never materialised for that pass: rows are evaluated in cache-sized blocks and their
//! products accumulated, by a [`GramAccumulator`] (which also extends and merges such sums).
//!
//! The same pass accumulates the **centred** moments `Σ(ψ_i − ψ̄_i)(ψ_j − ψ̄_j)` and the column
//! means, from sums of the data shifted by the first block's means (a provisional mean, close
//! enough to the true one to leave at most ~m/512 rounding units of cancellation, see
//! [`GramAccumulator`]). Subtracting `m·ψ̄_iψ̄_j` from raw sums would cancel catastrophically at the
//! product's offsets (positions ~10³ mm, their squares ~10⁶, spreads far smaller than the
//! means): a column with mean μ and spread σ keeps a relative accuracy of about ε·μ²/σ² that
//! way, but ε·|μ|/σ centred (the rounding of the mean itself). The raw sums are
//! recovered as `M + m·ψ̄ψ̄ᵀ`, whose rounding error, by Cauchy–Schwarz, is no larger than that of
//! accumulating them directly (`‖ψ − ψ̄‖² + m·ψ̄² = ‖ψ‖²`).
//!
//! Where the data are at hand, the problem also keeps a [`Design`], from which a solver can
//! materialise chosen columns of Ψ, or the triangular factor R of `[Ψ | Y]`
//! ([`LinearProblem::r_factor`]), when the Gram matrix is too ill-conditioned to be trusted (its
//! condition number is the square of Ψ's). Without the data, R can come from a
//! [`QrAccumulator`] fed the same blocks of rows as a [`GramAccumulator`]
//! ([`LinearProblem::from_qr`], [`LinearProblem::with_r_factor`]); a problem marked
//! [`LinearProblem::stable`] asks the solvers to solve from R instead of the Gram matrix.

mod design;
mod gram;
mod qr;

use std::sync::{Arc, Mutex, OnceLock};

use faer::{Mat, MatRef};
use ndarray::ArrayView2;

use crate::error::{CoreError, Result};
use crate::library::Features;
pub use design::Design;
pub use gram::{GramAccumulator, PARALLEL_CHUNK_ROWS};
pub(crate) use gram::{PlanCache, helpers_for};
pub use qr::{QrAccumulator, QrFactor};

/// ΨᵀΨ, ΨᵀY and the diagonal of YᵀY for m rows, raw and centred, and the column means.
#[derive(Debug, Clone)]
pub struct NormalEquations {
    gram: Mat<f64>,
    xty: Mat<f64>,
    yty: Vec<f64>,
    centered_gram: Mat<f64>,
    centered_xty: Mat<f64>,
    centered_yty: Vec<f64>,
    means: Vec<f64>,
    target_means: Vec<f64>,
    n_rows: usize,
}

impl NormalEquations {
    /// One blocked pass over `x` and `y`: Ψ(X) is evaluated a block of rows at a time.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` and `y` differ in rows or `x` has the wrong number of
    /// columns for `features`; [`CoreError::Empty`] for zero rows.
    pub fn accumulate(
        features: &Features,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
    ) -> Result<Self> {
        features.check_inputs(x)?;
        check_rows(x.nrows(), y.nrows())?;
        let mut sums = GramAccumulator::for_features(features, y.ncols())?;
        sums.push(features, x, y)?;
        sums.finish()
    }

    /// The normal equations of an already materialised design matrix `psi` (m × n).
    ///
    /// # Errors
    /// As [`NormalEquations::accumulate`].
    pub fn from_design(psi: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>) -> Result<Self> {
        check_rows(psi.nrows(), y.nrows())?;
        let mut sums = GramAccumulator::new(psi.ncols(), y.ncols(), None)?;
        sums.push_design(psi, y)?;
        sums.finish()
    }

    /// ΨᵀΨ, n × n, symmetric.
    pub fn gram(&self) -> MatRef<'_, f64> {
        self.gram.as_ref()
    }

    /// ΨᵀY, n × k.
    pub fn xty(&self) -> MatRef<'_, f64> {
        self.xty.as_ref()
    }

    /// yᵀy for each target.
    pub fn yty(&self) -> &[f64] {
        &self.yty
    }

    /// Whether every sum is finite (values near 1e154 and beyond overflow when squared).
    pub fn is_finite(&self) -> bool {
        let finite =
            |m: MatRef<'_, f64>| (0..m.ncols()).all(|j| m.col(j).iter().all(|v| v.is_finite()));
        finite(self.gram.as_ref())
            && finite(self.xty.as_ref())
            && finite(self.centered_gram.as_ref())
            && finite(self.centered_xty.as_ref())
            && self
                .yty
                .iter()
                .chain(&self.centered_yty)
                .all(|v| v.is_finite())
    }

    /// The centred Gram matrix `Σ_r (ψ_ri − ψ̄_i)(ψ_rj − ψ̄_j)`, n × n, symmetric: m times the
    /// (biased) covariance of the columns, accurate to rounding whatever the columns' offsets.
    /// A constant column's row and column are exactly 0.
    pub fn centered_gram(&self) -> MatRef<'_, f64> {
        self.centered_gram.as_ref()
    }

    /// The centred cross products `Σ_r (ψ_rj − ψ̄_j)(y_rt − ȳ_t)`, n × k.
    pub fn centered_xty(&self) -> MatRef<'_, f64> {
        self.centered_xty.as_ref()
    }

    /// `Σ_r (y_rt − ȳ_t)²` for each target.
    pub fn centered_yty(&self) -> &[f64] {
        &self.centered_yty
    }

    /// The column means ψ̄_j of Ψ, one per term.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// The target means ȳ_t, one per target.
    pub fn target_means(&self) -> &[f64] {
        &self.target_means
    }

    /// Number of rows m the sums run over.
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// Number of terms n.
    pub fn n_terms(&self) -> usize {
        self.gram.nrows()
    }

    /// Number of targets k.
    pub fn n_targets(&self) -> usize {
        self.xty.ncols()
    }

    /// ‖y − Ψφ‖² for target `target` and coefficients `coef`, from the sums alone
    /// (yᵀy − 2φᵀΨᵀy + φᵀΨᵀΨφ, clamped at zero against rounding).
    ///
    /// # Panics
    /// If `coef.len() != n_terms()` or `target >= n_targets()`.
    pub fn rss(&self, target: usize, coef: &[f64]) -> f64 {
        assert_eq!(coef.len(), self.n_terms(), "one coefficient per term");
        let mut quad = 0.0;
        let mut lin = 0.0;
        for (j, &cj) in coef.iter().enumerate() {
            if cj == 0.0 {
                continue;
            }
            lin += cj * self.xty[(j, target)];
            let row: f64 = coef
                .iter()
                .enumerate()
                .map(|(i, &ci)| self.gram[(j, i)] * ci)
                .sum();
            quad += cj * row;
        }
        (self.yty[target] - 2.0 * lin + quad).max(0.0)
    }
}

fn check_rows(x_rows: usize, y_rows: usize) -> Result<()> {
    if x_rows != y_rows {
        return Err(CoreError::Shape(format!(
            "inputs have {x_rows} rows but targets have {y_rows}"
        )));
    }
    if x_rows == 0 {
        return Err(CoreError::Empty("the training data".into()));
    }
    Ok(())
}

/// A sparse-regression problem: the normal equations, which terms are the constant, and — when
/// built from data or from a [`QrAccumulator`] — the R factor of `[Ψ | Y]` for accurate solves.
#[derive(Debug, Clone)]
pub struct LinearProblem<'a> {
    normal: NormalEquations,
    constant: Vec<bool>,
    design: Option<Design<'a>>,
    /// R of `[Ψ | Y]`: given ([`LinearProblem::from_qr`], [`LinearProblem::with_r_factor`]) or
    /// computed from the design by the first solve that needs it.
    r_factor: OnceLock<Mat<f64>>,
    /// Solve from R rather than the Gram matrix ([`LinearProblem::stable`]).
    stable: bool,
    /// The factor of this problem's first rows, to extend rather than start from row 0
    /// ([`LinearProblem::with_shared_qr`]).
    shared_qr: Option<Arc<Mutex<QrAccumulator>>>,
}

impl<'a> LinearProblem<'a> {
    /// Builds the problem for `features` on inputs `x` and targets `y` (rows = samples).
    ///
    /// # Errors
    /// As [`NormalEquations::accumulate`], and [`CoreError::Numerical`] when the sums overflow
    /// (no solver can recover from infinite normal equations).
    pub fn new(
        features: &'a Features,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    ) -> Result<Self> {
        let normal = NormalEquations::accumulate(features, x, y)?;
        Self::with_normal(features, x, y, normal)
    }

    /// The problem for `features` on `x` and `y` whose normal equations were summed already,
    /// over exactly these rows — e.g. a [`GramAccumulator`] extended fold by fold over an
    /// expanding window — keeping the data for the accurate fallbacks.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `normal` has other terms, targets or rows than `features`,
    /// `y` and `x`; [`CoreError::Numerical`] as for [`LinearProblem::new`].
    pub fn with_normal(
        features: &'a Features,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
        normal: NormalEquations,
    ) -> Result<Self> {
        let shape = (normal.n_rows(), normal.n_terms(), normal.n_targets());
        if shape != (x.nrows(), features.n_terms(), y.ncols()) || x.nrows() != y.nrows() {
            return Err(CoreError::Shape(format!(
                "normal equations of {} rows, {} terms and {} targets for data of {} rows, {} \
                 terms and {} targets",
                shape.0,
                shape.1,
                shape.2,
                x.nrows(),
                features.n_terms(),
                y.ncols()
            )));
        }
        if !normal.is_finite() {
            let largest = |m: ArrayView2<'_, f64>| m.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            return Err(CoreError::Numerical(format!(
                "the sums of products of the library's columns overflow f64 (the largest input \
                 magnitude is {:e}, the largest target {:e}); scale the data (e.g. mm to m) or \
                 use a lower degree",
                largest(x),
                largest(y)
            )));
        }
        Ok(Self {
            normal,
            constant: features.terms().iter().map(|t| t.is_constant()).collect(),
            design: Some(Design::new(features, x, y)),
            r_factor: OnceLock::new(),
            stable: false,
            shared_qr: None,
        })
    }

    /// A problem known only through its normal equations; `constant[j]` marks the intercept
    /// column(s).
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `constant` does not have one entry per term.
    pub fn from_normal(normal: NormalEquations, constant: Vec<bool>) -> Result<Self> {
        if constant.len() != normal.n_terms() {
            return Err(CoreError::Shape(format!(
                "{} constant flags for {} terms",
                constant.len(),
                normal.n_terms()
            )));
        }
        Ok(Self {
            normal,
            constant,
            design: None,
            r_factor: OnceLock::new(),
            stable: false,
            shared_qr: None,
        })
    }

    /// A problem known through the factor R of `[Ψ | Y]` and the normal equations of a
    /// [`QrAccumulator`], without the data: every support solves from `R[:, S]`, as accurately
    /// as a QR of the data would. The accumulator's constant term is the constant.
    ///
    /// # Errors
    /// [`CoreError::Numerical`] when the factor or the sums are not finite (overflow in Ψ).
    pub fn from_qr(factor: QrFactor) -> Result<Self> {
        let constant = factor.constant_terms();
        let (r, normal) = factor.into_parts();
        Self::from_normal(normal, constant)?.with_r_factor(r)
    }

    /// The problem with the factor R of its `[Ψ | Y]` given — e.g. a [`QrAccumulator`] extended
    /// fold by fold over an expanding window — instead of computed from the data.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `r` is not (n + k) × (n + k); [`CoreError::Numerical`] when it
    /// or the normal equations are not finite.
    pub fn with_r_factor(self, r: Mat<f64>) -> Result<Self> {
        let width = self.n_terms() + self.n_targets();
        if (r.nrows(), r.ncols()) != (width, width) {
            return Err(CoreError::Shape(format!(
                "an R factor of {} × {} for {} terms and {} targets",
                r.nrows(),
                r.ncols(),
                self.n_terms(),
                self.n_targets()
            )));
        }
        let finite = (0..width).all(|j| r.col(j).iter().all(|v| v.is_finite()));
        if !finite || !self.normal.is_finite() {
            return Err(CoreError::Numerical(
                "the factor of the library's columns overflows f64; scale the data (e.g. mm to \
                 m) or use a lower degree"
                    .into(),
            ));
        }
        Ok(Self {
            r_factor: OnceLock::from(r),
            ..self
        })
    }

    /// The problem marked (`stable = true`) for solving every support from the R factor of
    /// `[Ψ | Y]` ([`LinearProblem::r_factor`]) instead of the Gram matrix, whose condition
    /// number is the square of Ψ's; `false` leaves the solvers' choice (Gram, with R as the
    /// fallback when the condition estimate says the Gram cannot be trusted). Without an R
    /// (a problem of normal equations alone) the mark changes nothing.
    #[must_use]
    pub fn stable(self, stable: bool) -> Self {
        Self { stable, ..self }
    }

    /// The problem computing its R factor, when a solve first needs it, by extending `shared`
    /// — a [`QrAccumulator`] of this problem's first rows, shared with the problems on shorter
    /// prefixes of the same rows — instead of a TSQR from row 0 (see [`Design::extend`]).
    /// Expanding-window folds solved in order of their rows so pay one TSQR pass in all. Only
    /// a problem built from data uses it.
    #[must_use]
    pub fn with_shared_qr(self, shared: Arc<Mutex<QrAccumulator>>) -> Self {
        Self {
            shared_qr: Some(shared),
            ..self
        }
    }

    /// Whether the solvers are asked to solve from R ([`LinearProblem::stable`]).
    pub fn is_stable(&self) -> bool {
        self.stable
    }

    /// The normal equations.
    pub fn normal(&self) -> &NormalEquations {
        &self.normal
    }

    /// `true` for the columns that are the constant 1.
    pub fn constant_terms(&self) -> &[bool] {
        &self.constant
    }

    /// The data, when the problem was built from them.
    pub fn design(&self) -> Option<&Design<'a>> {
        self.design.as_ref()
    }

    /// The triangular factor R of `[Ψ | Y] = Q·R` ((n + k) × (n + k), upper triangular; see
    /// [`Design::r_factor`]), when the problem was built from data or given its R; `None`
    /// otherwise.
    ///
    /// Least squares for target t on any set S of terms is `min ‖R[:n, S]·φ − R[:n, n + t]‖`,
    /// an n-row problem equivalent to the m-row one on Ψ[:, S] but without Gram's squared
    /// condition number. The factor costs one pass over the rows (about 2m(n + k)² flops), so
    /// it is computed on the first call, once per problem, and shared by every later call —
    /// every target, support and solver on this problem, from any thread.
    pub fn r_factor(&self) -> Option<MatRef<'_, f64>> {
        if let Some(r) = self.r_factor.get() {
            return Some(r.as_ref());
        }
        let design = self.design.as_ref()?;
        let r = self.r_factor.get_or_init(|| match &self.shared_qr {
            // A poisoned lock still holds a whole accumulator: `extend` checks its rows.
            Some(shared) => design.extend(&mut shared.lock().unwrap_or_else(|e| e.into_inner())),
            None => design.r_factor(),
        });
        Some(r.as_ref())
    }

    /// Number of terms.
    pub fn n_terms(&self) -> usize {
        self.normal.n_terms()
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.normal.n_targets()
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.normal.n_rows()
    }
}

#[cfg(test)]
mod tests;
