//! The linear least-squares problem `Y ≈ Ψ(X)·Φ` in the form solvers work on.
//!
//! Solvers see the normal equations — the Gram matrix ΨᵀΨ, ΨᵀY and the targets' sums of
//! squares — so after one pass over the data their cost does not depend on the number of rows.
//! Ψ is never materialised for that pass: rows are evaluated in cache-sized blocks and their
//! products accumulated. Where the data are at hand, the problem also keeps a [`Design`], from
//! which a solver can materialise chosen columns of Ψ when the Gram matrix is too
//! ill-conditioned to be trusted (its condition number is the square of Ψ's).

use faer::linalg::matmul::triangular::{self, BlockStructure};
use std::ops::Range;

use faer::{Accum, Mat, MatRef, Par};
use ndarray::{ArrayView2, s};

use crate::error::{CoreError, Result};
use crate::library::Features;

/// Rows per block of the Gram accumulation: the block of Ψ (rows × terms) stays in L2 cache.
const BLOCK_ROWS: usize = 512;

/// ΨᵀΨ, ΨᵀY and the diagonal of YᵀY for m rows.
#[derive(Debug, Clone)]
pub struct NormalEquations {
    gram: Mat<f64>,
    xty: Mat<f64>,
    yty: Vec<f64>,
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
        Ok(blocked_pass(features.n_terms(), y, |rows, block| {
            let xb = x.slice(s![rows, ..]);
            for (j, term) in features.terms().iter().enumerate() {
                term.eval_into(xb, block.col_as_slice_mut(j));
            }
        }))
    }

    /// The normal equations of an already materialised design matrix `psi` (m × n).
    ///
    /// # Errors
    /// As [`NormalEquations::accumulate`].
    pub fn from_design(psi: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>) -> Result<Self> {
        check_rows(psi.nrows(), y.nrows())?;
        Ok(blocked_pass(psi.ncols(), y, |rows, block| {
            for j in 0..psi.ncols() {
                copy_into(block.col_as_slice_mut(j), psi.slice(s![rows.clone(), j]));
            }
        }))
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
            && self.yty.iter().all(|v| v.is_finite())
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

/// The one pass over the rows behind every [`NormalEquations`].
///
/// Each block of rows is laid out as `[Ψ_b | Y_b]` (`fill` writes the Ψ columns, the targets are
/// copied beside them) and one lower-triangular product accumulates `[Ψ Y]ᵀ[Ψ Y]`, whose blocks
/// are ΨᵀΨ, YᵀΨ and, on the diagonal, yᵀy: a single gemm call per block instead of three, which
/// keeps the microkernel busy on the 6 target columns too.
fn blocked_pass(
    n: usize,
    y: ArrayView2<'_, f64>,
    mut fill: impl FnMut(Range<usize>, &mut Mat<f64>),
) -> NormalEquations {
    let (m, k) = y.dim();
    let width = n + k;
    let mut block = Mat::<f64>::zeros(BLOCK_ROWS.min(m), width);
    let mut sums = Mat::<f64>::zeros(width, width);
    let mut start = 0;
    while start < m {
        let end = (start + BLOCK_ROWS).min(m);
        fill(start..end, &mut block);
        for t in 0..k {
            copy_into(block.col_as_slice_mut(n + t), y.slice(s![start..end, t]));
        }
        let b = block.as_ref().subrows(0, end - start);
        triangular::matmul(
            sums.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            b.transpose(),
            BlockStructure::Rectangular,
            b,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        start = end;
    }
    NormalEquations {
        gram: Mat::from_fn(n, n, |i, j| sums[(i.max(j), i.min(j))]),
        xty: Mat::from_fn(n, k, |j, t| sums[(n + t, j)]),
        yty: (0..k).map(|t| sums[(n + t, n + t)]).collect(),
        n_rows: m,
    }
}

/// Copies a (possibly strided) column into the head of a contiguous slice.
fn copy_into(dst: &mut [f64], src: ndarray::ArrayView1<'_, f64>) {
    match src.as_slice() {
        Some(src) => dst[..src.len()].copy_from_slice(src),
        None => dst.iter_mut().zip(src).for_each(|(d, v)| *d = *v),
    }
}

/// The data behind a problem, so a solver can materialise columns of Ψ when it needs them.
#[derive(Debug, Clone, Copy)]
pub struct Design<'a> {
    features: &'a Features,
    x: ArrayView2<'a, f64>,
    y: ArrayView2<'a, f64>,
}

impl<'a> Design<'a> {
    /// The chosen columns of Ψ(X), m × cols.len(), column-major.
    ///
    /// # Panics
    /// If a column index is out of range.
    pub fn columns(&self, cols: &[usize]) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.x.nrows(), cols.len());
        for (k, &j) in cols.iter().enumerate() {
            self.features.terms()[j].eval_into(self.x, out.col_as_slice_mut(k));
        }
        out
    }

    /// The targets Y, m × k.
    pub fn targets(&self) -> ArrayView2<'a, f64> {
        self.y
    }
}

/// A sparse-regression problem: the normal equations, which terms are the constant, and — when
/// built from data — the [`Design`] for accurate fallbacks.
#[derive(Debug, Clone)]
pub struct LinearProblem<'a> {
    normal: NormalEquations,
    constant: Vec<bool>,
    design: Option<Design<'a>>,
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
            design: Some(Design { features, x, y }),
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
        })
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
mod tests {
    use super::*;
    use crate::term::Term;
    use ndarray::Array2;

    fn features() -> Features {
        Features::new(
            vec![
                Term::Constant,
                Term::linear(0),
                Term::linear(1),
                Term::Monomial {
                    factors: vec![(0, 1), (1, 2)],
                },
            ],
            2,
        )
        .unwrap()
    }

    #[test]
    fn blocked_pass_equals_dense_products() {
        // 1300 rows: two full blocks and a partial one.
        let m = 1300;
        let x = Array2::from_shape_fn((m, 2), |(i, j)| ((i * 7 + j * 13) % 17) as f64 / 5.0 - 1.0);
        let y = Array2::from_shape_fn((m, 2), |(i, j)| ((i * 3 + j) % 11) as f64 - 4.0);
        let f = features();
        let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        let psi = f.eval(x.view()).unwrap();
        let g = psi.t().dot(&psi);
        let b = psi.t().dot(&y);
        for i in 0..4 {
            for j in 0..4 {
                assert!((ne.gram()[(i, j)] - g[(i, j)]).abs() <= 1e-9 * g[(i, j)].abs().max(1.0));
            }
            for t in 0..2 {
                assert!((ne.xty()[(i, t)] - b[(i, t)]).abs() <= 1e-9 * b[(i, t)].abs().max(1.0));
            }
        }
        let dense = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let (a, b) = (dense.gram()[(i, j)], ne.gram()[(i, j)]);
                assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0));
            }
        }
        let coef = [0.5, -1.0, 2.0, 0.25];
        let r = &y.column(1) - &psi.dot(&ndarray::arr1(&coef));
        assert!((ne.rss(1, &coef) - r.dot(&r)).abs() < 1e-7 * r.dot(&r));
    }

    #[test]
    fn accumulated_sums_equal_the_materialised_design_on_offset_data() {
        // Positions near 1000 mm and angles near 0, a cubic library: the blocked pass and the
        // products of the materialised Ψ must agree to rounding.
        let m = 2500;
        let x = Array2::from_shape_fn((m, 3), |(i, j)| {
            let t = i as f64;
            [
                1000.0 + 300.0 * (t / 97.0).sin(),
                -200.0 + 50.0 * (t / 31.0).cos(),
                5.0 * (t / 13.0).sin(),
            ][j]
        });
        let y = Array2::from_shape_fn((m, 2), |(i, t)| x[(i, t)] * 1.01 + (i % 7) as f64);
        // Every monomial of degree ≤ 3 in 3 inputs (20 terms).
        let mut terms = Vec::new();
        for a in 0..=3u32 {
            for b in 0..=3 - a {
                for c in 0..=3 - a - b {
                    let factors: Vec<(usize, u32)> = [(0, a), (1, b), (2, c)]
                        .into_iter()
                        .filter(|&(_, p)| p > 0)
                        .collect();
                    terms.push(if factors.is_empty() {
                        Term::Constant
                    } else {
                        Term::Monomial { factors }
                    });
                }
            }
        }
        assert_eq!(terms.len(), 20);
        let f = Features::new(terms, 3).unwrap();
        let fast = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
        let psi = f.eval(x.view()).unwrap();
        let reference = NormalEquations::from_design(psi.view(), y.view()).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
        let n = f.n_terms();
        for i in 0..n {
            for j in 0..n {
                assert!(
                    close(fast.gram()[(i, j)], reference.gram()[(i, j)]),
                    "gram {i},{j}"
                );
            }
            for t in 0..2 {
                assert!(
                    close(fast.xty()[(i, t)], reference.xty()[(i, t)]),
                    "xty {i},{t}"
                );
            }
        }
        for t in 0..2 {
            assert!(close(fast.yty()[t], reference.yty()[t]));
        }
        assert_eq!(fast.n_rows(), m);
        // A strided (row-major) input gives the same sums.
        let xr = x.as_standard_layout().to_owned();
        let again = NormalEquations::accumulate(&f, xr.view(), y.view()).unwrap();
        assert_eq!(again.gram(), fast.gram());
    }

    #[test]
    fn shape_errors() {
        let f = features();
        let x = Array2::<f64>::zeros((3, 2));
        assert!(NormalEquations::accumulate(&f, x.view(), Array2::zeros((2, 1)).view()).is_err());
        assert!(
            NormalEquations::accumulate(
                &f,
                Array2::zeros((3, 3)).view(),
                Array2::zeros((3, 1)).view()
            )
            .is_err()
        );
        let ne = NormalEquations::accumulate(&f, x.view(), Array2::zeros((3, 1)).view()).unwrap();
        assert!(LinearProblem::from_normal(ne, vec![true]).is_err());
    }
}
