//! Runs of plain lines framed 64 bytes at a time, the way simdjson and simdcsv find their
//! structure: each block's line feeds, carriage returns and quotes become three bit masks (one
//! bit per byte), and a block without a quote, a lone `\r` or a blank line is framed from its
//! line-feed mask alone, one record per set bit, with no search and no branch per byte.
//!
//! Such a block holds nothing but plain records, each ending at its `\n` (or `\r\n`): exactly
//! where [`Framer`](super::Framer) ends them, one line each. At the first block that is not
//! plain — and in the last 64 bytes of the input, where a record may lack its terminator — the
//! run stops at the start of the record it is in, for the framer to take that record.

/// Bytes classified at a time: one bit of a `u64` mask each.
const BLOCK: usize = 64;

/// From `pos`, the start of a record (or of the blank lines before one), frames up to `max`
/// records of plain lines, calling `each(start)` with each one's first byte in order. Returns
/// how many it framed and the first byte after the last (where the next record, or its blank
/// lines, start). Each record framed ends one line.
pub(crate) fn plain_lines(
    buf: &[u8],
    pos: usize,
    max: usize,
    mut each: impl FnMut(usize),
) -> (usize, usize) {
    let (mut framed, mut start) = (0, pos);
    // Bit 0: whether the block's first byte starts a line (the run starts at a record).
    let mut line_start = 1_u64;
    let mut base = pos;
    // One byte past the block too: a `\r` in its last byte is plain only before a `\n`.
    while framed < max
        && let Some(window) = buf.get(base..base + BLOCK + 1)
    {
        let block: &[u8; BLOCK] = window[..BLOCK].try_into().expect("64 bytes");
        let [newlines, returns, quotes] = masks(block);
        let newline_after = (newlines >> 1) | (u64::from(window[BLOCK] == b'\n') << 63);
        let lone_returns = returns & !newline_after;
        // A line that starts with `\n` or `\r` is blank: the framer skips it.
        let blank = ((newlines << 1) | line_start) & (newlines | returns);
        if quotes | lone_returns | blank != 0 {
            break;
        }
        let mut ends = newlines;
        while ends != 0 {
            each(start);
            start = base + ends.trailing_zeros() as usize + 1;
            framed += 1;
            if framed == max {
                return (framed, start);
            }
            ends &= ends - 1;
        }
        line_start = newlines >> 63;
        base += BLOCK;
    }
    (framed, start)
}

/// The masks of the bytes `\n`, `\r` and `"` in `block`: bit `i` set where `block[i]` is one.
#[cfg(target_arch = "x86_64")]
fn masks(block: &[u8; BLOCK]) -> [u64; 3] {
    use std::arch::x86_64::{_mm_cmpeq_epi8, _mm_loadu_si128, _mm_movemask_epi8, _mm_set1_epi8};
    let mut out = [0; 3];
    // SAFETY: SSE2 is part of every x86-64 processor; each load reads 16 of the block's bytes.
    unsafe {
        let words = [0, 16, 32, 48].map(|at| _mm_loadu_si128(block.as_ptr().add(at).cast()));
        for (mask, byte) in out.iter_mut().zip([b'\n', b'\r', b'"']) {
            let needle = _mm_set1_epi8(byte as i8);
            for (k, &word) in words.iter().enumerate() {
                let bits = _mm_movemask_epi8(_mm_cmpeq_epi8(word, needle)) as u16;
                *mask |= u64::from(bits) << (16 * k);
            }
        }
    }
    out
}

/// The masks of the bytes `\n`, `\r` and `"` in `block`: bit `i` set where `block[i]` is one.
#[cfg(not(target_arch = "x86_64"))]
fn masks(block: &[u8; BLOCK]) -> [u64; 3] {
    let mut out = [0; 3];
    for (mask, byte) in out.iter_mut().zip([b'\n', b'\r', b'"']) {
        *mask = block
            .iter()
            .enumerate()
            .fold(0, |m, (i, &b)| m | (u64::from(b == byte) << i));
    }
    out
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::super::record::{Frame, Framer};
    use super::*;

    /// Every record's start and line, and the end, found by the framer alone.
    fn framer_alone(text: &[u8]) -> (Vec<(usize, u64)>, usize) {
        let (mut framer, mut records) = (Framer::new(), Vec::new());
        let (mut pos, mut line) = (0, 1);
        while let Frame::Record(record) = framer.next(text, pos, line) {
            records.push((record.start, record.line));
            (pos, line) = (record.next, record.next_line);
        }
        (records, pos)
    }

    /// Runs of plain lines, and the framer for one record wherever a run stops, as the readers
    /// combine them; `max` records per run at most.
    fn runs_and_framer(text: &[u8], max: usize) -> Vec<(usize, u64)> {
        let (mut framer, mut records) = (Framer::new(), Vec::new());
        let (mut pos, mut line) = (0, 1);
        loop {
            let (framed, next) = plain_lines(text, pos, max, |start| {
                records.push((start, line));
                line += 1;
            });
            assert!(framed <= max);
            pos = next;
            match framer.next(text, pos, line) {
                Frame::Record(record) => {
                    records.push((record.start, record.line));
                    (pos, line) = (record.next, record.next_line);
                }
                Frame::End => return records,
            }
        }
    }

    #[test]
    fn a_plain_block_is_framed_by_its_newlines() {
        let text = "1.5,2\n-3,4\r\n".repeat(20);
        let (expected, _) = framer_alone(text.as_bytes());
        let mut starts = Vec::new();
        let (framed, next) = plain_lines(text.as_bytes(), 0, 5, |start| starts.push(start));
        assert_eq!((framed, next), (5, expected[5].0));
        assert_eq!(starts, [0, 6, 12, 18, 24]);
        // The last 64 bytes are left to the framer.
        let (framed, next) = plain_lines(text.as_bytes(), 0, usize::MAX, |_| {});
        assert_eq!(next, expected[framed].0);
        assert!(text.len() - next <= BLOCK + 12, "{next}");
        for odd in ["\"", "\r1", "\n", "\r\n"] {
            let text = format!("{}{odd}{}", "1,2\n".repeat(3), "3,4\n".repeat(30));
            let (framed, _) = plain_lines(text.as_bytes(), 0, usize::MAX, |_| {});
            assert_eq!(framed, 0, "{odd:?} in the first block");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2_000))]

        /// Random CSV of numbers, empty cells, quotes (with separators and line breaks inside),
        /// `\n`, `\r\n` and lone `\r` endings, blank lines, with or without a final line break:
        /// the runs and the framer together find the framer's records on the framer's lines.
        #[test]
        fn runs_frame_as_the_framer_does(
            lines in prop::collection::vec(
                (prop::collection::vec((0usize..40, any::<bool>()), 1..6), 0usize..40),
                1..60,
            ),
            last_ending in any::<bool>(),
            max in 1usize..40,
        ) {
            // Mostly plain cells and `\n`, so that runs of plain blocks occur.
            const PLAIN: [&str; 3] = ["1.5", "-20.25", "7"];
            const ODD: [&str; 6] = ["", "P1", "\"a,b\"", "\"x\ny\"", "\"q\"\"\"", " 3 "];
            const ENDINGS: [&str; 5] = ["\r\n", "\r", "\n\n", "\r\n\r\n", "\r\r"];
            let mut text = String::new();
            for (k, (cells, ending)) in lines.iter().enumerate() {
                let cells: Vec<&str> = cells
                    .iter()
                    .map(|&(i, odd)| if odd && i < ODD.len() { ODD[i] } else { PLAIN[i % 3] })
                    .collect();
                text.push_str(&cells.join(","));
                if k + 1 < lines.len() || last_ending {
                    text.push_str(ENDINGS.get(*ending).unwrap_or(&"\n"));
                }
            }
            let (expected, _) = framer_alone(text.as_bytes());
            prop_assert_eq!(runs_and_framer(text.as_bytes(), max), expected.clone());
            prop_assert_eq!(runs_and_framer(text.as_bytes(), usize::MAX), expected);
        }
    }
}
