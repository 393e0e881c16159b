//! # sins-core
//!
//! The core of SINS — sparse identification of nonlinear statics: a static model
//! `Y = Ψ(X)·Φ` with a library Ψ of candidate functions and a sparse coefficient matrix Φ,
//! learned from a camera's pose estimates X against a laser tracker's ground truth Y.
//!
//! This crate holds what every part shares:
//! - [`Table`] and [`Dataset`]: CSV files with named columns, validated training data;
//!   [`CsvSource`]: the same files read in chunks of rows, in bounded memory, on every core;
//! - [`Term`], [`Library`] and [`Features`]: candidate functions that name themselves, and
//!   [`CustomRegistry`] for user functions among them;
//! - [`LinearProblem`] and [`NormalEquations`]: the problem in the Gram form solvers work on,
//!   accumulated in one blocked pass without materialising Ψ;
//! - [`Solver`], [`Solution`], [`Diagnostic`]: the interface of every solver;
//! - [`angles`]: angle columns unwrapped about their circular means for a fit, predictions
//!   wrapped back to (−180°, 180°], wrapped errors, ±180° and gimbal-lock diagnostics;
//! - [`FitOptions`], [`Pairs`] and [`ModelForm`]: the direct or residual form (a correction of
//!   the inputs that estimate the targets) and the uncorrected baseline;
//! - [`SparseModel`]: fit, predict, equations, JSON save/load with a format version;
//! - [`ErrorStats`], [`split`], [`evaluate_splits`] and [`render_tables`]: the paper's
//!   time-series evaluation and its Tables 1–3.
//!
//! Libraries live in `sins-library`, solvers in `sins-solvers`; the `sins` crate ties them
//! together.

#![warn(missing_docs)]

pub mod angles;
mod combination;
pub mod csv_source;
mod custom;
mod dataset;
mod error;
mod evaluation;
mod form;
pub mod io;
mod library;
pub mod memory;
mod metrics;
mod model;
pub mod npy;
mod npy_values;
mod npz_rows;
pub mod numbers;
mod problem;
mod report;
mod solver;
pub mod split;
mod standby;
pub mod stream;
mod table;
mod term;

pub use csv_source::{Chunk, Chunks, CsvSource};
pub use custom::{Binding, CustomFn, CustomRegistry, is_function_name};
pub use dataset::{DataFormat, Dataset, to_column_major};
pub use error::{CoreError, Result};
pub use evaluation::{
    CvReport, SplitEvaluation, baseline_pairing, baseline_pairing_of, evaluate_splits,
    evaluate_splits_with, validate_model, worse_than_uncorrected,
};
pub use form::{FitOptions, ModelForm, Pairing, Pairs};
pub use library::{BlockEvaluator, Features, Library};
pub use metrics::{ErrorStats, ErrorSums};
pub use model::{FORMAT, FORMAT_VERSION, FitReport, RESIDUAL_FORMAT_VERSION, SparseModel};
pub use problem::{
    Design, GramAccumulator, LinearProblem, NormalEquations, PARALLEL_CHUNK_ROWS, QrAccumulator,
    QrFactor,
};
pub use report::render_tables;
pub use solver::{Diagnostic, SCALE_RATIO_LIMIT, Solution, Solver, TargetSolution, check_target};
pub use table::{Table, to_csv_string, write_csv_header, write_csv_rows};
pub use term::{MAX_POWER, Term};
