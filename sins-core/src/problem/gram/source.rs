//! Where the rows of a push come from: inputs evaluated through a library, or an already
//! evaluated design; and how a block's columns of `[Ψ | Y]` are written from them.

use std::ops::Range;
use std::sync::Arc;

use ndarray::{ArrayView1, ArrayView2, s};

use super::plan::ColumnPlan;
use crate::library::{BlockEvaluator, Features};

/// The rows of one push, with the columns the kernel forms as products.
pub(super) enum Source<'a> {
    /// Inputs `x`, Ψ(x) evaluated through `features`, and targets `y`.
    Inputs {
        features: &'a Features,
        plan: Arc<ColumnPlan>,
        x: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    },
    /// An evaluated design `psi` and targets `y` (no products).
    Design {
        plan: Arc<ColumnPlan>,
        psi: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    },
}

impl<'a> Source<'a> {
    /// The columns the kernel forms as products of earlier ones.
    pub(super) fn plan(&self) -> &ColumnPlan {
        match self {
            Self::Inputs { plan, .. } | Self::Design { plan, .. } => plan,
        }
    }

    pub(super) fn n_rows(&self) -> usize {
        match self {
            Self::Inputs { y, .. } | Self::Design { y, .. } => y.nrows(),
        }
    }

    /// A writer of these rows' columns (one per thread: an evaluator keeps per-block state).
    pub(super) fn filler(&self) -> Filler<'_> {
        match self {
            Self::Inputs { features, x, y, .. } => Filler::Inputs {
                evaluator: features.evaluator(*x),
                n_terms: features.n_terms(),
                y: *y,
            },
            Self::Design { psi, y, .. } => Filler::Design { psi: *psi, y: *y },
        }
    }
}

/// Writes column j of `[Ψ | Y]` for a range of a push's rows.
pub(super) enum Filler<'a> {
    Inputs {
        evaluator: BlockEvaluator<'a>,
        n_terms: usize,
        y: ArrayView2<'a, f64>,
    },
    Design {
        psi: ArrayView2<'a, f64>,
        y: ArrayView2<'a, f64>,
    },
}

impl Filler<'_> {
    /// Column `j` of `[Ψ | Y]` for `rows`, into the head of `out`.
    pub(super) fn fill(&mut self, rows: Range<usize>, j: usize, out: &mut [f64]) {
        match self {
            Self::Inputs {
                evaluator,
                n_terms,
                y,
            } => {
                if j < *n_terms {
                    evaluator.column_into(rows.clone(), j, &mut out[..rows.len()]);
                } else {
                    copy_into(out, y.slice(s![rows, j - *n_terms]));
                }
            }
            Self::Design { psi, y } => {
                let n = psi.ncols();
                let column = if j < n {
                    psi.slice(s![rows, j])
                } else {
                    y.slice(s![rows, j - n])
                };
                copy_into(out, column);
            }
        }
    }
}

/// Copies a (possibly strided) column into the head of a contiguous slice.
pub(in crate::problem) fn copy_into(dst: &mut [f64], src: ArrayView1<'_, f64>) {
    match src.as_slice() {
        Some(src) => dst[..src.len()].copy_from_slice(src),
        None => dst.iter_mut().zip(src).for_each(|(d, v)| *d = *v),
    }
}
