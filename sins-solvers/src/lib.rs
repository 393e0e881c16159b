//! # sins-solvers
//!
//! Interchangeable sparse-regression solvers for SINS, all behind [`sins_core::Solver`] and all
//! working on the Gram form of the problem ([`sins_core::LinearProblem`]), so their cost after
//! one pass over the data does not depend on the number of rows:
//! - [`Stlsq`]: sequentially thresholded least squares (Brunton et al.; the paper's solver);
//! - [`Ols`] and ridge: plain and Tikhonov-regularised least squares;
//! - LASSO by Clarabel and by coordinate descent, elastic net, λ/α paths and time-ordered
//!   model selection;
//! - [`lm`]: Levenberg–Marquardt as an `argmin` solver, for nonlinear least squares such as PnP.

#![warn(missing_docs)]

// Shared numerical kernels, public so that solvers of other crates can use them:
// support-restricted least squares with fallbacks, column scaling.
pub mod linalg;
pub mod normalize;

pub mod lm;
pub mod ols;
pub mod stlsq;

pub use normalize::Normalization;
pub use ols::{Ols, OlsParams};
pub use stlsq::{Stlsq, StlsqParams, Thresholds};

pub mod lasso;
pub mod path;
pub mod select;
pub mod stream;
mod validation;

pub use lasso::{ClarabelOptions, Lasso, LassoMethod, LassoParams};
