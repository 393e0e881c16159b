//! Whole records parsed into rows of a matrix: each record checked (field count, UTF-8), the
//! used columns' cells parsed, the others skipped unread. Plain records take the one-pass path
//! of [`plain`](super::plain); the others, and every record that path refuses, the general one.

use std::path::{Path, PathBuf};

use ndarray::ArrayViewMut2;

use super::cell::{parse_cell, quoted, trim};
use super::header::csv_error;
use super::plain::{UNUSED, plain_record};
use super::record::{Frame, Framer};
use crate::error::{CoreError, Result};

/// How the records of one file become rows: which file column goes to which output column.
#[derive(Debug, Clone)]
pub(crate) struct RowParser {
    source: PathBuf,
    /// For each file column, its output column or [`UNUSED`].
    output_of: Vec<usize>,
    /// The first file column from which on no column is used.
    tail: usize,
    /// The output columns' names, for messages.
    names: Vec<String>,
}

impl RowParser {
    /// Parses the file columns `indices` (of `n_fields`), named `names`, into output columns
    /// `0..indices.len()`.
    pub fn new(source: &Path, n_fields: usize, indices: &[usize], names: &[String]) -> Self {
        let mut output_of = vec![UNUSED; n_fields];
        for (j, &i) in indices.iter().enumerate() {
            output_of[i] = j;
        }
        let tail = output_of
            .iter()
            .rposition(|&j| j != UNUSED)
            .map_or(0, |i| i + 1);
        Self {
            source: source.to_path_buf(),
            output_of,
            tail,
            names: names.to_vec(),
        }
    }

    /// Number of output columns.
    pub fn width(&self) -> usize {
        self.names.len()
    }

    /// Most records `bytes` can hold: a record has a byte per field at least (its separators
    /// and its terminator), the last one a byte less.
    pub fn most_rows(&self, bytes: &[u8]) -> usize {
        bytes.len() / self.output_of.len().max(1) + 1
    }

    /// Parses the `out.nrows()` records of `bytes` (whole records, the first on line `line`)
    /// into the rows of `out`, and pushes each record's line to `lines` if given.
    ///
    /// # Errors
    /// The first problem in file order: a record with the wrong number of fields or invalid
    /// UTF-8, a used cell that is empty, not a number or not finite, or fewer records than
    /// rows.
    pub fn parse(
        &self,
        bytes: &[u8],
        line: u64,
        out: ArrayViewMut2<'_, f64>,
        lines: Option<&mut Vec<u64>>,
    ) -> Result<()> {
        let rows = out.nrows();
        let parsed = self.parse_upto(bytes, line, out, lines)?;
        if parsed.rows < rows {
            return Err(csv_error(
                &self.source,
                format!("line {}: the file ended inside a record", parsed.next_line),
            ));
        }
        Ok(())
    }

    /// As [`RowParser::parse`], for up to `out.nrows()` records: stops early where `bytes`
    /// holds no more (only blank lines, or nothing), and says where it stopped.
    ///
    /// # Errors
    /// As [`RowParser::parse`], a short input excepted.
    pub fn parse_upto(
        &self,
        bytes: &[u8],
        mut line: u64,
        mut out: ArrayViewMut2<'_, f64>,
        mut lines: Option<&mut Vec<u64>>,
    ) -> Result<Parsed> {
        let mut framer = Framer::new();
        let mut pos = 0;
        for row in 0..out.nrows() {
            if let Some((next, breaks)) =
                plain_record(bytes, pos, &self.output_of, self.tail, |j, v| {
                    out[(row, j)] = v
                })
            {
                if let Some(lines) = lines.as_mut() {
                    lines.push(line);
                }
                pos = next;
                line += breaks;
                continue;
            }
            let Frame::Record(record) = framer.next(bytes, pos, line) else {
                return Ok(Parsed {
                    rows: row,
                    len: pos,
                    next_line: line,
                });
            };
            let fields = framer.fields(bytes, &record);
            if std::str::from_utf8(fields.text()).is_err() {
                return Err(csv_error(
                    &self.source,
                    format!("line {} is not valid UTF-8 text", record.line),
                ));
            }
            let parsed = fields.try_for_each(|i, field| {
                match self.output_of.get(i) {
                    Some(&j) if j != UNUSED => {
                        out[(row, j)] =
                            parse_cell(trim(field)).map_err(|problem| CoreError::BadCell {
                                path: self.source.clone(),
                                line: record.line,
                                column: quoted(&self.names[j]),
                                problem,
                            })?;
                    }
                    _ => {}
                }
                Ok(())
            });
            // A record with the wrong number of fields is named as such even when one of its
            // cells fails first, as a table read whole names it (a comment line, say).
            let n_fields = match parsed {
                Ok(n) => n,
                Err(cell) => {
                    let n = fields.try_for_each(|_, _| Ok::<(), CoreError>(()))?;
                    if n == self.output_of.len() {
                        return Err(cell);
                    }
                    n
                }
            };
            if n_fields != self.output_of.len() {
                return Err(csv_error(
                    &self.source,
                    format!(
                        "line {} has {n_fields} field{} but the header has {}; every row needs \
                         one field per column{}",
                        record.line,
                        if n_fields == 1 { "" } else { "s" },
                        self.output_of.len(),
                        shape_hint(
                            &bytes[record.start..record.next],
                            record.next >= bytes.len()
                        )
                    ),
                ));
            }
            if let Some(lines) = lines.as_mut() {
                lines.push(record.line);
            }
            pos = record.next;
            line = record.next_line;
        }
        Ok(Parsed {
            rows: out.nrows(),
            len: pos,
            next_line: line,
        })
    }
}

/// What a record with the wrong number of fields most likely is, from its raw bytes and whether
/// it runs to the end of the data, for its message: a comment (which CSV has no syntax for) or
/// a quote never closed (which takes in everything after it).
fn shape_hint(text: &[u8], runs_to_the_end: bool) -> &'static str {
    if text.trim_ascii_start().starts_with(b"#") {
        " (it looks like a comment: CSV has no comment lines, so remove it)"
    } else if runs_to_the_end && text.iter().filter(|&&b| b == b'"').count() % 2 == 1 {
        " (a quote opened there is never closed, so the rest of the file is read as one field)"
    } else {
        ""
    }
}

/// Where [`RowParser::parse_upto`] stopped.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Parsed {
    /// The records parsed.
    pub rows: usize,
    /// The bytes they took (up to the next record, or the blank lines before it).
    pub len: usize,
    /// The line where the next record (or its blank lines) starts.
    pub next_line: u64,
}
