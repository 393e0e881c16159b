//! Where each CSV record starts and ends, which line it is on, and its fields.
//!
//! Records of plain numbers (no quote, no lone carriage return) are the fast path: one `memchr3`
//! finds the line end, and the fields are the text between commas. A record holding a quote or
//! a lone `\r` is handed to `csv-core`, the state machine under the `csv` crate, so quoted
//! fields (doubled quotes, commas and line breaks inside) read exactly as `Table` always read
//! them.
//!
//! Lines are counted right, which the `csv` crate's positions are not for CRLF files or after
//! blank lines: a record's line is 1 plus the line breaks before its first byte, a line break
//! being `\n`, `\r\n` or a lone `\r` (the three record terminators), inside quotes or not.

use memchr::{memchr_iter, memchr3};

/// One record found in a buffer.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Record {
    /// First byte of the record (blank lines before it skipped).
    pub start: usize,
    /// First byte after the record and its terminator.
    pub next: usize,
    /// 1-based line of `start`.
    pub line: u64,
    /// 1-based line of `next`.
    pub next_line: u64,
    /// End of a plain record's text (its terminator excluded); `None` for a record that
    /// `csv-core` decoded into the framer's scratch space.
    plain_end: Option<usize>,
}

/// What the framer found at a position of the buffer.
#[derive(Debug)]
pub(crate) enum Frame {
    /// A whole record.
    Record(Record),
    /// Nothing but blank lines to the end of the input.
    End,
}

/// The fields of a record.
pub(crate) enum Fields<'a> {
    /// A record without quotes: its text, fields separated by commas.
    Plain(&'a [u8]),
    /// A record `csv-core` decoded: the fields' bytes one after another, and where each ends.
    Decoded { bytes: &'a [u8], ends: &'a [usize] },
}

impl Fields<'_> {
    /// All the record's bytes (without separators, quotes of decoded fields removed), for the
    /// UTF-8 check.
    pub fn text(&self) -> &[u8] {
        match self {
            Fields::Plain(text) => text,
            Fields::Decoded { bytes, .. } => bytes,
        }
    }

    /// Calls `f(index, field)` for each field in order, stopping at the first error; returns the
    /// number of fields.
    pub fn try_for_each<E>(
        &self,
        mut f: impl FnMut(usize, &[u8]) -> Result<(), E>,
    ) -> Result<usize, E> {
        match self {
            Fields::Plain(text) => {
                let mut from = 0;
                let mut index = 0;
                for comma in memchr_iter(b',', text) {
                    f(index, &text[from..comma])?;
                    from = comma + 1;
                    index += 1;
                }
                f(index, &text[from..])?;
                Ok(index + 1)
            }
            Fields::Decoded { bytes, ends } => {
                let mut from = 0;
                for (index, &end) in ends.iter().enumerate() {
                    f(index, &bytes[from..end])?;
                    from = end;
                }
                Ok(ends.len())
            }
        }
    }
}

/// Finds records one after another; holds `csv-core`'s reader and its output for the records
/// that need it.
pub(crate) struct Framer {
    core: csv_core::Reader,
    /// csv-core's output: the decoded fields' bytes (the first `decoded_len` of them)…
    bytes: Vec<u8>,
    decoded_len: usize,
    /// …and where each of the first `n_ends` fields ends.
    ends: Vec<usize>,
    n_ends: usize,
}

impl Framer {
    /// A framer for comma-separated text with `"` quotes, as the `csv` crate reads by default.
    pub fn new() -> Self {
        Self {
            core: csv_core::Reader::new(),
            bytes: vec![0; 1024],
            decoded_len: 0,
            ends: vec![0; 64],
            n_ends: 0,
        }
    }

    /// The record at or after `pos` (on line `line`) of `buf`, the end of `buf` ending the
    /// input. After a [`Frame::Record`], the next record is looked for at its `next`, on its
    /// `next_line`; its fields are at [`Framer::fields`] until the next call.
    pub fn next(&mut self, buf: &[u8], mut pos: usize, mut line: u64) -> Frame {
        // Blank lines are no records, as in `csv-core`.
        loop {
            match buf.get(pos) {
                Some(b'\n') => pos += 1,
                Some(b'\r') if buf.get(pos + 1) == Some(&b'\n') => pos += 2,
                Some(b'\r') => pos += 1,
                Some(_) => break,
                None => return Frame::End,
            }
            line += 1;
        }
        let plain = |end: usize, next: usize, breaks: u64| {
            Frame::Record(Record {
                start: pos,
                next,
                line,
                next_line: line + breaks,
                plain_end: Some(end),
            })
        };
        match memchr3(b'\n', b'\r', b'"', &buf[pos..]).map(|i| (pos + i, buf[pos + i])) {
            Some((end, b'\n')) => plain(end, end + 1, 1),
            Some((end, b'\r')) if buf.get(end + 1) == Some(&b'\n') => plain(end, end + 2, 1),
            Some(_) => self.decode(buf, pos, line),
            None => plain(buf.len(), buf.len(), 0),
        }
    }

    /// A record with quotes or a lone `\r`, read by `csv-core` from `pos`.
    fn decode(&mut self, buf: &[u8], pos: usize, line: u64) -> Frame {
        use csv_core::ReadRecordResult as R;
        self.core.reset();
        let (mut at, mut out, mut n_ends) = (pos, 0, 0);
        loop {
            let (result, read, written, ended) =
                self.core
                    .read_record(&buf[at..], &mut self.bytes[out..], &mut self.ends[n_ends..]);
            at += read;
            out += written;
            n_ends += ended;
            match result {
                R::OutputFull => self.bytes.resize(self.bytes.len() * 2, 0),
                R::OutputEndsFull => self.ends.resize(self.ends.len() * 2, 0),
                // At the end of the input csv-core needs one more call with no input to close
                // the last field.
                R::InputEmpty => {}
                R::Record | R::End => break,
            }
        }
        self.decoded_len = out;
        self.n_ends = n_ends;
        Frame::Record(Record {
            start: pos,
            next: at,
            line,
            next_line: line + line_breaks(buf, pos, at),
            plain_end: None,
        })
    }

    /// The fields of `record`, the last record [`Framer::next`] found in `buf`.
    pub fn fields<'a>(&'a self, buf: &'a [u8], record: &Record) -> Fields<'a> {
        match record.plain_end {
            Some(end) => Fields::Plain(&buf[record.start..end]),
            None => Fields::Decoded {
                bytes: &self.bytes[..self.decoded_len],
                ends: &self.ends[..self.n_ends],
            },
        }
    }
}

/// Line breaks in `buf[from..to]`: each `\n`, and each `\r` not followed by `\n` (the byte at
/// `to` is looked at for a `\r` just before it).
pub(crate) fn line_breaks(buf: &[u8], from: usize, to: usize) -> u64 {
    let newlines = memchr_iter(b'\n', &buf[from..to]).count();
    let lone_returns = memchr_iter(b'\r', &buf[from..to])
        .filter(|&i| buf.get(from + i + 1) != Some(&b'\n'))
        .count();
    (newlines + lone_returns) as u64
}
