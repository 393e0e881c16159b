//! The header row: read by the `csv` crate (so a byte-order mark, quotes and trimming are
//! handled as they always were), checked for empty and repeated names, and the requested
//! columns looked up in it.

use std::collections::{HashMap, HashSet};
use std::io::Read;
use std::path::Path;

use super::cell::{list_of, quoted};
use super::record::line_breaks;
use crate::error::{CoreError, Result};

/// A checked header and where the data rows begin.
#[derive(Debug, Clone)]
pub(crate) struct Header {
    /// The column names, in file order.
    pub names: Vec<String>,
    /// Byte offset of the first byte after the header record.
    pub data_offset: u64,
    /// 1-based line of that byte.
    pub data_line: u64,
}

impl Header {
    /// Reads and checks the header at the start of `bytes`, the whole file `source`.
    ///
    /// # Errors
    /// An empty file, a header without names, an unnamed or a repeated column, a malformed
    /// header.
    pub fn from_bytes(bytes: &[u8], source: &Path) -> Result<Self> {
        let (names, data_offset) = Self::read(bytes, source)?;
        Ok(Self::at(names, data_offset, bytes))
    }

    /// Reads and checks the header of the file `path`, reading no more of it than the header
    /// and a block after it.
    ///
    /// # Errors
    /// As [`Header::from_bytes`], and a file that cannot be read.
    pub fn from_file(path: &Path) -> Result<Self> {
        let io = |source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let (names, data_offset) = Self::read(std::io::BufReader::new(file), path)?;
        // The header's bytes again, and the one after them, to count its line breaks.
        let mut prefix = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(data_offset + 1).read_to_end(&mut prefix))
            .map_err(io)?;
        Ok(Self::at(names, data_offset, &prefix))
    }

    /// The header `names` ending at `data_offset` of a file that starts with `prefix`.
    fn at(names: Vec<String>, data_offset: u64, prefix: &[u8]) -> Self {
        // csv's own line count sees only `\n`; a lone `\r` also ends a line (see `record`).
        let end = (data_offset as usize).min(prefix.len());
        Self {
            names,
            data_offset,
            data_line: 1 + line_breaks(prefix, 0, end),
        }
    }

    /// The names of the header at the start of `reader` and the offset after it; `source` names
    /// it in errors.
    fn read(reader: impl Read, source: &Path) -> Result<(Vec<String>, u64)> {
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(reader);
        let names: Vec<String> = rdr
            .headers()
            .map_err(|e| csv_error(source, describe_csv_error(&e)))?
            .iter()
            .map(str::to_owned)
            .collect();
        if names.is_empty() || names.iter().all(String::is_empty) {
            return Err(csv_error(
                source,
                "the file is empty or has no header row; the first line must name the columns"
                    .into(),
            ));
        }
        // A set, not a scan of the names before each one: a file may have 10⁵ columns.
        let mut seen = HashSet::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(csv_error(
                    source,
                    format!(
                        "column {} of the header has no name; every column needs a unique name",
                        i + 1
                    ),
                ));
            }
            if !seen.insert(name.as_str()) {
                return Err(CoreError::DuplicateColumn {
                    column: quoted(name),
                    source_name: source.display().to_string(),
                });
            }
        }
        // The position after the header is where csv-core stopped: after its terminator's
        // first byte, so a CRLF's `\n` is still ahead, for the framer to skip.
        Ok((names, rdr.position().byte()))
    }

    /// The file positions of the columns `names`, in the order asked.
    ///
    /// # Errors
    /// A name that is not a column ([`CoreError::MissingColumn`], listing the columns there
    /// are) or a name asked for twice.
    pub fn indices(&self, names: &[String], source: &Path) -> Result<Vec<usize>> {
        let by_name: HashMap<&str, usize> = self
            .names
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
                        source_name: source.display().to_string(),
                        available: list_of(&self.names),
                    })
            })
            .collect()
    }
}

/// A [`CoreError::Csv`] for `source`.
pub(crate) fn csv_error(source: &Path, message: String) -> CoreError {
    CoreError::Csv {
        path: source.to_path_buf(),
        message,
    }
}

fn describe_csv_error(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::Utf8 { pos, .. } => format!(
            "line {} is not valid UTF-8 text",
            pos.as_ref().map_or(1, csv::Position::line)
        ),
        _ => e.to_string(),
    }
}
