//! # sins-library
//!
//! Candidate-function libraries Ψ for SINS. A library is a configuration that, given the number
//! of inputs, lists its [`sins_core::Term`]s; terms evaluate and name themselves, so a
//! library's column names always match its columns. Every library's terms are in canonical
//! form ([`sins_core::Term::canonical`]), each function once.
//!
//! - [`Polynomial`]: all monomials up to a degree, in the paper's (graded lexicographic) order —
//!   the paper's 28-term library is `Polynomial::default()` on 6 inputs;
//! - [`Trigonometric`]: sin(k·x) and cos(k·x), k = 1..K, angle inputs in degrees;
//! - [`CustomTerms`]: user functions from a [`sins_core::CustomRegistry`];
//! - [`Sum`] (`a + b`) and [`Tensor`] (`a * b`): concatenation and tensor product;
//! - [`Restricted`]: a library on chosen inputs; [`Selected`]: terms chosen by name;
//! - [`LibraryConfig`]: a library as data (the model file's `library_config`), and
//!   [`spec::parse`]: the command line's library spec (`poly:2+trig:1@x_roll`).

#![warn(missing_docs)]

mod canonical;
mod combine;
mod config;
mod custom;
mod polynomial;
mod restrict;
mod select;
pub mod spec;
mod trigonometric;

pub use canonical::MAX_TERMS;
pub use combine::{Sum, Tensor};
pub use config::LibraryConfig;
pub use custom::{CustomTerm, CustomTerms};
pub use polynomial::{MAX_DEGREE, Polynomial};
pub use restrict::Restricted;
pub use select::Selected;
pub use trigonometric::{MAX_HARMONICS, Trigonometric};
