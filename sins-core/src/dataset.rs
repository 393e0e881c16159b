//! Validated training data: named input and target columns.

use std::ops::Range;
use std::path::Path;

use ndarray::{Array2, ArrayView2, ShapeBuilder, s};

use crate::angles::{AngleColumns, resolve};
use crate::error::{CoreError, Result};
use crate::table::Table;

/// The kinds of data file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DataFormat {
    /// Comma-separated text with a header row (any extension but the two below).
    Csv,
    /// A NumPy `.npy` matrix.
    Npy,
    /// A NumPy `.npz` archive of one array per column.
    Npz,
}

impl DataFormat {
    /// The format of `path` by its extension (case ignored): `.npy`, `.npz`, else CSV.
    pub fn of(path: &Path) -> Self {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext.eq_ignore_ascii_case("npy") {
            Self::Npy
        } else if ext.eq_ignore_ascii_case("npz") {
            Self::Npz
        } else {
            Self::Csv
        }
    }
}

/// Inputs `X` (m × n) and targets `Y` (m × k) with unique column names, all values finite.
///
/// Rows are samples in time order; nothing in the toolkit ever shuffles them. Both matrices are
/// stored column-major, the layout the numerical kernels read fastest.
///
/// A dataset also knows which of its columns are angles in degrees ([`Dataset::with_angles`];
/// none unless declared): a fit unwraps them about their circular means, predictions wrap them
/// back and errors on them are wrapped (see [`crate::angles`]).
///
/// ```
/// use ndarray::array;
/// use sins_core::Dataset;
/// let d = Dataset::new(
///     array![[1.0], [2.0], [3.0]],
///     array![[2.1], [3.9], [6.0]],
///     vec!["x".into()],
///     vec!["y".into()],
/// )
/// .unwrap();
/// assert_eq!(d.n_rows(), 3);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    inputs: Array2<f64>,
    targets: Array2<f64>,
    input_names: Vec<String>,
    target_names: Vec<String>,
    input_angles: Vec<bool>,
    target_angles: Vec<bool>,
}

impl Dataset {
    /// Builds a dataset, checking shapes, names and values.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the row counts differ or a name list does not match its
    /// matrix or a matrix has no columns, [`CoreError::Empty`] for zero rows,
    /// [`CoreError::DuplicateColumn`] for a repeated name, [`CoreError::NonFinite`] for a NaN or
    /// infinite value.
    pub fn new(
        inputs: Array2<f64>,
        targets: Array2<f64>,
        input_names: Vec<String>,
        target_names: Vec<String>,
    ) -> Result<Self> {
        if inputs.nrows() != targets.nrows() {
            return Err(CoreError::Shape(format!(
                "inputs have {} rows but targets have {}",
                inputs.nrows(),
                targets.nrows()
            )));
        }
        if inputs.nrows() == 0 {
            return Err(CoreError::Empty("the dataset".into()));
        }
        check_names(&input_names, inputs.ncols(), "inputs")?;
        check_names(&target_names, targets.ncols(), "targets")?;
        check_finite(inputs.view(), &input_names, "inputs")?;
        check_finite(targets.view(), &target_names, "targets")?;
        Ok(Self {
            inputs: to_column_major(inputs),
            targets: to_column_major(targets),
            input_angles: vec![false; input_names.len()],
            target_angles: vec![false; target_names.len()],
            input_names,
            target_names,
        })
    }

    /// The dataset with the angle columns `angles` declares (replacing any declared before).
    ///
    /// ```
    /// use ndarray::array;
    /// use sins_core::Dataset;
    /// use sins_core::angles::AngleColumns;
    /// let d = Dataset::new(
    ///     array![[1.0, 179.0]],
    ///     array![[-179.0]],
    ///     vec!["x_tx".into(), "x_roll".into()],
    ///     vec!["y_roll".into()],
    /// )
    /// .unwrap()
    /// .with_angles(&AngleColumns::ByName)
    /// .unwrap();
    /// assert_eq!(d.input_angles(), [false, true]);
    /// assert_eq!(d.target_angles(), [true]);
    /// ```
    ///
    /// # Errors
    /// [`CoreError::UnknownAngleColumn`] when a named column is neither an input nor a target.
    pub fn with_angles(mut self, angles: &AngleColumns) -> Result<Self> {
        (self.input_angles, self.target_angles) =
            resolve(angles, &self.input_names, &self.target_names)?;
        Ok(self)
    }

    /// Which inputs are angles, one flag per input column.
    pub fn input_angles(&self) -> &[bool] {
        &self.input_angles
    }

    /// Which targets are angles, one flag per target column.
    pub fn target_angles(&self) -> &[bool] {
        &self.target_angles
    }

    /// Whether any column is an angle.
    pub fn has_angles(&self) -> bool {
        self.input_angles
            .iter()
            .chain(&self.target_angles)
            .any(|&a| a)
    }

    /// Checks that `range` is a non-empty range of this dataset's rows.
    ///
    /// # Errors
    /// [`CoreError::Shape`] naming the range and the number of rows.
    pub(crate) fn check_rows(&self, range: &Range<usize>) -> Result<()> {
        if range.start >= range.end || range.end > self.n_rows() {
            return Err(CoreError::Shape(format!(
                "row range {}..{} is empty or outside the {} rows of the dataset",
                range.start,
                range.end,
                self.n_rows()
            )));
        }
        Ok(())
    }

    /// The angle columns as a declaration: exactly the inputs and targets flagged as angles.
    pub fn angle_columns(&self) -> AngleColumns {
        let flagged = |names: &[String], flags: &[bool]| {
            names
                .iter()
                .zip(flags)
                .filter(|(_, a)| **a)
                .map(|(n, _)| n.clone())
                .collect::<Vec<_>>()
        };
        let mut names = flagged(&self.input_names, &self.input_angles);
        names.extend(flagged(&self.target_names, &self.target_angles));
        AngleColumns::Named(names)
    }

    /// The same columns, names and angle flags with other values of the same shapes.
    pub(crate) fn with_values(&self, inputs: Array2<f64>, targets: Array2<f64>) -> Self {
        Self {
            inputs: to_column_major(inputs),
            targets: to_column_major(targets),
            input_names: self.input_names.clone(),
            target_names: self.target_names.clone(),
            input_angles: self.input_angles.clone(),
            target_angles: self.target_angles.clone(),
        }
    }

    /// Takes the named columns of a CSV table as inputs and targets.
    ///
    /// # Errors
    /// As [`Table::columns`] and [`Dataset::new`].
    pub fn from_table(table: &Table, inputs: &[String], targets: &[String]) -> Result<Self> {
        let x = table.columns(inputs)?;
        let y = table.columns(targets)?;
        Self::new(x, y, inputs.to_vec(), targets.to_vec())
    }

    /// Reads a CSV file and takes the named columns (see [`Dataset::from_table`]).
    ///
    /// # Errors
    /// As [`Table::read`] and [`Dataset::from_table`].
    pub fn from_csv(path: impl AsRef<Path>, inputs: &[String], targets: &[String]) -> Result<Self> {
        Self::from_table(&Table::read(path)?, inputs, targets)
    }

    /// Reads the named columns of a data file by its extension: `.npz` (one array per column,
    /// named by its key), `.npy` (a matrix whose columns are `inputs` then `targets`, or, with
    /// `targets_file`, the inputs alone beside a second `.npy` of the targets), anything else
    /// as CSV.
    ///
    /// # Errors
    /// As [`Dataset::from_csv`], [`Dataset::from_npz`] and [`Dataset::from_npy`];
    /// [`CoreError::InvalidParameter`] naming `targets_file` when it is given for a file that
    /// is not `.npy`.
    pub fn read(
        path: impl AsRef<Path>,
        targets_file: Option<&Path>,
        inputs: &[String],
        targets: &[String],
    ) -> Result<Self> {
        let path = path.as_ref();
        match (DataFormat::of(path), targets_file) {
            (DataFormat::Npy, _) => Self::from_npy(path, targets_file, inputs, targets),
            (_, Some(t)) => Err(CoreError::invalid(
                "targets_file",
                t.display(),
                "a separate targets file goes with a .npy file of inputs; a CSV or .npz file \
                 holds the targets as its columns",
            )),
            (DataFormat::Npz, None) => Self::from_npz(path, inputs, targets),
            (DataFormat::Csv, None) => Self::from_csv(path, inputs, targets),
        }
    }

    /// The named columns of a `.npz` archive of one array per column.
    ///
    /// # Errors
    /// As [`crate::npy::NpzColumns`] and [`Dataset::new`].
    pub fn from_npz(path: impl AsRef<Path>, inputs: &[String], targets: &[String]) -> Result<Self> {
        let path = path.as_ref();
        let mut archive = crate::npy::NpzColumns::open(path)?;
        let x = archive.columns(inputs)?;
        let y = archive.columns(targets)?;
        check_finite(x.view(), inputs, "inputs").map_err(|e| located_in(e, path, 0))?;
        check_finite(y.view(), targets, "targets").map_err(|e| located_in(e, path, 0))?;
        Self::new(x, y, inputs.to_vec(), targets.to_vec())
    }

    /// A `.npy` matrix whose columns are `inputs` then `targets`; or, with `targets_file`, the
    /// inputs' matrix and the targets' in a second `.npy` file.
    ///
    /// # Errors
    /// As [`crate::npy::read_matrix`] and [`Dataset::new`]; [`CoreError::Npy`] when a matrix
    /// has another number of columns than the names given for it.
    pub fn from_npy(
        path: impl AsRef<Path>,
        targets_file: Option<&Path>,
        inputs: &[String],
        targets: &[String],
    ) -> Result<Self> {
        let path = path.as_ref();
        let columns = |file: &Path, m: &Array2<f64>, names: &str, n: usize| {
            npy_columns(file, m.ncols(), names, n)
        };
        let x = crate::npy::read_matrix(path)?;
        let (x, y) = match targets_file {
            Some(t) => {
                let y = crate::npy::read_matrix(t)?;
                columns(path, &x, "the inputs", inputs.len())?;
                columns(t, &y, "the targets", targets.len())?;
                (x, y)
            }
            None => {
                columns(
                    path,
                    &x,
                    "the inputs then the targets",
                    inputs.len() + targets.len(),
                )?;
                let y = x.slice(s![.., inputs.len()..]).to_owned();
                (x.slice_move(s![.., ..inputs.len()]).to_owned(), y)
            }
        };
        check_finite(x.view(), inputs, "inputs").map_err(|e| located_in(e, path, 0))?;
        let y_file = targets_file.unwrap_or(path);
        check_finite(y.view(), targets, "targets").map_err(|e| located_in(e, y_file, 0))?;
        Self::new(x, y, inputs.to_vec(), targets.to_vec())
    }

    /// Number of samples.
    pub fn n_rows(&self) -> usize {
        self.inputs.nrows()
    }

    /// Number of input columns.
    pub fn n_inputs(&self) -> usize {
        self.inputs.ncols()
    }

    /// Number of target columns.
    pub fn n_targets(&self) -> usize {
        self.targets.ncols()
    }

    /// The inputs `X`, m × n.
    pub fn inputs(&self) -> ArrayView2<'_, f64> {
        self.inputs.view()
    }

    /// The targets `Y`, m × k.
    pub fn targets(&self) -> ArrayView2<'_, f64> {
        self.targets.view()
    }

    /// The input column names.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// The target column names.
    pub fn target_names(&self) -> &[String] {
        &self.target_names
    }

    /// The dataset as CSV text: a header, then the input columns followed by the target
    /// columns, numbers in their shortest exact form.
    ///
    /// # Errors
    /// Only if the CSV writer fails.
    pub fn to_csv_string(&self) -> Result<String> {
        let headers: Vec<String> = self
            .input_names
            .iter()
            .chain(&self.target_names)
            .cloned()
            .collect();
        let both = ndarray::concatenate(ndarray::Axis(1), &[self.inputs(), self.targets()])
            .map_err(|e| CoreError::Shape(e.to_string()))?;
        crate::table::to_csv_string(&headers, both.view())
    }

    /// A copy of the rows in `range` (time order kept).
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the range is empty or reaches past the last row.
    pub fn rows(&self, range: Range<usize>) -> Result<Self> {
        self.check_rows(&range)?;
        Ok(self.with_values(
            self.inputs.slice(s![range.clone(), ..]).to_owned(),
            self.targets.slice(s![range, ..]).to_owned(),
        ))
    }
}

/// Checks one name per column, each non-empty and unique (a set, so a file with 10⁵ columns
/// is checked in linear time).
pub(crate) fn check_names(names: &[String], ncols: usize, what: &str) -> Result<()> {
    if ncols == 0 {
        return Err(CoreError::Shape(format!(
            "there are no {what}; name at least one column"
        )));
    }
    if names.len() != ncols {
        return Err(CoreError::Shape(format!(
            "{} {what} names for {ncols} {what} columns",
            names.len()
        )));
    }
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() {
            return Err(CoreError::invalid(
                "column name",
                "\"\"",
                format!("{what} column {} needs a non-empty name", i + 1),
            ));
        }
        if !seen.insert(n.as_str()) {
            return Err(CoreError::DuplicateColumn {
                column: n.clone(),
                source_name: format!("the {what}"),
            });
        }
    }
    Ok(())
}

/// Checks that the `.npy` matrix of `file`, of `found` columns, has the `n` columns named for it
/// (`names` says which they are, for the message).
///
/// # Errors
/// [`CoreError::Npy`] naming the file and both counts.
pub(crate) fn npy_columns(file: &Path, found: usize, names: &str, n: usize) -> Result<()> {
    if found == n {
        return Ok(());
    }
    Err(CoreError::Npy {
        path: file.to_path_buf(),
        message: format!(
            "its matrix has {found} columns but {n} are named ({names}); name one column per \
             matrix column, in order"
        ),
    })
}

/// A value that is not finite (from [`check_finite`]) named in the NumPy file it came from, its
/// row counted from 0 as NumPy counts it (`first_row` the file row of the checked block's first);
/// other errors unchanged.
pub(crate) fn located_in(e: CoreError, file: &Path, first_row: usize) -> CoreError {
    match e {
        CoreError::NonFinite {
            column, value, row, ..
        } => CoreError::Npy {
            path: file.to_path_buf(),
            message: format!(
                "row {} (counting from 0) of column \"{column}\" is {value}; every value must \
                 be a finite number",
                first_row + row
            ),
        },
        e => e,
    }
}

/// Checks every value of `m` is finite, naming the first offender.
pub(crate) fn check_finite(
    m: ArrayView2<'_, f64>,
    names: &[String],
    what: &'static str,
) -> Result<()> {
    for (j, col) in m.columns().into_iter().enumerate() {
        if let Some((row, &value)) = col.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CoreError::NonFinite {
                what,
                row,
                column: names.get(j).cloned().unwrap_or_else(|| format!("#{j}")),
                value,
            });
        }
    }
    Ok(())
}

/// Returns `m` in column-major (Fortran) layout, copying only when it is not already.
pub fn to_column_major(m: Array2<f64>) -> Array2<f64> {
    if m.t().is_standard_layout() {
        m
    } else {
        let mut out = Array2::zeros(m.dim().f());
        out.assign(&m);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn n(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn validates_shapes_names_and_values() {
        let ok = Dataset::new(array![[1.0, 2.0]], array![[3.0]], n(&["a", "b"]), n(&["y"]));
        assert!(ok.is_ok());
        assert!(matches!(
            Dataset::new(array![[1.0], [2.0]], array![[3.0]], n(&["a"]), n(&["y"])),
            Err(CoreError::Shape(_))
        ));
        assert!(matches!(
            Dataset::new(array![[1.0, 2.0]], array![[3.0]], n(&["a", "a"]), n(&["y"])),
            Err(CoreError::DuplicateColumn { .. })
        ));
        let e = Dataset::new(
            array![[1.0, f64::NAN]],
            array![[3.0]],
            n(&["a", "b"]),
            n(&["y"]),
        )
        .unwrap_err();
        assert!(e.to_string().contains("\"b\""), "{e}");
        assert!(matches!(
            Dataset::new(
                Array2::zeros((0, 1)),
                Array2::zeros((0, 1)),
                n(&["a"]),
                n(&["y"])
            ),
            Err(CoreError::Empty(_))
        ));
    }

    #[test]
    fn storage_is_column_major_and_rows_slice_in_order() {
        let d = Dataset::new(
            array![[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]],
            array![[1.0], [2.0], [3.0]],
            n(&["a", "b"]),
            n(&["y"]),
        )
        .unwrap();
        assert!(d.inputs().t().is_standard_layout());
        let tail = d.rows(1..3).unwrap();
        assert_eq!(tail.inputs(), array![[2.0, 20.0], [3.0, 30.0]]);
        assert!(d.rows(2..2).is_err() && d.rows(0..4).is_err());
    }
}
