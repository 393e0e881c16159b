//! Options shared by the subcommands that read data and fit models, and the helpers every
//! subcommand uses to check its numbers, write its files and print.

mod data;
mod diagnostics;
mod messages;
mod model;
mod output;

pub use data::DataArgs;
pub use diagnostics::{
    print_angle_diagnostics, print_angle_summary, print_diagnostic_summary, print_diagnostics,
    removes_every_term,
};
pub use messages::{cli_words, vision_flags, with_rows_advice};
pub use model::{
    ColumnArgs, FormArgs, LibraryArgs, MAX_ITER_LIMIT, ModelArgs, parse_pairs, warn_of_unlike_pairs,
};
pub use output::{Outputs, check_paths, check_paths_making, say, say_beside, to_json};

use std::ops::RangeInclusive;

use clap::Args;
use sins_core::CoreError;

use super::CliError;

/// An integer as typed on the command line. Wide and signed, so that `-5` or
/// `18446744073709551616` reach [`count`] and get a message naming the option and its range,
/// instead of clap's "unexpected argument" or an allocation that aborts.
pub type IntArg = i128;

/// Checks an integer option against its stated range and converts it.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming `option` and the range.
pub fn count(
    option: &'static str,
    value: IntArg,
    range: RangeInclusive<u64>,
) -> Result<usize, CliError> {
    let fits = u64::try_from(value).is_ok_and(|v| range.contains(&v));
    match usize::try_from(value) {
        Ok(v) if fits => Ok(v),
        _ => Err(CoreError::invalid(
            option,
            value,
            format!(
                "must be an integer from {} to {}",
                range.start(),
                range.end()
            ),
        )
        .into()),
    }
}

/// `--decimate N` of `sins detect` and `sins pose`.
#[derive(Args, Debug, Clone)]
pub struct DecimateArg {
    /// Threshold and trace contours on the image shrunk by this factor (1 to 8; 1 is OpenCV's
    /// detector), reading bits and corners at full resolution.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    pub decimate: IntArg,
}

impl DecimateArg {
    /// The factor, checked.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `--decimate` outside 1 to 8.
    pub fn factor(&self) -> Result<usize, CliError> {
        count("--decimate", self.decimate, 1..=8)
    }
}
