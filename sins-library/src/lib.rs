//! # sins-library
//!
//! Candidate-function libraries Ψ for SINS. A library is a configuration that, given the number
//! of inputs, lists its [`sins_core::Term`]s; terms evaluate and name themselves, so a
//! library's column names always match its columns.
//!
//! - [`Polynomial`]: all monomials up to a degree, in the paper's (graded lexicographic) order —
//!   the paper's 28-term library is `Polynomial::default()` on 6 inputs.

#![warn(missing_docs)]

mod polynomial;

pub use polynomial::{MAX_DEGREE, Polynomial};
