//! NumPy input: `.npy` matrices whose columns the caller names, and `.npz` archives that hold
//! one array per column, named by its key (`numpy.savez("poses.npz", x_tx=…, y_tx=…)`).
//!
//! Values must be `float64` or `float32` (read exactly as `f64`), in either byte order and
//! either memory order (decoded as they are copied out, by the crate's `npy_values` module).
//! Every failure names the file and what is wrong with it.
//!
//! A `.npy` file is memory-mapped rather than read once it is large ([`MAP_FROM_BYTES`]): the
//! columns are copied straight from the mapping into the column-major matrix, so the file is
//! never held twice. A `.npz` member read whole is decompressed into memory, never more bytes
//! than the member declares and at most [`MAX_MEMBER_BYTES`]; [`NpzRows`] reads
//! the members a run of rows at a time instead.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use ndarray::{Array2, ShapeBuilder};

use crate::error::{CoreError, Result};
use crate::npy_values::Values;
pub use crate::npz_rows::NpzRows;

/// Files from this size on (bytes) are memory-mapped instead of read.
pub const MAP_FROM_BYTES: u64 = 64 << 20;

/// The largest `.npz` member read (bytes, uncompressed): 16 GiB, far beyond any pose log, so
/// that a forged size cannot make the reader allocate without bound.
pub const MAX_MEMBER_BYTES: u64 = 16 << 30;

/// A `.npy` file's bytes.
enum Bytes {
    /// Read into memory.
    Owned(Vec<u8>),
    /// Mapped from the file.
    Mapped(memmap2::Mmap),
}

impl Bytes {
    fn as_slice(&self) -> &[u8] {
        match self {
            Self::Owned(bytes) => bytes,
            Self::Mapped(map) => map,
        }
    }

    /// At most `limit` bytes of `reader` (refusing more).
    fn read(mut reader: impl Read, declared: u64, limit: u64) -> std::io::Result<Self> {
        let capacity = usize::try_from(declared.min(limit)).unwrap_or(usize::MAX);
        let mut bytes = Vec::with_capacity(capacity);
        reader.by_ref().take(limit + 1).read_to_end(&mut bytes)?;
        if bytes.len() as u64 > limit {
            return Err(std::io::Error::other(format!(
                "it holds more than {limit} bytes, the most this reader accepts"
            )));
        }
        Ok(Self::Owned(bytes))
    }
}

/// Reads a `.npy` file holding an m × c matrix of float64 or float32 (or, for c = 1, a vector
/// of m values) into a column-major m × c array.
///
/// # Errors
/// [`CoreError::Io`] when the file cannot be opened or read; [`CoreError::Npy`] when it is not
/// a `.npy` array, is truncated, holds another type or more than two dimensions, or holds no
/// rows.
pub fn read_matrix(path: impl AsRef<Path>) -> Result<Array2<f64>> {
    let path = path.as_ref();
    let io = |source| CoreError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = open_regular(path)?;
    let size = file.metadata().map_err(io)?.len();
    let bytes = if size >= MAP_FROM_BYTES {
        // SAFETY: the mapping is read once, at once, into our own matrix; a file truncated by
        // another process while it is read is outside what this reader promises (as for any
        // program that maps its input).
        Bytes::Mapped(unsafe { memmap2::Mmap::map(&file) }.map_err(io)?)
    } else {
        Bytes::read(&file, size, size).map_err(io)?
    };
    let npy = |message| CoreError::Npy {
        path: path.to_path_buf(),
        message,
    };
    matrix(&Values::parse(bytes.as_slice(), &npy)?, &npy)
}

fn matrix(values: &Values<'_>, npy: &dyn Fn(String) -> CoreError) -> Result<Array2<f64>> {
    let (rows, cols) = dims(values, npy)?;
    let mut out = Array2::<f64>::zeros((rows, cols).f());
    values.copy_rows(0..rows, out.view_mut());
    Ok(out)
}

/// A `.npy` matrix read a run of rows at a time, in bounded memory: the file is mapped, each run
/// copied into its own column-major matrix, and the pages of the runs read are handed back to
/// the system (so the process's resident memory does not grow with the file).
pub struct NpyRows {
    path: std::path::PathBuf,
    map: memmap2::Mmap,
    rows: usize,
    cols: usize,
    /// Bytes per value: 8 (float64) or 4 (float32).
    item: usize,
    /// Whether rows are contiguous (C order).
    row_major: bool,
}

impl std::fmt::Debug for NpyRows {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpyRows")
            .field("path", &self.path)
            .field("rows", &self.rows)
            .field("cols", &self.cols)
            .finish()
    }
}

impl NpyRows {
    /// Maps `path` and checks its header, as [`read_matrix`] does, without reading its values.
    ///
    /// # Errors
    /// As [`read_matrix`].
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let io = |source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = open_regular(path)?;
        // SAFETY: as for `read_matrix`: the mapping is only read, a run of rows at a time, into
        // our own matrices.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        let mut out = Self {
            path: path.to_path_buf(),
            map,
            rows: 0,
            cols: 0,
            item: 8,
            row_major: true,
        };
        let (rows, cols, item, row_major) = out.with_values(|v, npy| {
            let (rows, cols) = dims(v, npy)?;
            Ok((rows, cols, v.item().size(), v.is_row_major()))
        })?;
        (out.rows, out.cols, out.item, out.row_major) = (rows, cols, item, row_major);
        Ok(out)
    }

    /// The number of rows.
    pub fn n_rows(&self) -> usize {
        self.rows
    }

    /// The number of columns.
    pub fn n_cols(&self) -> usize {
        self.cols
    }

    /// Rows `rows` (clamped to the matrix) of every column, a column-major matrix; the pages
    /// they were read from are released.
    ///
    /// # Errors
    /// [`CoreError::Npy`] when the file changed since it was opened.
    pub fn rows(&self, rows: std::ops::Range<usize>) -> Result<Array2<f64>> {
        let (start, end) = (rows.start.min(self.rows), rows.end.min(self.rows));
        let out = self.with_values(|values, _| {
            let mut out = Array2::<f64>::zeros((end - start, self.cols).f());
            values.copy_rows(start..end, out.view_mut());
            Ok(out)
        })?;
        self.release(start..end);
        Ok(out)
    }

    fn with_values<T>(
        &self,
        f: impl FnOnce(&Values<'_>, &dyn Fn(String) -> CoreError) -> Result<T>,
    ) -> Result<T> {
        let npy = |message| CoreError::Npy {
            path: self.path.clone(),
            message,
        };
        f(&Values::parse(&self.map, &npy)?, &npy)
    }

    /// Hands the pages of rows `rows` back to the system: a row-major file's rows are one
    /// byte range; a column-major one's are spread over the columns, released when the last
    /// row is read. Best effort: a failure only leaves the pages resident.
    fn release(&self, rows: std::ops::Range<usize>) {
        let len = self.map.len();
        let data = len.saturating_sub(self.rows * self.cols * self.item);
        let (offset, bytes) = if self.row_major {
            let row = self.cols * self.item;
            (data + rows.start * row, rows.len() * row)
        } else if rows.end == self.rows {
            (0, len)
        } else {
            return;
        };
        // Whole pages only: the advice applies to the pages the range touches.
        let page = 4096;
        let first = offset.div_ceil(page) * page;
        let last = ((offset + bytes) / page) * page;
        if last > first {
            // SAFETY: the mapping is private and read-only; dropped pages are read back from the
            // file if touched again, so no value seen through it changes.
            let _ = unsafe {
                self.map.unchecked_advise_range(
                    memmap2::UncheckedAdvice::DontNeed,
                    first,
                    last - first,
                )
            };
        }
    }
}

/// The (rows, columns) of a matrix or vector, refusing other shapes and empty arrays.
fn dims(values: &Values<'_>, npy: &dyn Fn(String) -> CoreError) -> Result<(usize, usize)> {
    let (rows, cols) = match *values.shape() {
        [rows] => (rows, 1),
        [rows, cols] => (rows, cols),
        ref shape => {
            return Err(npy(format!(
                "its array has shape {shape:?}; give a matrix (rows × columns) or a vector"
            )));
        }
    };
    if rows == 0 || cols == 0 {
        return Err(npy(format!(
            "its array has shape ({rows}, {cols}) and holds no data"
        )));
    }
    Ok((rows, cols))
}

/// A `.npz` archive of columns: one one-dimensional array per column, named by its key.
#[derive(Debug)]
pub struct NpzColumns {
    path: std::path::PathBuf,
    archive: zip::ZipArchive<File>,
    keys: Vec<String>,
}

impl NpzColumns {
    /// Opens an archive and lists its keys (member names without `.npy`, as NumPy does).
    ///
    /// # Errors
    /// [`CoreError::Io`] when it cannot be opened; [`CoreError::Npy`] when it is not a zip
    /// archive.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = open_regular(&path)?;
        let archive = zip::ZipArchive::new(file).map_err(|e| CoreError::Npy {
            path: path.clone(),
            message: format!("not a readable .npz archive ({e})"),
        })?;
        let keys = archive
            .file_names()
            .map(|n| n.strip_suffix(".npy").unwrap_or(n).to_owned())
            .collect();
        Ok(Self {
            path,
            archive,
            keys,
        })
    }

    /// The column names: the archive's keys, in its order.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// The named columns as a column-major m × names.len() matrix.
    ///
    /// # Errors
    /// [`CoreError::MissingColumn`] for a name that is not a key (listing the keys);
    /// [`CoreError::Npy`] for a member that is not a one-dimensional float64 or float32 array,
    /// or columns of different lengths.
    pub fn columns(&mut self, names: &[String]) -> Result<Array2<f64>> {
        let mut out: Option<Array2<f64>> = None;
        for (j, name) in names.iter().enumerate() {
            let column = self.column(name)?;
            let target = out.get_or_insert_with(|| Array2::zeros((column.len(), names.len()).f()));
            if column.len() != target.nrows() {
                return Err(unequal_columns(
                    &self.path,
                    name,
                    column.len(),
                    &names[0],
                    target.nrows(),
                ));
            }
            target.column_mut(j).assign(&column);
        }
        out.ok_or_else(|| CoreError::Empty(self.path.display().to_string()))
    }

    fn column(&mut self, name: &str) -> Result<ndarray::Array1<f64>> {
        let index = member_index(&self.path, &self.keys, name)?;
        let path = self.path.clone();
        let npy = |message: String| member_error(&path, name, message);
        let member = self
            .archive
            .by_index(index)
            .map_err(|e| npy(format!("cannot be read ({e})")))?;
        let declared = member.size();
        let bytes = Bytes::read(member, declared, MAX_MEMBER_BYTES)
            .map_err(|e| npy(format!("cannot be read ({e})")))?;
        let values = Values::parse(bytes.as_slice(), &npy)?;
        if values.shape().len() != 1 {
            return Err(npy(format!(
                "its array has shape {:?}; an .npz of columns holds one vector per column",
                values.shape()
            )));
        }
        let m = matrix(&values, &npy)?;
        Ok(m.column(0).to_owned())
    }
}

/// A problem with the member `name` of the archive `path`.
pub(crate) fn member_error(path: &Path, name: &str, message: String) -> CoreError {
    CoreError::Npy {
        path: path.to_path_buf(),
        message: format!("member \"{name}\": {message}"),
    }
}

/// Opens a `.npy` or `.npz` file, which must be a regular file: both are read at offsets (the
/// header, then the values or the archive's directory at its end), which a FIFO or a device
/// cannot give.
///
/// # Errors
/// [`CoreError::Io`] when it cannot be opened; [`CoreError::Npy`] when it is not a regular file.
pub(crate) fn open_regular(path: &Path) -> Result<File> {
    let io = |source| CoreError::Io {
        path: path.to_path_buf(),
        source,
    };
    // Asked before opening: opening a FIFO waits for a writer.
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(CoreError::Npy {
            path: path.to_path_buf(),
            message: "not a regular file (a pipe, a device or a directory): NumPy files are \
                      read at offsets, so give the file itself"
                .into(),
        });
    }
    File::open(path).map_err(io)
}

/// The index of the member of key `name` among the archive's `keys`.
///
/// # Errors
/// [`CoreError::MissingColumn`] when no member has that key; [`CoreError::Npy`] when two have
/// (a zip archive may hold a name twice, and which one a reader takes is its own choice).
pub(crate) fn member_index(path: &Path, keys: &[String], name: &str) -> Result<usize> {
    let mut found = keys.iter().enumerate().filter(|(_, k)| *k == name);
    match (found.next(), found.next()) {
        (Some((index, _)), None) => Ok(index),
        (Some(_), Some(_)) => Err(member_error(
            path,
            name,
            "the archive holds two members of this name; write it again with one".into(),
        )),
        (None, _) => Err(missing_key(path, name, keys)),
    }
}

/// The bytes the members of the `.npz` archive `path` hold once decompressed (from its
/// central directory, nothing decompressed), or `None` when it cannot be read as one.
pub fn npz_data_bytes(path: impl AsRef<Path>) -> Option<u64> {
    let mut archive = zip::ZipArchive::new(open_regular(path.as_ref()).ok()?).ok()?;
    (0..archive.len()).try_fold(0u64, |sum, i| {
        Some(sum.saturating_add(archive.by_index_raw(i).ok()?.size()))
    })
}

/// `name` is not one of the archive's `keys`.
pub(crate) fn missing_key(path: &Path, name: &str, keys: &[String]) -> CoreError {
    CoreError::MissingColumn {
        column: name.to_owned(),
        source_name: path.display().to_string(),
        available: keys.join(", "),
    }
}

/// The column `name` has `n` values where the first one, `first`, has `first_n`.
pub(crate) fn unequal_columns(
    path: &Path,
    name: &str,
    n: usize,
    first: &str,
    first_n: usize,
) -> CoreError {
    CoreError::Npy {
        path: path.to_path_buf(),
        message: format!(
            "column \"{name}\" has {n} values but \"{first}\" has {first_n}; every column needs \
             one value per row"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;
    use ndarray_npy::{NpzWriter, WriteNpyExt};

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn matrices_in_both_orders_and_types_read_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let m = array![[1.5, -2.0], [3.25, 1e-300], [0.1, 7.0]];
        let c_order = dir.path().join("c.npy");
        m.write_npy(File::create(&c_order).unwrap()).unwrap();
        let f_order = dir.path().join("f.npy");
        m.t()
            .to_owned()
            .reversed_axes()
            .write_npy(File::create(&f_order).unwrap())
            .unwrap();
        let single = dir.path().join("s.npy");
        m.mapv(|v| v as f32)
            .write_npy(File::create(&single).unwrap())
            .unwrap();
        let vector = dir.path().join("v.npy");
        array![1.0, 2.0]
            .write_npy(File::create(&vector).unwrap())
            .unwrap();
        assert_eq!(read_matrix(&c_order).unwrap(), m);
        assert_eq!(read_matrix(&f_order).unwrap(), m);
        assert_eq!(
            read_matrix(&single).unwrap(),
            m.mapv(|v| f64::from(v as f32))
        );
        assert_eq!(read_matrix(&vector).unwrap(), array![[1.0], [2.0]]);
        // Read a run of rows at a time: the same values, and the same matrix in the end.
        for path in [&c_order, &f_order, &single, &vector] {
            let whole = read_matrix(path).unwrap();
            let rows = NpyRows::open(path).unwrap();
            assert_eq!((rows.n_rows(), rows.n_cols()), whole.dim());
            for (start, end) in [(0, 1), (1, 3), (2, 9), (5, 9)] {
                let part = rows.rows(start..end).unwrap();
                let end = end.min(whole.nrows());
                let start = start.min(end);
                assert_eq!(part, whole.slice(ndarray::s![start..end, ..]));
            }
        }
    }

    #[test]
    fn bad_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let err = |bytes: &[u8]| {
            let p = dir.path().join("bad.npy");
            std::fs::write(&p, bytes).unwrap();
            read_matrix(&p).unwrap_err().to_string()
        };
        let empty = err(b"");
        assert!(
            empty.contains("bad.npy: not a readable .npy file"),
            "{empty}"
        );
        assert!(err(b"x_tx,y_tx\n1,2\n").contains("not a readable .npy file"));
        let mut ints = Vec::new();
        array![[1i64, 2]].write_npy(&mut ints).unwrap();
        assert!(
            err(&ints).contains("only float64 and float32"),
            "{}",
            err(&ints)
        );
        let mut good = Vec::new();
        array![[1.0, 2.0], [3.0, 4.0]].write_npy(&mut good).unwrap();
        assert!(err(&good[..good.len() - 3]).contains("truncated"));
        let mut three = Vec::new();
        ndarray::Array3::<f64>::zeros((2, 2, 2))
            .write_npy(&mut three)
            .unwrap();
        assert!(err(&three).contains("shape [2, 2, 2]"));
        let mut empty = Vec::new();
        Array2::<f64>::zeros((0, 3)).write_npy(&mut empty).unwrap();
        assert!(err(&empty).contains("holds no data"));
        // A header that claims 10¹⁵ rows of a tiny file: refused at once, nothing allocated.
        let forged = crate::npy_values::tests::npy("<f8", "(1000000000000000, 2)", false, &[0; 32]);
        assert!(err(&forged).contains("truncated"), "{}", err(&forged));
        assert!(matches!(
            read_matrix(dir.path().join("absent.npy")),
            Err(CoreError::Io { .. })
        ));
    }

    #[test]
    fn archives_give_columns_by_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.npz");
        let mut npz = NpzWriter::new_compressed(File::create(&path).unwrap());
        npz.add_array("x_tx", &array![1.0, 2.0, 3.0]).unwrap();
        npz.add_array("y_tx", &array![1.5f32, 2.5, 3.5]).unwrap();
        npz.add_array("short", &array![1.0]).unwrap();
        npz.add_array("matrix", &array![[1.0, 2.0]]).unwrap();
        npz.finish().unwrap();
        let mut cols = NpzColumns::open(&path).unwrap();
        assert_eq!(cols.keys(), names(&["x_tx", "y_tx", "short", "matrix"]));
        let m = cols.columns(&names(&["y_tx", "x_tx"])).unwrap();
        assert_eq!(m, array![[1.5, 1.0], [2.5, 2.0], [3.5, 3.0]]);
        let missing = cols.columns(&names(&["x_ty"])).unwrap_err().to_string();
        assert!(missing.contains("\"x_ty\" not found") && missing.contains("x_tx, y_tx"));
        let ragged = cols.columns(&names(&["x_tx", "short"])).unwrap_err();
        assert!(
            ragged
                .to_string()
                .contains("\"short\" has 1 values but \"x_tx\" has 3")
        );
        let not_vector = cols.columns(&names(&["matrix"])).unwrap_err().to_string();
        assert!(not_vector.contains("member \"matrix\"") && not_vector.contains("one vector"));
        let p = dir.path().join("not.npz");
        std::fs::write(&p, "x,y\n").unwrap();
        assert!(
            NpzColumns::open(&p)
                .unwrap_err()
                .to_string()
                .contains("not a readable .npz")
        );
    }
}
