//! The error type of `sins-core`.

use std::path::PathBuf;

/// Everything the core can fail with. Each message names the file, row or column at fault and,
/// where it helps, how to fix it. Parameters are named by their field names in backticks
/// (`` `threshold` ``), so that a front end can show its own names for them.
///
/// New failures are added as the toolkit grows, hence `#[non_exhaustive]`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A CSV file is malformed (ragged rows, bad encoding, no header).
    #[error("{path}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line number where known.
        message: String,
    },
    /// A NumPy `.npy` or `.npz` file cannot be used (not an array, wrong type or shape,
    /// truncated).
    #[error("{path}: {message}")]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A cell of a CSV file is not a finite number.
    #[error("{path}, line {line}, column \"{column}\": {problem}")]
    BadCell {
        /// The file.
        path: PathBuf,
        /// 1-based line number in the file (the header is line 1).
        line: u64,
        /// The column's name.
        column: String,
        /// What is wrong with the cell.
        problem: String,
    },
    /// A requested column is not in the data.
    #[error("column \"{column}\" not found in {source_name}; its columns are: {available}")]
    MissingColumn {
        /// The requested column.
        column: String,
        /// Where it was looked for (a file name or "the data").
        source_name: String,
        /// The available columns, comma-separated.
        available: String,
    },
    /// A column declared an angle is neither an input nor a target.
    #[error(
        "angles: column \"{column}\" is neither an input nor a target; angle columns are \
         chosen among: {available}"
    )]
    UnknownAngleColumn {
        /// The declared column.
        column: String,
        /// The inputs and targets, comma-separated.
        available: String,
    },
    /// A column name appears twice.
    #[error("column \"{column}\" appears more than once in {source_name}; names must be unique")]
    DuplicateColumn {
        /// The repeated name.
        column: String,
        /// Where (a file name, or "--inputs"/"--targets").
        source_name: String,
    },
    /// Array shapes do not fit together.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// A value in an in-memory array is NaN or infinite.
    #[error("{what}: row {row}, column \"{column}\" is {value}, but all values must be finite")]
    NonFinite {
        /// Which array (inputs, targets).
        what: &'static str,
        /// 0-based row index.
        row: usize,
        /// The column's name.
        column: String,
        /// The offending value.
        value: f64,
    },
    /// A model's prediction is NaN or infinite: an input far outside the range the model was
    /// fitted on, or a term that overflows.
    #[error(
        "the prediction of \"{target}\" for {location} is {value}: {cause}; check that the \
         inputs are in the units and range the model was fitted on"
    )]
    NonFinitePrediction {
        /// The row, as the caller can name it (`data row 7`, `data.csv line 9`).
        location: String,
        /// The target.
        target: String,
        /// The prediction.
        value: f64,
        /// The first term that is not finite, or the sum that overflowed.
        cause: String,
    },
    /// The data hold no rows.
    #[error("{0} holds no data rows")]
    Empty(String),
    /// Too few rows to determine the model.
    #[error(
        "{n_rows} training rows are fewer than the {n_terms} library terms: the least-squares \
         problem is underdetermined; train on more rows or use a smaller library (a lower \
         `degree`)"
    )]
    TooFewRows {
        /// Training rows.
        n_rows: usize,
        /// Library terms.
        n_terms: usize,
    },
    /// A library too wide for this machine's memory: its normal equations would not fit.
    #[error(
        "the library's {n_terms} terms need about {needed_gb:.1} GB for the normal equations \
         ({copies} copies of a {width} × {width} matrix while they are summed and solved), more \
         than the {available_gb:.1} GB this machine has available; use a smaller library (a \
         lower `degree`, fewer inputs in a product)"
    )]
    TooWide {
        /// Library terms.
        n_terms: usize,
        /// Columns of `[Ψ | Y | 1]`.
        width: usize,
        /// Copies of the square sums held at once.
        copies: u64,
        /// Memory needed, GB (10⁹ bytes).
        needed_gb: f64,
        /// Memory available, GB.
        available_gb: f64,
    },
    /// A parameter is out of its range.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParameter {
        /// The parameter's field name (`threshold`, `n_points`).
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// A model file is corrupt, of another format or version, or inconsistent.
    #[error("{path}: {message}")]
    BadModel {
        /// The model file (or `<memory>`).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A term name that no term of the library has.
    #[error(
        "`{parameter}`: no term of the library is named \"{name}\"; the nearest names are: \
         {nearest}"
    )]
    UnknownTerm {
        /// The parameter the name was given for (e.g. `keep`).
        parameter: &'static str,
        /// The name given.
        name: String,
        /// The nearest term names, comma-separated.
        nearest: String,
    },
    /// Targets cannot be paired with inputs as asked (the residual form and the uncorrected
    /// baseline pair each target with the input that estimates it): a name that is not a target
    /// or an input, a target paired twice or not at all, or more targets than inputs to pair by
    /// position. The CLI reports it under `--pairs`.
    #[error("pairs: {problem}")]
    BadPairs {
        /// What is wrong, naming the column.
        problem: String,
    },
    /// A numerical kernel failed in a way no fallback could mend.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// `Result` with [`CoreError`].
pub type Result<T, E = CoreError> = std::result::Result<T, E>;

impl CoreError {
    /// Shorthand for [`CoreError::InvalidParameter`].
    pub fn invalid(name: &'static str, value: impl ToString, expected: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name,
            value: crate::numbers::brief_text(value.to_string()),
            expected: expected.into(),
        }
    }
}
