//! Numeric CSV files read in chunks of rows, in bounded memory, parsed on every core.
//!
//! A [`CsvSource`] is an opened file with a checked header. [`CsvSource::chunks`] reads its data
//! rows from a memory map of the file (its pages handed back behind the reader) and yields them
//! as [`Chunk`]s: a column-major matrix of the requested columns for a run of consecutive rows,
//! with the rows' index and lines. Only the requested columns are parsed; a text column (`P1`)
//! or an empty one is skipped unread. Runs of rows are parsed in parallel on rayon's threads (as
//! many at a time as the pool has threads), and yielded
//! in file order, so the results do not depend on the number of threads. On a pool of one
//! thread, where cutting the next runs ahead would run beside nothing, each chunk's records are
//! framed as they are parsed, in one pass over its bytes.
//!
//! The cell rules are [`Table`](crate::Table)'s (which reads through the same code): cells
//! trimmed of surrounding whitespace, RFC 4180 quotes (doubled quotes, separators and line breaks
//! inside quotes), `\n`, `\r\n` or `\r` line ends, blank lines skipped; a used cell that is empty,
//! not a number, NaN or infinite is a [`CoreError::BadCell`] with its
//! line and column; a row with the wrong number of fields is refused with its line.
//!
//! ```
//! use sins_core::CsvSource;
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("poses.csv");
//! std::fs::write(&path, "stop,x,y\nP1,1.5,2\nP2,-3,4e2\nP3,5,6\n").unwrap();
//! let source = CsvSource::open(&path).unwrap();
//! assert_eq!(source.count_rows().unwrap(), 3);
//! let columns = ["y".to_string(), "x".to_string()];
//! let chunks: Vec<_> = source.chunks(&columns, 2).unwrap().collect::<Result<_, _>>().unwrap();
//! assert_eq!(chunks[0].data(), &ndarray::array![[2.0, 1.5], [400.0, -3.0]]);
//! assert_eq!((chunks[1].first_row(), chunks[1].line(0)), (2, 4));
//! ```

mod blocks;
mod cell;
mod decimal;
mod header;
mod plain;
mod record;
mod rows;
mod scan;
#[cfg(test)]
mod tests;

use std::collections::VecDeque;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ndarray::{Array2, ShapeBuilder};
use rayon::prelude::*;

use crate::error::{CoreError, Result};
use blocks::{Blocks, RawChunk};
pub(crate) use header::Header;
pub(crate) use record::{Frame, Framer};
pub(crate) use rows::RowParser;
pub(crate) use scan::plain_lines;

/// Largest chunk framed as it is parsed, on one thread: its matrix is allocated before its rows
/// are known, for as many rows as its bytes could hold, which for a larger chunk could be many
/// times what it holds (a larger one is framed first, then parsed).
const MAX_ROWS_IN_PLACE: usize = 1 << 20;

/// A CSV file with a checked header, whose data rows are read on demand.
#[derive(Debug, Clone)]
pub struct CsvSource {
    path: PathBuf,
    header: Header,
}

impl CsvSource {
    /// Opens `path` and reads and checks its header.
    ///
    /// # Errors
    /// A missing or unreadable file, a file without a header, an empty or duplicate column
    /// name, or no data rows.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let header = Header::from_file(path)?;
        let source = Self {
            path: path.to_path_buf(),
            header,
        };
        if source.blocks()?.skip(1) == 0 {
            return Err(CoreError::Empty(path.display().to_string()));
        }
        Ok(source)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column names, in file order.
    pub fn headers(&self) -> &[String] {
        &self.header.names
    }

    /// Counts the data rows in one pass over the file that finds where records end, without
    /// splitting or parsing them (records are not checked: that is left to the chunks).
    ///
    /// # Errors
    /// The file cannot be read.
    pub fn count_rows(&self) -> Result<usize> {
        Ok(self.blocks()?.skip(usize::MAX))
    }

    /// All the data rows, in chunks of `rows_per_chunk` rows (the last may be shorter), of the
    /// columns `names` in that order.
    ///
    /// # Errors
    /// `rows_per_chunk` is 0, a name is not a column or is asked for twice, or the file cannot
    /// be opened again. Problems in the rows come with the chunks.
    pub fn chunks(&self, names: &[String], rows_per_chunk: usize) -> Result<Chunks> {
        self.chunks_in(names, 0..usize::MAX, rows_per_chunk)
    }

    /// As [`CsvSource::chunks`], for the data rows `rows` only (a range past the end stops at
    /// the last row): the rows before `rows.start` are skipped by finding where their records
    /// end, neither split nor parsed nor checked, and nothing after `rows.end` is read.
    ///
    /// # Errors
    /// As [`CsvSource::chunks`].
    pub fn chunks_in(
        &self,
        names: &[String],
        rows: Range<usize>,
        rows_per_chunk: usize,
    ) -> Result<Chunks> {
        if rows_per_chunk == 0 {
            return Err(CoreError::invalid(
                "rows_per_chunk",
                0,
                "at least 1 row per chunk",
            ));
        }
        let indices = self.header.indices(names, &self.path)?;
        let parser = RowParser::new(&self.path, self.header.names.len(), &indices, names);
        Ok(Chunks {
            blocks: Some(self.blocks()?),
            skip: rows.start,
            end: rows.end,
            rows_per_chunk,
            parser,
            ready: VecDeque::new(),
            cut: None,
        })
    }

    fn blocks(&self) -> Result<Blocks> {
        Blocks::open(&self.path, self.header.data_offset, self.header.data_line)
    }
}

/// Consecutive data rows of a file, parsed: one item of [`Chunks`].
#[derive(Debug, Clone)]
pub struct Chunk {
    first_row: usize,
    lines: Vec<u64>,
    data: Array2<f64>,
}

impl Chunk {
    /// Index of the chunk's first row among the file's data rows (0 for the row after the
    /// header).
    pub fn first_row(&self) -> usize {
        self.first_row
    }

    /// The data rows the chunk holds.
    pub fn rows(&self) -> Range<usize> {
        self.first_row..self.first_row + self.data.nrows()
    }

    /// The requested columns of the chunk's rows: `rows × columns`, column-major.
    pub fn data(&self) -> &Array2<f64> {
        &self.data
    }

    /// The matrix, taken out of the chunk.
    pub fn into_data(self) -> Array2<f64> {
        self.data
    }

    /// The 1-based line of the file where the chunk's row `row` (0-based, within the chunk)
    /// starts.
    ///
    /// # Panics
    /// `row` is not a row of the chunk.
    pub fn line(&self, row: usize) -> u64 {
        self.lines[row]
    }
}

/// The chunks of a [`CsvSource`], in file order; see [`CsvSource::chunks`]. After an error it
/// yields nothing more. Dropping it stops the reading.
pub struct Chunks {
    /// `None` once the rows are exhausted or an error was yielded.
    blocks: Option<Blocks>,
    /// Rows still to skip before the first chunk.
    skip: usize,
    /// The row after the last one wanted.
    end: usize,
    rows_per_chunk: usize,
    parser: RowParser,
    /// Chunks parsed and not yet yielded.
    ready: VecDeque<Result<Chunk>>,
    /// The next batch of runs of rows, cut while the last one was parsed.
    cut: Option<Vec<RawChunk>>,
}

impl Chunks {
    /// Cuts as many runs of rows as the pool has threads (fewer at the end).
    fn cut_batch(blocks: &mut Blocks, end: usize, rows_per_chunk: usize) -> Vec<RawChunk> {
        let mut batch = Vec::new();
        while batch.len() < rayon::current_num_threads().max(1) {
            let n = rows_per_chunk.min(end.saturating_sub(blocks.row()));
            match blocks.take(n) {
                Some(raw) => batch.push(raw),
                None => break,
            }
        }
        batch
    }

    /// Frames and parses the next up to `n` records in one pass over their bytes; `None` at
    /// the end of the rows.
    fn parse_in_place(parser: &RowParser, blocks: &mut Blocks, n: usize) -> Option<Result<Chunk>> {
        let first_row = blocks.row();
        let (bytes, line) = blocks.rest();
        let most = n.min(parser.most_rows(bytes));
        let mut data = Array2::zeros((most, parser.width()).f());
        let mut lines = Vec::with_capacity(most);
        let parsed = match parser.parse_upto(bytes, line, data.view_mut(), Some(&mut lines)) {
            Ok(parsed) => parsed,
            Err(e) => return Some(Err(e)),
        };
        blocks.advance(parsed.rows, parsed.len, parsed.next_line);
        if parsed.rows == 0 {
            return None;
        }
        if parsed.rows < most {
            // The last chunk, shorter than the bound: its rows moved to a matrix of their own.
            let mut rows = Array2::zeros((parsed.rows, parser.width()).f());
            rows.assign(&data.slice(ndarray::s![..parsed.rows, ..]));
            data = rows;
        }
        Some(Ok(Chunk {
            first_row,
            lines,
            data,
        }))
    }

    fn parse(parser: &RowParser, raw: RawChunk) -> Result<Chunk> {
        let mut data = Array2::zeros((raw.n_rows, parser.width()).f());
        let mut lines = Vec::with_capacity(raw.n_rows);
        parser.parse(raw.bytes(), raw.line, data.view_mut(), Some(&mut lines))?;
        Ok(Chunk {
            first_row: raw.first_row,
            lines,
            data,
        })
    }
}

impl Iterator for Chunks {
    type Item = Result<Chunk>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(chunk) = self.ready.pop_front() {
            return Some(chunk);
        }
        let blocks = self.blocks.as_mut()?;
        // Once, before the first chunk (the rows before it are only framed).
        blocks.skip(std::mem::take(&mut self.skip));
        let n = self
            .rows_per_chunk
            .min(self.end.saturating_sub(blocks.row()));
        if self.cut.is_none() && rayon::current_num_threads() == 1 && n <= MAX_ROWS_IN_PLACE {
            // Alone on its thread, cutting ahead runs beside nothing and only adds a pass over
            // the bytes: the records are framed as they are parsed instead.
            let chunk = Self::parse_in_place(&self.parser, blocks, n);
            if !matches!(chunk, Some(Ok(_))) {
                self.blocks = None;
            }
            return chunk;
        }
        let batch = self
            .cut
            .take()
            .unwrap_or_else(|| Self::cut_batch(blocks, self.end, self.rows_per_chunk));
        if batch.is_empty() {
            self.blocks = None;
            return None;
        }
        // The next batch is read and cut while this one is parsed: framing is
        // sequential, and would otherwise leave the other threads idle.
        let (parser, end, rows_per_chunk) = (&self.parser, self.end, self.rows_per_chunk);
        let (parsed, cut): (Vec<Result<Chunk>>, _) = rayon::join(
            || {
                batch
                    .into_par_iter()
                    .map(|raw| Self::parse(parser, raw))
                    .collect()
            },
            || Self::cut_batch(blocks, end, rows_per_chunk),
        );
        self.cut = Some(cut);
        // Yield up to the first error, in file order, then nothing.
        for chunk in parsed {
            let failed = chunk.is_err();
            self.ready.push_back(chunk);
            if failed {
                self.blocks = None;
                break;
            }
        }
        self.ready.pop_front()
    }
}
