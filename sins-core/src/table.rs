//! CSV tables with named columns.
//!
//! A [`Table`] keeps the cells of a CSV file as text and parses only the columns that are asked
//! for, so a log may carry timestamps or notes beside its numbers. Every failure names the file,
//! the 1-based line and the column.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use ndarray::{Array2, ShapeBuilder};

use crate::error::{CoreError, Result};

/// A CSV file read into memory: a header of unique column names and rows of text cells.
#[derive(Debug, Clone)]
pub struct Table {
    source: PathBuf,
    headers: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Table {
    /// Reads a comma-separated file with a header row.
    ///
    /// # Errors
    /// A missing or unreadable file, a file without a header, an empty or duplicate column
    /// name, rows whose number of fields differs from the header's, or no data rows.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_reader(file, path)
    }

    /// Reads CSV text from any reader; `source` names it in error messages.
    ///
    /// # Errors
    /// As [`Table::read`].
    pub fn from_reader(reader: impl std::io::Read, source: &Path) -> Result<Self> {
        let csv_err = |message: String| CoreError::Csv {
            path: source.to_path_buf(),
            message,
        };
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(false)
            .from_reader(reader);
        let headers: Vec<String> = rdr
            .headers()
            .map_err(|e| csv_err(describe_csv_error(&e)))?
            .iter()
            .map(str::to_owned)
            .collect();
        if headers.is_empty() || headers.iter().all(String::is_empty) {
            return Err(csv_err(
                "the file is empty or has no header row; the first line must name the columns"
                    .into(),
            ));
        }
        // A set, not a scan of the names before each one: a file may have 10⁵ columns.
        let mut seen = HashSet::with_capacity(headers.len());
        for (i, h) in headers.iter().enumerate() {
            if h.is_empty() {
                return Err(csv_err(format!(
                    "column {} of the header has no name; every column needs a unique name",
                    i + 1
                )));
            }
            if !seen.insert(h.as_str()) {
                return Err(CoreError::DuplicateColumn {
                    column: quoted(h),
                    source_name: source.display().to_string(),
                });
            }
        }
        let mut rows = Vec::new();
        for record in rdr.records() {
            rows.push(record.map_err(|e| csv_err(describe_csv_error(&e)))?);
        }
        if rows.is_empty() {
            return Err(CoreError::Empty(source.display().to_string()));
        }
        Ok(Self {
            source: source.to_path_buf(),
            headers,
            rows,
        })
    }

    /// The file this table was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The column names, in file order.
    pub fn headers(&self) -> &[String] {
        &self.headers
    }

    /// Number of data rows (the header excluded).
    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// The 1-based line of the file where data row `row` (0-based) starts.
    pub fn line(&self, row: usize) -> u64 {
        self.rows
            .get(row)
            .and_then(csv::StringRecord::position)
            .map_or(row as u64 + 2, csv::Position::line)
    }

    /// Parses the named columns into an `n_rows × names.len()` column-major matrix.
    ///
    /// # Errors
    /// A name that is not a column of the file ([`CoreError::MissingColumn`], listing the
    /// columns there are), a name asked for twice, or a cell that is empty, not a number, NaN
    /// or infinite ([`CoreError::BadCell`] with the line and column).
    pub fn columns(&self, names: &[String]) -> Result<Array2<f64>> {
        let indices = self.column_indices(names)?;
        let mut out = Array2::<f64>::zeros((self.rows.len(), names.len()).f());
        for (j, (&col, name)) in indices.iter().zip(names).enumerate() {
            for (i, record) in self.rows.iter().enumerate() {
                let cell = record.get(col).unwrap_or("");
                out[(i, j)] = parse_cell(cell).map_err(|problem| CoreError::BadCell {
                    path: self.source.clone(),
                    line: self.line(i),
                    column: quoted(name),
                    problem,
                })?;
            }
        }
        Ok(out)
    }

    fn column_indices(&self, names: &[String]) -> Result<Vec<usize>> {
        let by_name: HashMap<&str, usize> = self
            .headers
            .iter()
            .enumerate()
            .map(|(i, h)| (h.as_str(), i))
            .collect();
        let mut requested = HashSet::with_capacity(names.len());
        names
            .iter()
            .map(|name| {
                if !requested.insert(name.as_str()) {
                    return Err(CoreError::DuplicateColumn {
                        column: quoted(name),
                        source_name: "the requested columns".into(),
                    });
                }
                by_name
                    .get(name.as_str())
                    .copied()
                    .ok_or_else(|| CoreError::MissingColumn {
                        column: quoted(name),
                        source_name: self.source.display().to_string(),
                        available: list_of(&self.headers),
                    })
            })
            .collect()
    }
}

/// Longest text quoted back in a message: enough to recognise a cell or a name, never the
/// gigabyte a broken file can hold in one field.
const MAX_QUOTED: usize = 60;

/// Names listed in a message before the rest are counted.
const MAX_LISTED: usize = 20;

/// `text`, cut to [`MAX_QUOTED`] characters with the omitted length said.
fn quoted(text: &str) -> String {
    match text.char_indices().nth(MAX_QUOTED) {
        None => text.to_owned(),
        Some((cut, _)) => format!("{}… ({} bytes in all)", &text[..cut], text.len()),
    }
}

/// The first [`MAX_LISTED`] names, comma-separated, then how many more there are.
fn list_of(names: &[String]) -> String {
    let shown: Vec<String> = names.iter().take(MAX_LISTED).map(|n| quoted(n)).collect();
    match names.len().saturating_sub(MAX_LISTED) {
        0 => shown.join(", "),
        more => format!("{}, … and {more} more", shown.join(", ")),
    }
}

fn parse_cell(cell: &str) -> std::result::Result<f64, String> {
    if cell.is_empty() {
        return Err("the cell is empty; every cell of a used column must hold a number".into());
    }
    let v: f64 = cell
        .parse()
        .map_err(|_| format!("\"{}\" is not a number", quoted(cell)))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("\"{}\" is not a finite number", quoted(cell)))
    }
}

fn describe_csv_error(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => format!(
            "line {} has {len} fields but the header has {expected_len}; every row needs one \
             field per column",
            pos.as_ref().map_or(0, csv::Position::line)
        ),
        csv::ErrorKind::Utf8 { pos, .. } => format!(
            "line {} is not valid UTF-8 text",
            pos.as_ref().map_or(0, csv::Position::line)
        ),
        _ => e.to_string(),
    }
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
    let mut wtr = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| CoreError::Csv {
        path: PathBuf::from("<output>"),
        message: e.to_string(),
    };
    wtr.write_record(headers).map_err(fail)?;
    for row in data.rows() {
        // Debug is Rust's shortest exact form with an exponent where it is shorter (`1e300`,
        // not 301 digits); it reads back to the same f64.
        wtr.write_record(row.iter().map(|v| format!("{v:?}")))
            .map_err(fail)?;
    }
    let bytes = wtr.into_inner().map_err(|e| CoreError::Csv {
        path: PathBuf::from("<output>"),
        message: e.to_string(),
    })?;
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
        assert!(e.contains("line 3") && e.contains("1 fields"), "{e}");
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
