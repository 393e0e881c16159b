//! Data files read in chunks of rows, never whole, so that a fit or a prediction on a file of
//! any size runs in memory bounded by the chunk size.
//!
//! A [`DataStream`] is a CSV or `.npy` file (or a `.npz` archive, read whole: its members are
//! compressed) opened with its columns checked; [`DataStream::for_each`] reads a range of its
//! rows a chunk at a time, on a reader thread (CSV chunks parsed in parallel on rayon's pool),
//! and hands the chunks, in file order, to the caller. [`fit`] builds the normal equations of
//! the training rows from those chunks and gives the same model as
//! [`SparseModel::fit_with`](crate::SparseModel::fit_with) on the rows read into memory.
//!
//! Streaming is meant for files from [`AUTO_STREAM_BYTES`] on; smaller ones are as well read
//! whole.

mod evaluate;
mod fit;
mod pass;
mod prefix;
mod source;

pub use evaluate::{Stage, evaluate_splits, validate_models};
pub use fit::{ChunkSink, StreamedFit, TrainRows, fit, model_from_sums};
pub use pass::{Factor, Order, Sums};
pub use prefix::{Prefixes, prefix_sums, prefix_sums_of_each};
pub use source::{DataStream, Rows};

/// Data files from this size on (bytes, the inputs' and targets' files together) are read in
/// chunks by the command line unless told otherwise: 256 MiB, about 10⁶ rows of 12 columns of
/// CSV, where reading whole starts to cost more memory than the fit.
pub const AUTO_STREAM_BYTES: u64 = 256 << 20;

/// Rows per chunk: large enough (≈ 6 MB of 12 columns) that each chunk's parse keeps a core
/// busy. The sums do not depend on it: a [`GramAccumulator`](crate::GramAccumulator) sums the
/// same rows to the same bits however they are cut into pushes.
pub const CHUNK_ROWS: usize = 64 * 1024;
