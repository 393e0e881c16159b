//! CSV tables with named columns.
//!
//! A [`Table`] keeps a CSV file's bytes and parses only the columns that are asked for, so a log
//! may carry timestamps or notes beside its numbers. Every failure names the file, the 1-based
//! line and the column.

use std::path::{Path, PathBuf};

use ndarray::{Array2, Axis, ShapeBuilder};
use rayon::prelude::*;

use crate::csv_source::{Frame, Framer, Header, RowParser, plain_lines};
use crate::error::{CoreError, Result};

/// Rows parsed, or formatted, by one task: small enough that both cores stay busy to the end, large enough
/// that a task costs far more than its scheduling.
const ROWS_PER_TASK: usize = 4096;

/// A CSV file read into memory: a header of unique column names and rows of text cells.
///
/// The file's bytes are kept as they are, with where each data row starts; [`Table::columns`]
/// parses the asked columns of all rows in parallel with the fast parser of
/// [`CsvSource`](crate::CsvSource), under the same rules.
#[derive(Clone)]
pub struct Table {
    source: PathBuf,
    header: Header,
    /// The whole file.
    bytes: Vec<u8>,
    /// Byte offset and 1-based line of each data row.
    starts: Vec<usize>,
    lines: Vec<u64>,
}

impl std::fmt::Debug for Table {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Not the bytes: a table may hold gigabytes.
        f.debug_struct("Table")
            .field("source", &self.source)
            .field("headers", &self.header.names)
            .field("n_rows", &self.n_rows())
            .finish_non_exhaustive()
    }
}

impl Table {
    /// Reads a comma-separated file with a header row.
    ///
    /// # Errors
    /// A missing or unreadable file, a file without a header, an empty or duplicate column
    /// name, rows whose number of fields differs from the header's or that are not UTF-8, or
    /// no data rows.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(bytes, path)
    }

    /// Reads CSV text from any reader; `source` names it in error messages.
    ///
    /// # Errors
    /// As [`Table::read`].
    pub fn from_reader(mut reader: impl std::io::Read, source: &Path) -> Result<Self> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|e| CoreError::Io {
            path: source.to_path_buf(),
            source: e,
        })?;
        Self::from_bytes(bytes, source)
    }

    fn from_bytes(bytes: Vec<u8>, source: &Path) -> Result<Self> {
        let header = Header::from_bytes(&bytes, source)?;
        // Where the rows are: one sequential pass, runs of plain lines 64 bytes at a time and
        // the framer for the others; their fields are checked below, in parallel.
        let mut framer = Framer::new();
        let (mut starts, mut lines) = (Vec::new(), Vec::new());
        let (mut pos, mut line) = (header.data_offset as usize, header.data_line);
        loop {
            (_, pos) = plain_lines(&bytes, pos, usize::MAX, |start| {
                starts.push(start);
                lines.push(line);
                line += 1;
            });
            let Frame::Record(record) = framer.next(&bytes, pos, line) else {
                break;
            };
            starts.push(record.start);
            lines.push(record.line);
            pos = record.next;
            line = record.next_line;
        }
        if starts.is_empty() {
            return Err(CoreError::Empty(source.display().to_string()));
        }
        let table = Self {
            source: source.to_path_buf(),
            header,
            bytes,
            starts,
            lines,
        };
        // Every row's field count and encoding, checked now as `read` always did.
        let no_columns = RowParser::new(source, table.header.names.len(), &[], &[]);
        table.parse(&no_columns)?;
        Ok(table)
    }

    /// The file this table was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The column names, in file order.
    pub fn headers(&self) -> &[String] {
        &self.header.names
    }

    /// Number of data rows (the header excluded).
    pub fn n_rows(&self) -> usize {
        self.starts.len()
    }

    /// The 1-based line of the file where data row `row` (0-based) starts.
    pub fn line(&self, row: usize) -> u64 {
        self.lines.get(row).copied().unwrap_or(row as u64 + 2)
    }

    /// Parses the named columns into an `n_rows × names.len()` column-major matrix.
    ///
    /// # Errors
    /// A name that is not a column of the file ([`CoreError::MissingColumn`], listing the
    /// columns there are), a name asked for twice, or a cell that is empty, not a number, NaN
    /// or infinite ([`CoreError::BadCell`] with the line and column of the first such cell in
    /// file order).
    pub fn columns(&self, names: &[String]) -> Result<Array2<f64>> {
        let indices = self.header.indices(names, &self.source)?;
        self.parse(&RowParser::new(
            &self.source,
            self.header.names.len(),
            &indices,
            names,
        ))
    }

    /// All rows through `parser`, in tasks of [`ROWS_PER_TASK`] rows run in parallel; the
    /// first error in file order wins, whatever the number of threads.
    fn parse(&self, parser: &RowParser) -> Result<Array2<f64>> {
        let n = self.n_rows();
        let mut out = Array2::<f64>::zeros((n, parser.width()).f());
        let tasks: Vec<_> = out
            .axis_chunks_iter_mut(Axis(0), ROWS_PER_TASK)
            .enumerate()
            .collect();
        let results: Vec<Result<()>> = tasks
            .into_par_iter()
            .map(|(task, rows)| {
                let first = task * ROWS_PER_TASK;
                let end = self
                    .starts
                    .get(first + rows.nrows())
                    .copied()
                    .unwrap_or(self.bytes.len());
                let bytes = &self.bytes[self.starts[first]..end];
                parser.parse(bytes, self.lines[first], rows, None)
            })
            .collect();
        results.into_iter().collect::<Result<()>>()?;
        Ok(out)
    }
}

/// Writes the rows of `data` as CSV records to `out`, as [`to_csv_string`] writes them (so a
/// table written a chunk of rows at a time is the same text as written at once).
///
/// Formatting costs far more than writing (a float's shortest exact form is ~100 ns), so blocks
/// of rows are formatted in parallel, each by a CSV writer of its own into a buffer of its own,
/// and the buffers written in order: the bytes one writer formatting every row would write.
///
/// # Errors
/// What `out` fails with.
pub fn write_csv_rows<W: std::io::Write>(
    out: &mut W,
    data: ndarray::ArrayView2<'_, f64>,
) -> csv::Result<()> {
    let starts: Vec<usize> = (0..data.nrows()).step_by(ROWS_PER_TASK).collect();
    let blocks = starts
        .into_par_iter()
        .map(|start| {
            let end = (start + ROWS_PER_TASK).min(data.nrows());
            let mut block = csv::Writer::from_writer(Vec::new());
            format_rows(&mut block, data.slice(ndarray::s![start..end, ..]))?;
            block
                .into_inner()
                .map_err(|e| csv::Error::from(e.into_error()))
        })
        .collect::<csv::Result<Vec<Vec<u8>>>>()?;
    for block in blocks {
        out.write_all(&block)?;
    }
    Ok(())
}

/// Writes `names` as a CSV header record to `out` (quoted where a name needs it).
///
/// # Errors
/// What `out` fails with.
pub fn write_csv_header<W: std::io::Write>(out: &mut W, names: &[String]) -> csv::Result<()> {
    let mut header = csv::Writer::from_writer(Vec::new());
    header.write_record(names)?;
    let bytes = header
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))?;
    Ok(out.write_all(&bytes)?)
}

/// Formats the rows of `data` as CSV records into `wtr`, one after the other.
fn format_rows<W: std::io::Write>(
    wtr: &mut csv::Writer<W>,
    data: ndarray::ArrayView2<'_, f64>,
) -> csv::Result<()> {
    for row in data.rows() {
        // Debug is Rust's shortest exact form with an exponent where it is shorter (`1e300`,
        // not 301 digits); it reads back to the same f64.
        wtr.write_record(row.iter().map(|v| format!("{v:?}")))?;
    }
    Ok(())
}

/// Formats a matrix as CSV text with the given header, one row per line, each number printed
/// with the shortest representation that reads back to the same `f64`.
///
/// # Errors
/// [`CoreError::Shape`] when the header length differs from the number of columns.
pub fn to_csv_string(headers: &[String], data: ndarray::ArrayView2<'_, f64>) -> Result<String> {
    if headers.len() != data.ncols() {
        return Err(CoreError::Shape(format!(
            "{} column names for {} columns",
            headers.len(),
            data.ncols()
        )));
    }
    let fail = |e: csv::Error| CoreError::Csv {
        path: PathBuf::from("<output>"),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    write_csv_header(&mut bytes, headers).map_err(fail)?;
    write_csv_rows(&mut bytes, data).map_err(fail)?;
    String::from_utf8(bytes).map_err(|e| CoreError::Csv {
        path: PathBuf::from("<output>"),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<Table> {
        Table::from_reader(text.as_bytes(), Path::new("t.csv"))
    }

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn parses_selected_columns_and_ignores_others() {
        let t = table("time,a,b\n10:00,1,2.5\n10:01,-3,4e2\n").unwrap();
        let m = t.columns(&names(&["b", "a"])).unwrap();
        assert_eq!(m, ndarray::array![[2.5, 1.0], [400.0, -3.0]]);
    }

    #[test]
    fn bad_cells_name_line_and_column() {
        let t = table("a,b\n1,2\n3,x\n").unwrap();
        let e = t.columns(&names(&["a", "b"])).unwrap_err().to_string();
        assert!(
            e.contains("t.csv") && e.contains("line 3") && e.contains("\"b\""),
            "{e}"
        );
        for bad in ["NaN", "inf", ""] {
            let t = table(&format!("a,b\n1,{bad}\n")).unwrap();
            let e = t.columns(&names(&["b"])).unwrap_err().to_string();
            assert!(e.contains("line 2"), "{e}");
        }
    }

    #[test]
    fn structural_errors() {
        assert!(table("").unwrap_err().to_string().contains("no header"));
        assert!(matches!(table("a,b\n"), Err(CoreError::Empty(_))));
        let e = table("a,b\n1,2\n3\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("1 field but"), "{e}");
        assert!(matches!(
            table("a,a\n1,2\n"),
            Err(CoreError::DuplicateColumn { .. })
        ));
        let t = table("a,b\n1,2\n").unwrap();
        let e = t.columns(&names(&["c"])).unwrap_err().to_string();
        assert!(e.contains("\"c\"") && e.contains("a, b"), "{e}");
        assert!(matches!(
            t.columns(&names(&["a", "a"])),
            Err(CoreError::DuplicateColumn { .. })
        ));
    }

    #[test]
    fn csv_output_round_trips_exactly() {
        let data = ndarray::array![[0.1, 1.0 / 3.0], [-2.5e-300, 7.0]];
        let text = to_csv_string(&names(&["p", "q"]), data.view()).unwrap();
        let back = table(&text).unwrap().columns(&names(&["p", "q"])).unwrap();
        assert_eq!(back, data);
    }
}
