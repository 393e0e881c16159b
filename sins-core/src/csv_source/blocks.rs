//! A file's data rows read in byte blocks and cut into runs of whole records, so memory is
//! bounded by a chunk, never the file.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::record::{Frame, Framer};
use crate::error::{CoreError, Result};

/// Bytes read from the file at a time.
pub(crate) const BLOCK: u64 = 1 << 20;

/// Whole records cut from the file, not parsed yet.
#[derive(Debug)]
pub(crate) struct RawChunk {
    /// The records' bytes (blank lines between them included).
    pub bytes: Vec<u8>,
    /// Index of the first record among the file's data rows.
    pub first_row: usize,
    /// Number of records.
    pub n_rows: usize,
    /// 1-based line of the first byte.
    pub line: u64,
}

/// Reads the data rows of a file record by record.
pub(crate) struct Blocks {
    path: PathBuf,
    file: File,
    /// Bytes read and not yet handed out; `buf[..pos]` is framed.
    buf: Vec<u8>,
    pos: usize,
    /// The line and the row index at `pos`.
    line: u64,
    row: usize,
    eof: bool,
    /// Bytes read at a time ([`BLOCK`] but in tests, which cut records at every byte).
    block: u64,
    framer: Framer,
}

impl Blocks {
    /// Starts reading `path` at byte `offset`, which is on line `line`, `block` bytes at a time.
    pub fn open(path: &Path, offset: u64, line: u64, block: u64) -> Result<Self> {
        let io = |source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::open(path).map_err(io)?;
        file.seek(SeekFrom::Start(offset)).map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            buf: Vec::new(),
            pos: 0,
            line,
            row: 0,
            eof: false,
            block,
            framer: Framer::new(),
        })
    }

    /// The index of the next record.
    pub fn row(&self) -> usize {
        self.row
    }

    /// Reads one more block after the bytes kept from `keep_from` on, which move to the start.
    fn fill(&mut self, keep_from: usize) -> Result<()> {
        self.buf.drain(..keep_from);
        self.pos -= keep_from;
        // `take` + `read_to_end` reads into the spare capacity, without zeroing it first.
        let read = (&mut self.file)
            .take(self.block)
            .read_to_end(&mut self.buf)
            .map_err(|source| CoreError::Io {
                path: self.path.clone(),
                source,
            })?;
        self.eof = read == 0;
        Ok(())
    }

    /// Frames up to `n` records from the current position; `keep` says whether their bytes
    /// are wanted (or only counted, as when rows are skipped). Returns the number framed.
    fn frame(&mut self, n: usize, keep: bool) -> Result<usize> {
        let mut framed = 0;
        while framed < n {
            match self.framer.next(&self.buf, self.pos, self.line, self.eof) {
                Frame::Record(record) => {
                    self.pos = record.next;
                    self.line = record.next_line;
                    framed += 1;
                }
                Frame::NeedMore => self.fill(if keep { 0 } else { self.pos })?,
                Frame::End => break,
            }
        }
        self.row += framed;
        Ok(framed)
    }

    /// Skips up to `n` records without parsing them; returns how many there were.
    pub fn skip(&mut self, n: usize) -> Result<usize> {
        let skipped = self.frame(n, false)?;
        self.buf.drain(..self.pos);
        self.pos = 0;
        Ok(skipped)
    }

    /// The next up to `n` records, or `None` at the end of the file.
    pub fn take(&mut self, n: usize) -> Result<Option<RawChunk>> {
        let (first_row, line) = (self.row, self.line);
        let n_rows = self.frame(n, true)?;
        if n_rows == 0 {
            return Ok(None);
        }
        // The chunk takes the buffer; the bytes read past it (less than a block) start the next.
        // Room for the next chunk as large as this one, so reading it does not grow (and copy)
        // the buffer again and again.
        let mut rest = Vec::with_capacity(self.buf.len() + self.block as usize);
        rest.extend_from_slice(&self.buf[self.pos..]);
        self.buf.truncate(self.pos);
        let bytes = std::mem::replace(&mut self.buf, rest);
        self.pos = 0;
        Ok(Some(RawChunk {
            bytes,
            first_row,
            n_rows,
            line,
        }))
    }
}
