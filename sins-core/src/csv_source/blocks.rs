//! A file's data rows, memory-mapped and cut into runs of whole records; the pages of a run are
//! handed back to the system once it is parsed (or skipped), so resident memory is bounded by
//! the runs in flight, never the file.
//!
//! Mapping instead of reading saves the copy of every byte from the page cache into a buffer
//! (`read` spent 10–13 % of the one-core parse in that copy) and the copy of the bytes read past
//! each run into the next one's buffer.

use std::fs::File;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

use memmap2::{Mmap, UncheckedAdvice};

use super::record::{Frame, Framer};
use super::scan::plain_lines;
use crate::error::{CoreError, Result};

/// Records skipped between two hand-backs of the pages behind them, so that counting or
/// skipping the rows of a large file keeps few of its pages resident.
const SKIP_STEP: usize = 4096;

/// Granularity of the hand-back: pages are released whole.
const PAGE: usize = 4096;

/// Whole records cut from the file, not parsed yet; their pages are released when it is
/// dropped.
#[derive(Debug)]
pub(crate) struct RawChunk {
    map: Arc<Mmap>,
    /// The records' bytes in the file (blank lines between them included).
    range: Range<usize>,
    /// Index of the first record among the file's data rows.
    pub first_row: usize,
    /// Number of records.
    pub n_rows: usize,
    /// 1-based line of the first byte.
    pub line: u64,
}

impl RawChunk {
    /// The bytes from the chunk's first record to the end of the file: its `n_rows` records,
    /// then whatever follows, which the parser may look ahead into but does not read as rows.
    pub fn bytes(&self) -> &[u8] {
        &self.map[self.range.start..]
    }
}

impl Drop for RawChunk {
    fn drop(&mut self) {
        // From the page holding the first byte (the previous run may still be reading it: it
        // comes back from the page cache) to the one holding the end, which the next run keeps.
        release(&self.map, self.range.start / PAGE * PAGE..self.range.end);
    }
}

/// Hands the whole pages of `range` of the mapping back to the system. Best effort: a failure
/// only leaves them resident.
fn release(map: &Mmap, range: Range<usize>) {
    let start = range.start.next_multiple_of(PAGE);
    let end = range.end / PAGE * PAGE;
    if end > start {
        // SAFETY: the mapping is private and read-only; dropped pages are read back from the
        // file when touched again, so no byte seen through it changes.
        let _ =
            unsafe { map.unchecked_advise_range(UncheckedAdvice::DontNeed, start, end - start) };
    }
}

/// Reads the data rows of a file record by record.
pub(crate) struct Blocks {
    map: Arc<Mmap>,
    /// The next record's first byte (or the blank lines before it), its line and its index.
    pos: usize,
    line: u64,
    row: usize,
    framer: Framer,
}

impl Blocks {
    /// Maps `path`, whose data rows start at byte `offset` on line `line`.
    pub fn open(path: &Path, offset: u64, line: u64) -> Result<Self> {
        let io = |source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        // SAFETY: the mapping is only read; a file truncated or rewritten by another process
        // while it is read is outside what this reader promises (as for any program that maps
        // its input, and for the `.npy` reader).
        let map = unsafe { Mmap::map(&file) }.map_err(io)?;
        Ok(Self {
            pos: usize::try_from(offset).map_or(map.len(), |o| o.min(map.len())),
            map: Arc::new(map),
            line,
            row: 0,
            framer: Framer::new(),
        })
    }

    /// The index of the next record.
    pub fn row(&self) -> usize {
        self.row
    }

    /// Frames up to `n` records from the current position: runs of plain lines in bulk, the
    /// framer for the record wherever a run stops. Returns the number framed.
    fn frame(&mut self, n: usize) -> usize {
        let mut framed = 0;
        while framed < n {
            let (run, next) = plain_lines(&self.map, self.pos, n - framed, |_| {});
            framed += run;
            self.pos = next;
            self.line += run as u64;
            if framed == n {
                break;
            }
            match self.framer.next(&self.map, self.pos, self.line) {
                Frame::Record(record) => {
                    self.pos = record.next;
                    self.line = record.next_line;
                    framed += 1;
                }
                Frame::End => break,
            }
        }
        self.row += framed;
        framed
    }

    /// Skips up to `n` records without parsing them, handing their pages back as it goes;
    /// returns how many there were.
    pub fn skip(&mut self, n: usize) -> usize {
        let mut skipped = 0;
        while skipped < n {
            let (from, want) = (self.pos, SKIP_STEP.min(n - skipped));
            let step = self.frame(want);
            release(&self.map, from / PAGE * PAGE..self.pos);
            skipped += step;
            if step < want {
                break;
            }
        }
        skipped
    }

    /// The bytes from the next record (or the blank lines before it) to the end of the file,
    /// and its line: for a reader that frames the records as it parses them, and then moves
    /// past them with [`Blocks::advance`].
    pub fn rest(&self) -> (&[u8], u64) {
        (&self.map[self.pos..], self.line)
    }

    /// Moves past the `rows` records read from [`Blocks::rest`], which end `len` bytes into it,
    /// the next record being on line `next_line`; their pages are handed back.
    pub fn advance(&mut self, rows: usize, len: usize, next_line: u64) {
        let from = self.pos;
        self.pos += len;
        self.line = next_line;
        self.row += rows;
        release(&self.map, from / PAGE * PAGE..self.pos);
    }

    /// The next up to `n` records, or `None` at the end of the file.
    pub fn take(&mut self, n: usize) -> Option<RawChunk> {
        let (first_row, line, start) = (self.row, self.line, self.pos);
        let n_rows = self.frame(n);
        (n_rows > 0).then(|| RawChunk {
            map: Arc::clone(&self.map),
            range: start..self.pos,
            first_row,
            n_rows,
            line,
        })
    }
}
