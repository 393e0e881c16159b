//! The reproduction report: the paper's Tables 1–4 and Figures 4–5 with ours beside them.
//!
//! [`markdown`] renders the tables, [`figures`] draws the time series; `sins reproduce` puts
//! them together with the data set and the scenario into one directory.

pub mod figures;
pub mod markdown;
