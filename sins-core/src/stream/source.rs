//! [`DataStream`]: a data file's rows, a chunk at a time.

use std::ops::{ControlFlow, Range};
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use ndarray::{Array2, ArrayView2, ShapeBuilder, s};

use super::CHUNK_ROWS;
use crate::angles::AngleColumns;
use crate::csv_source::{Chunk, CsvSource};
use crate::dataset::{DataFormat, check_finite, check_names, npy_columns};
use crate::error::{CoreError, Result};
use crate::npy::{NpyRows, NpzRows};

/// Where the rows come from.
#[derive(Debug)]
enum Origin {
    Csv(CsvSource),
    /// A `.npy` matrix of the inputs then the targets, or of the inputs beside one of the
    /// targets.
    Npy {
        x: NpyRows,
        y: Option<NpyRows>,
        y_path: Option<PathBuf>,
    },
    /// A `.npz` archive of columns: the inputs then the targets.
    Npz(NpzRows),
}

/// A data file opened for reading in chunks, with its input and target columns checked.
#[derive(Debug)]
pub struct DataStream {
    path: PathBuf,
    origin: Origin,
    inputs: Vec<String>,
    targets: Vec<String>,
    input_angles: Vec<bool>,
    target_angles: Vec<bool>,
}

impl DataStream {
    /// Opens `path` (by extension, as [`Dataset::read`](crate::Dataset::read); `targets_file` a second `.npy` of the
    /// targets) for the columns `inputs` and `targets`, with `angles` marking the angle columns.
    /// `targets` may be empty, to read the inputs alone (a prediction's). A CSV file's header and
    /// a `.npy` file's shape are checked here; the values as they are read.
    ///
    /// # Errors
    /// As [`Dataset::read`](crate::Dataset::read) and [`Dataset::with_angles`](crate::Dataset::with_angles), for what can be known before the
    /// rows are read.
    pub fn open(
        path: &Path,
        targets_file: Option<&Path>,
        inputs: &[String],
        targets: &[String],
        angles: &AngleColumns,
    ) -> Result<Self> {
        check_names(inputs, inputs.len(), "inputs")?;
        if !targets.is_empty() {
            check_names(targets, targets.len(), "targets")?;
        }
        let origin = match (DataFormat::of(path), targets_file) {
            (DataFormat::Npy, t) => {
                let x = NpyRows::open(path)?;
                let y = t.map(NpyRows::open).transpose()?;
                match (&y, t) {
                    (Some(y), Some(t)) => {
                        npy_columns(path, x.n_cols(), "the inputs", inputs.len())?;
                        npy_columns(t, y.n_cols(), "the targets", targets.len())?;
                        if y.n_rows() != x.n_rows() {
                            return Err(CoreError::Shape(format!(
                                "inputs have {} rows but targets have {}",
                                x.n_rows(),
                                y.n_rows()
                            )));
                        }
                    }
                    _ => {
                        let what = if targets.is_empty() {
                            "the inputs"
                        } else {
                            "the inputs then the targets"
                        };
                        npy_columns(path, x.n_cols(), what, inputs.len() + targets.len())?;
                    }
                }
                Origin::Npy {
                    x,
                    y,
                    y_path: targets_file.map(Path::to_path_buf),
                }
            }
            (_, Some(t)) => {
                return Err(CoreError::invalid(
                    "targets_file",
                    t.display(),
                    "a separate targets file goes with a .npy file of inputs; a CSV or .npz \
                     file holds the targets as its columns",
                ));
            }
            (DataFormat::Npz, None) => {
                Origin::Npz(NpzRows::open(path, &[inputs, targets].concat())?)
            }
            (DataFormat::Csv, None) => {
                let source = CsvSource::open(path)?;
                // The columns are checked now, not when the first chunk is asked for.
                source.chunks_in(&[inputs, targets].concat(), 0..0, 1)?;
                Origin::Csv(source)
            }
        };
        let (input_angles, target_angles) = crate::angles::resolve(angles, inputs, targets)?;
        Ok(Self {
            path: path.to_path_buf(),
            origin,
            inputs: inputs.to_vec(),
            targets: targets.to_vec(),
            input_angles,
            target_angles,
        })
    }

    /// The data file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The input names.
    pub fn input_names(&self) -> &[String] {
        &self.inputs
    }

    /// The target names.
    pub fn target_names(&self) -> &[String] {
        &self.targets
    }

    /// Which inputs are angles.
    pub fn input_angles(&self) -> &[bool] {
        &self.input_angles
    }

    /// Which targets are angles.
    pub fn target_angles(&self) -> &[bool] {
        &self.target_angles
    }

    /// The number of data rows: for a CSV file, one pass that finds where the records end
    /// ([`CsvSource::count_rows`]); known from the header otherwise.
    ///
    /// # Errors
    /// The file cannot be read.
    pub fn count_rows(&self) -> Result<usize> {
        match &self.origin {
            Origin::Csv(source) => source.count_rows(),
            Origin::Npy { x, .. } => Ok(x.n_rows()),
            Origin::Npz(archive) => Ok(archive.n_rows()),
        }
    }

    /// Reads the rows `rows` (a range past the end stops at the last row) in chunks of
    /// `rows_per_chunk` (0 for [`CHUNK_ROWS`]), and calls `each` on every chunk in file order,
    /// then `progress` with the rows read so far, until the rows end or `each` breaks. The
    /// chunks are read and parsed on another thread while `each` works on the previous one; a
    /// few chunks at most are held at once.
    ///
    /// # Errors
    /// The first error of the file (a bad cell, with its line and column) or of `each`;
    /// reading stops there.
    pub fn for_each(
        &self,
        rows: Range<usize>,
        rows_per_chunk: usize,
        progress: &mut dyn FnMut(usize),
        each: &mut dyn FnMut(&Rows) -> Result<ControlFlow<()>>,
    ) -> Result<()> {
        let per_chunk = if rows_per_chunk == 0 {
            CHUNK_ROWS
        } else {
            rows_per_chunk
        };
        std::thread::scope(|scope| {
            let (send, receive) = mpsc::sync_channel::<Result<Rows>>(1);
            scope.spawn(move || {
                let mut sent = |chunk: Result<Rows>| send.send(chunk).is_ok();
                self.produce(rows, per_chunk, &mut sent);
            });
            let mut read = 0;
            for chunk in receive {
                let chunk = chunk?;
                let flow = each(&chunk)?;
                read += chunk.len();
                progress(read);
                if flow.is_break() {
                    break;
                }
            }
            Ok(())
        })
    }

    /// Reads the chunks and hands each to `send`, until the rows end, an error is sent, or
    /// `send` returns `false` (the receiver stopped).
    fn produce(
        &self,
        rows: Range<usize>,
        per_chunk: usize,
        send: &mut dyn FnMut(Result<Rows>) -> bool,
    ) {
        let n_inputs = self.inputs.len();
        match &self.origin {
            Origin::Csv(source) => {
                let names = [self.inputs.as_slice(), &self.targets].concat();
                let chunks = match source.chunks_in(&names, rows, per_chunk) {
                    Ok(chunks) => chunks,
                    Err(e) => {
                        send(Err(e));
                        return;
                    }
                };
                for chunk in chunks {
                    let failed = chunk.is_err();
                    let chunk = chunk.map(|c| Rows {
                        first_row: c.first_row(),
                        n_inputs,
                        values: Values::Csv(c),
                    });
                    if !send(chunk) || failed {
                        return;
                    }
                }
            }
            Origin::Npy { x, y, y_path } => {
                let end = rows.end.min(x.n_rows());
                let mut start = rows.start.min(end);
                while start < end {
                    let stop = (start + per_chunk).min(end);
                    let chunk = self.npy_rows(x, y.as_ref(), y_path.as_deref(), start..stop);
                    let failed = chunk.is_err();
                    if !send(chunk) || failed {
                        return;
                    }
                    start = stop;
                }
            }
            Origin::Npz(archive) => {
                let mut stopped = false;
                let read = archive.for_each_run(rows, per_chunk, &mut |first_row, m| {
                    let chunk = self.checked(m, first_row, None);
                    let failed = chunk.is_err();
                    stopped = !send(chunk) || failed;
                    !stopped
                });
                if let Err(e) = read
                    && !stopped
                {
                    send(Err(e));
                }
            }
        }
    }

    /// Rows `rows` of a `.npy` source, checked finite.
    fn npy_rows(
        &self,
        x: &NpyRows,
        y: Option<&NpyRows>,
        y_path: Option<&Path>,
        rows: Range<usize>,
    ) -> Result<Rows> {
        let n_inputs = self.inputs.len();
        let mut m = x.rows(rows.clone())?;
        if let Some(y) = y {
            let t = y.rows(rows.clone())?;
            let mut both = Array2::zeros((m.nrows(), n_inputs + t.ncols()).f());
            both.slice_mut(s![.., ..n_inputs]).assign(&m);
            both.slice_mut(s![.., n_inputs..]).assign(&t);
            m = both;
        }
        self.checked(m, rows.start, y_path)
    }

    /// The rows `m` (inputs then targets) of a NumPy source, from row `first_row` on, checked
    /// finite; `y_path` the file of the targets when it is not the data file.
    fn checked(&self, m: Array2<f64>, first_row: usize, y_path: Option<&Path>) -> Result<Rows> {
        let n_inputs = self.inputs.len();
        let located = |e: CoreError, file: &Path| crate::dataset::located_in(e, file, first_row);
        check_finite(m.slice(s![.., ..n_inputs]), &self.inputs, "inputs")
            .map_err(|e| located(e, &self.path))?;
        check_finite(m.slice(s![.., n_inputs..]), &self.targets, "targets")
            .map_err(|e| located(e, y_path.unwrap_or(&self.path)))?;
        Ok(Rows {
            first_row,
            n_inputs,
            values: Values::Matrix(m),
        })
    }
}

/// The values of a chunk.
#[derive(Debug)]
enum Values {
    /// A CSV chunk, which knows its rows' lines.
    Csv(Chunk),
    Matrix(Array2<f64>),
}

/// One chunk of a [`DataStream`]: consecutive rows, inputs and targets.
#[derive(Debug)]
pub struct Rows {
    first_row: usize,
    n_inputs: usize,
    values: Values,
}

impl Rows {
    /// Index of the chunk's first row among the file's data rows.
    pub fn first_row(&self) -> usize {
        self.first_row
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.data().nrows()
    }

    /// Whether the chunk has no rows (never, for a chunk [`DataStream::for_each`] yields).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn data(&self) -> &Array2<f64> {
        match &self.values {
            Values::Csv(chunk) => chunk.data(),
            Values::Matrix(m) => m,
        }
    }

    /// The inputs, rows × inputs, column-major.
    pub fn inputs(&self) -> ArrayView2<'_, f64> {
        self.data().slice(s![.., ..self.n_inputs])
    }

    /// The targets, rows × targets, column-major.
    pub fn targets(&self) -> ArrayView2<'_, f64> {
        self.data().slice(s![.., self.n_inputs..])
    }

    /// Where the chunk's row `row` is, for messages: `file, line N` for a CSV file, `file, row
    /// N` (counting from 1) otherwise.
    pub fn locate(&self, path: &Path, row: usize) -> String {
        match &self.values {
            Values::Csv(chunk) if row < chunk.data().nrows() => {
                format!("{}, line {}", path.display(), chunk.line(row))
            }
            _ => format!("{}, row {}", path.display(), self.first_row + row + 1),
        }
    }
}
