//! [`Design`]: the data behind a problem, from which a solver materialises columns of Ψ or the
//! triangular factor R of `[Ψ | Y]`.

use faer::Mat;
use ndarray::{ArrayView2, s};

use super::QrAccumulator;
use crate::library::Features;

/// The data behind a problem, so a solver can materialise columns of Ψ when it needs them.
#[derive(Debug, Clone, Copy)]
pub struct Design<'a> {
    features: &'a Features,
    x: ArrayView2<'a, f64>,
    y: ArrayView2<'a, f64>,
}

impl<'a> Design<'a> {
    /// The design of `features` on inputs `x` and targets `y` (checked by the caller).
    pub(super) fn new(
        features: &'a Features,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    ) -> Self {
        Self { features, x, y }
    }

    /// The chosen columns of Ψ(X), m × cols.len(), column-major.
    ///
    /// # Panics
    /// If a column index is out of range.
    pub fn columns(&self, cols: &[usize]) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.x.nrows(), cols.len());
        let mut evaluator = self.features.evaluator(self.x);
        for (k, &j) in cols.iter().enumerate() {
            evaluator.column_into(0..self.x.nrows(), j, out.col_as_slice_mut(k));
        }
        out
    }

    /// The targets Y, m × k.
    pub fn targets(&self) -> ArrayView2<'a, f64> {
        self.y
    }

    /// The upper-triangular factor R of a QR factorisation `[Ψ | Y] = Q·R`, (n + k) × (n + k),
    /// with a nonnegative diagonal, by one pass of a [`QrAccumulator`] over the rows (TSQR,
    /// without materialising Ψ; see
    /// [`LinearProblem::r_factor`](super::LinearProblem::r_factor), which computes it once and
    /// keeps it).
    ///
    /// Each TSQR step is backward stable, so R is the factor of `[Ψ | Y]` plus a perturbation
    /// of rounding size in each column, and a least squares problem on any subset of its
    /// columns keeps the accuracy of QR on Ψ itself.
    pub fn r_factor(&self) -> Mat<f64> {
        self.extend(&mut QrAccumulator::for_features(
            self.features,
            self.y.ncols(),
        ))
    }

    /// [`Design::r_factor`] by extending `acc`, which holds the factor of the design's first
    /// `acc.n_rows()` rows (an expanding window's earlier fold), with the rows after them; when
    /// `acc` holds more rows than the design, or other columns, a fresh accumulator is used and
    /// `acc` is left as it was.
    pub fn extend(&self, acc: &mut QrAccumulator) -> Mat<f64> {
        let from = acc.n_rows();
        let fits = from <= self.x.nrows()
            && (acc.n_terms(), acc.n_targets()) == (self.features.n_terms(), self.y.ncols());
        let mut fresh;
        let acc = if fits {
            acc
        } else {
            fresh = QrAccumulator::for_features(self.features, self.y.ncols());
            &mut fresh
        };
        let from = acc.n_rows();
        // A design is built for checked shapes and at least one row (see `LinearProblem`).
        acc.push(
            self.features,
            self.x.slice(s![from.., ..]),
            self.y.slice(s![from.., ..]),
        )
        .and_then(|()| acc.finish())
        .expect("a design has consistent shapes and rows")
        .into_parts()
        .0
    }
}
