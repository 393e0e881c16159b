//! Where the data are and which columns play which part (`--data`, `--inputs`, `--targets`, …).

use std::path::PathBuf;

use clap::Args;
use sins_core::angles::AngleColumns;
use sins_core::io::NamedPath;
use sins_core::{CoreError, Dataset};

use super::CliError;

/// Where the data are and which columns play which part.
#[derive(Args, Debug, Clone)]
pub struct DataArgs {
    /// The data: a CSV file with a header row naming the columns; a NumPy `.npz` archive of
    /// one array per column, named by its key; or a `.npy` matrix whose columns are the
    /// --inputs then the --targets, in order (or the inputs alone, with --targets-data).
    #[arg(long, value_name = "FILE.csv|.npz|.npy")]
    pub data: PathBuf,
    /// With a `.npy` --data of the inputs: a second `.npy` matrix of the targets, one column
    /// per --targets name, in order, row for row with the inputs.
    #[arg(long, value_name = "Y.npy")]
    pub targets_data: Option<PathBuf>,
    /// Input columns (the camera's estimate), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "a,b,…")]
    pub inputs: Vec<String>,
    /// Target columns (the ground truth), comma-separated, in order.
    #[arg(long, value_delimiter = ',', required = true, value_name = "c,d,…")]
    pub targets: Vec<String>,
    /// Angle columns (degrees) among the inputs and targets, comma-separated, or `none`.
    /// Default: every column with a name part roll, pitch, yaw, rx, ry or rz (parts split at
    /// non-alphanumerics: x_roll, y_rz). Angles are unwrapped about the training rows'
    /// circular mean, predictions wrapped to (−180°, 180°], errors wrapped; pitch columns (by
    /// name: pitch, ry) are checked for gimbal lock.
    #[arg(long, value_delimiter = ',', value_name = "COLS|none")]
    pub angles: Option<Vec<String>>,
    /// Read the data in chunks of rows instead of whole, in memory bounded by the chunk size
    /// (64 Ki rows) whatever the file's size; the results are the same. fit, predict, cv,
    /// path, select and compare stream data files of 256 MiB and more without being told (cv,
    /// path, select and compare make a pass to count the rows, one for the training sums and
    /// one for the validation errors; select one more to refit, compare one more to score its
    /// cross-validated variants' folds). A `.npz` archive streams too, each column's member
    /// read (stored) or decompressed (deflated) a chunk at a time.
    #[arg(long)]
    pub stream: bool,
    /// Read the data whole even from 256 MiB on (memory for every row: several times the
    /// file's size), e.g. so that a fit on an ill-conditioned library can fall back on a QR of
    /// Ψ, which needs the rows.
    #[arg(long, conflicts_with = "stream")]
    pub no_stream: bool,
}

impl DataArgs {
    /// Reads the file, takes the named columns and marks the angle columns.
    ///
    /// # Errors
    /// The data's own errors.
    pub fn load(&self) -> Result<Dataset, CliError> {
        self.warn_of_shared_columns();
        let angles = self.angle_columns()?;
        let data = Dataset::read(
            &self.data,
            self.targets_data.as_deref(),
            &trimmed(&self.inputs),
            &trimmed(&self.targets),
        )
        .map_err(data_error)?;
        data.with_angles(&angles).map_err(data_error)
    }

    /// Whether to read the data in chunks: `--stream`, or data files of
    /// [`sins_core::stream::AUTO_STREAM_BYTES`] and more.
    pub fn streams(&self) -> bool {
        self.stream
            || (!self.no_stream
                && crate::cli::stream::is_large(&self.data, self.targets_data.as_deref()))
    }

    /// Opens the file for reading in chunks, its columns checked (as [`DataArgs::load`] checks
    /// them).
    pub fn open_stream(&self) -> Result<sins_core::stream::DataStream, CliError> {
        self.warn_of_shared_columns();
        sins_core::stream::DataStream::open(
            &self.data,
            self.targets_data.as_deref(),
            &trimmed(&self.inputs),
            &trimmed(&self.targets),
            &self.angle_columns()?,
        )
        .map_err(data_error)
    }

    /// Warns of a column named both in --inputs and in --targets (of one file): a model may
    /// then copy the target from its input instead of learning anything.
    fn warn_of_shared_columns(&self) {
        if self.targets_data.is_some() {
            return;
        }
        let inputs = trimmed(&self.inputs);
        for target in trimmed(&self.targets) {
            if inputs.contains(&target) {
                eprintln!(
                    "warning: the column {target} is both an input and a target (--inputs and \
                     --targets): the model can copy it instead of learning from the others"
                );
            }
        }
    }

    /// The `--angles` declaration: by name when absent.
    ///
    /// # Errors
    /// `none` listed with columns, or an empty column name.
    pub fn angle_columns(&self) -> Result<AngleColumns, CliError> {
        let Some(names) = &self.angles else {
            return Ok(AngleColumns::ByName);
        };
        let names = trimmed(names);
        match names.as_slice() {
            [none] if none == "none" => Ok(AngleColumns::None),
            _ if names.iter().any(|n| n == "none") => Err(CliError::Invalid(
                "--angles none means no angle columns and cannot be listed with columns".into(),
            )),
            _ if names.iter().any(String::is_empty) => Err(CliError::Invalid(
                "--angles has an empty column name; give column names separated by commas, \
                 or none"
                    .into(),
            )),
            _ => Ok(AngleColumns::Named(names)),
        }
    }

    /// The input names as given, trimmed.
    pub fn input_names(&self) -> Vec<String> {
        trimmed(&self.inputs)
    }

    /// The --targets names, trimmed.
    pub fn target_names(&self) -> Vec<String> {
        trimmed(&self.targets)
    }

    /// The data file as an input that no output may overwrite.
    fn input(&self) -> NamedPath<'_> {
        NamedPath::new("--data", &self.data)
    }

    /// Every data file (--data, and --targets-data when given) as inputs that no output may
    /// overwrite.
    pub fn inputs(&self) -> Vec<NamedPath<'_>> {
        let mut files = vec![self.input()];
        files.extend(
            self.targets_data
                .as_deref()
                .map(|t| NamedPath::new("--targets-data", t)),
        );
        files
    }
}

/// A data file's error in the CLI's words: the options named as flags.
fn data_error(e: CoreError) -> CliError {
    match e {
        CoreError::InvalidParameter {
            name: "targets_file",
            expected,
            ..
        } => CliError::Invalid(format!("--targets-data: {expected}")),
        CoreError::UnknownAngleColumn { column, available } => CliError::Invalid(format!(
            "--angles {column}: not one of the --inputs or --targets ({available})"
        )),
        e => e.into(),
    }
}

pub(super) fn trimmed(names: &[String]) -> Vec<String> {
    names.iter().map(|s| s.trim().to_owned()).collect()
}
