//! The `sins` command line: one module per subcommand.

use std::path::PathBuf;

/// Everything a subcommand can fail with. Each message names what is wrong and how to fix it.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The library's message, with its parameter names as this CLI's flags.
    #[error("{}", common::cli_words(&.0.to_string()))]
    Core(#[from] sins_core::CoreError),
    #[error("{}", common::cli_words(&.0.to_string()))]
    Vision(#[from] pose_vision::VisionError),
    #[error("{path} is not valid JSON for this command: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

pub mod common;
pub mod compare;
pub mod cv;
pub mod detect;
pub mod experiment;
pub mod fit;
pub mod image_file;
pub mod marker;
pub mod path;
pub mod pnp;
pub mod pose;
pub mod pose_correction;
pub mod predict;
pub mod render;
pub mod reproduce;
pub mod select;
pub mod simulate;
pub mod stream;
pub mod target;
