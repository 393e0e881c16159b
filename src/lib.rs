//! # sins — sparse identification of nonlinear statics
//!
//! A toolkit that corrects a cheap camera's 6-DoF pose estimates with a sparse static model
//! `Y = Ψ(X)·Φ` learned against a laser tracker's ground truth, after the paper *Improved
//! Vision Based Pose Estimation for Industrial Robots via Sparse Regression*. The crates:
//! - [`core`] (`sins-core`): datasets, the sparse model, library and solver traits, metrics,
//!   time-series evaluation and the paper's tables;
//! - [`library`] (`sins-library`): candidate libraries such as the paper's 28-term polynomial;
//! - [`solvers`] (`sins-solvers`): STLSQ, OLS/ridge, LASSO, paths, model selection, and
//!   Levenberg–Marquardt;
//! - [`vision`] (`pose-vision`): pose conventions, camera model, camera target, PnP;
//! - [`experiment`]: the paper's experiment simulated from the markers' image corners up, as a
//!   data set;
//! - [`compare`]: model variants against the paper's 28 × 6 baseline on one split;
//! - [`paper`] and [`report`]: the paper's published tables, and the reproduction report.
//!
//! ```
//! use sins::prelude::*;
//!
//! let data = sins::experiment::paper_dataset(2_000, 1).unwrap();
//! let model = SparseModel::fit(&data, &Polynomial::default(), &Stlsq::new(0.001).unwrap()).unwrap();
//! assert_eq!(model.terms().len(), 28);
//! let corrected = model.predict(data.inputs()).unwrap();
//! assert_eq!(corrected.dim(), (2_000, 6));
//! ```

pub use pose_vision as vision;
pub use sins_core as core;
pub use sins_library as library;
pub use sins_solvers as solvers;

pub mod compare;
pub mod experiment;
pub mod paper;
pub mod report;

/// The names most programs need.
pub mod prelude {
    pub use sins_core::{
        CoreError, Dataset, ErrorStats, Library, Solver, SparseModel, Table, evaluate_splits,
        render_tables,
    };
    pub use sins_library::Polynomial;
    pub use sins_solvers::{Ols, Stlsq};
}
