//! The fast path for a record of plain numbers: one pass over its bytes, each used cell parsed
//! where it starts (the float parser finds its end, so no separate search for the comma), the
//! other cells skipped byte by byte. A plain decimal is read by [`plain_decimal`], any other
//! number by `fast-float2`.
//!
//! Anything out of the ordinary — a quote, a lone `\r`, a non-ASCII byte, whitespace around a
//! number, an empty or non-finite cell, a blank line, too few or too many fields — makes the
//! record fall back to the general path ([`Framer`](super::Framer) and
//! [`parse_cell`](super::cell::parse_cell)), which reads it again from its first byte and
//! gives the value or the error it always gave. The values taken here are those of the general
//! path: a cell is taken only when the parser consumed all of it, and both parsers here give
//! `str::parse`'s value bit for bit, as [`parse_cell`](super::cell::parse_cell) does (it uses
//! `fast-float2` on the same bytes).

use super::decimal::plain_decimal;

/// Marks a file column that no output column takes.
pub(crate) const UNUSED: usize = usize::MAX;

/// Reads the record at `bytes[pos..]` (the end of `bytes` ending the input) if it is plain:
/// calls `store(output_column, value)` for the cell of each used file column (`output_of[i]`
/// for file column `i`, [`UNUSED`] for a column skipped) and returns the position after the
/// record's terminator and the number of line breaks it ended with (0 or 1). The columns from
/// `tail` on must all be unused: they are checked in bulk, not field by field. `None` hands the
/// record to the general path; cells already stored are then stored again or the row fails.
pub(crate) fn plain_record(
    bytes: &[u8],
    mut pos: usize,
    output_of: &[usize],
    tail: usize,
    mut store: impl FnMut(usize, f64),
) -> Option<(usize, u64)> {
    // Blank lines, and the end of the input, are the framer's.
    if matches!(bytes.get(pos), None | Some(b'\n' | b'\r')) {
        return None;
    }
    let last = output_of.len().checked_sub(1)?;
    for (i, &j) in output_of[..tail].iter().enumerate() {
        if j == UNUSED {
            pos += bytes[pos..]
                .iter()
                .position(|&b| matches!(b, b',' | b'\n' | b'\r' | b'"') || !b.is_ascii())
                .unwrap_or(bytes.len() - pos);
        } else {
            let (v, n) = match plain_decimal(bytes, pos) {
                Some(parsed) => parsed,
                None => general_number(&bytes[pos..])?,
            };
            store(j, v);
            pos += n;
        }
        match bytes.get(pos) {
            Some(b',') if i < last => pos += 1,
            Some(b'\n') if i == last => return Some((pos + 1, 1)),
            Some(b'\r') if i == last && bytes.get(pos + 1) == Some(&b'\n') => {
                return Some((pos + 2, 1));
            }
            None if i == last => return Some((pos, 0)),
            _ => return None,
        }
    }
    skip_tail(bytes, pos, last + 1 - tail)
}

/// A number that [`plain_decimal`] declined, read by `fast-float2` as far as it goes: its value
/// if finite, and its length.
#[inline(never)]
fn general_number(text: &[u8]) -> Option<(f64, usize)> {
    fast_float2::parse_partial::<f64, _>(text)
        .ok()
        .filter(|(v, _)| v.is_finite())
}

/// Skips the last `fields` fields of a plain record at `bytes[pos..]`: its end found by one
/// search, its bytes checked to be ASCII, its commas counted.
fn skip_tail(bytes: &[u8], pos: usize, fields: usize) -> Option<(usize, u64)> {
    let rest = &bytes[pos..];
    let (text, next, breaks) = match memchr::memchr3(b'\n', b'\r', b'"', rest) {
        Some(end) => match (rest[end], rest.get(end + 1)) {
            (b'\n', _) => (&rest[..end], pos + end + 1, 1),
            (b'\r', Some(b'\n')) => (&rest[..end], pos + end + 2, 1),
            _ => return None,
        },
        None => (rest, bytes.len(), 0),
    };
    let commas = text.iter().filter(|&&b| b == b',').count();
    (fields > 0 && commas + 1 == fields && text.is_ascii()).then_some((next, breaks))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use ndarray::Array2;
    use proptest::prelude::*;

    use super::super::cell::{parse_cell, trim};
    use super::super::record::{Frame, Framer};
    use super::super::rows::RowParser;
    use super::*;
    use crate::error::CoreError;

    /// The general path alone: csv-core's framing, the fields trimmed and parsed one by one.
    fn general(text: &[u8], output_of: &[usize]) -> Option<Vec<f64>> {
        let width = output_of.iter().filter(|&&j| j != UNUSED).count();
        let mut row = vec![0.0; width];
        let mut framer = Framer::new();
        let Frame::Record(record) = framer.next(text, 0, 1) else {
            return None;
        };
        let n = framer
            .fields(text, &record)
            .try_for_each(|i, field| match output_of.get(i) {
                Some(&j) if j != UNUSED => parse_cell(trim(field)).map(|v| row[j] = v),
                _ => Ok(()),
            })
            .ok()?;
        (n == output_of.len()).then_some(row)
    }

    /// Reads `text` (one record) on the fast path; `None` where it hands the record on.
    fn fast(text: &[u8], output_of: &[usize]) -> Option<Vec<f64>> {
        let width = output_of.iter().filter(|&&j| j != UNUSED).count();
        let tail = output_of
            .iter()
            .rposition(|&j| j != UNUSED)
            .map_or(0, |i| i + 1);
        let mut row = vec![0.0; width];
        plain_record(text, 0, output_of, tail, |j, v| row[j] = v).map(|_| row)
    }

    fn parse(text: &str, n_fields: usize, indices: &[usize]) -> crate::Result<Array2<f64>> {
        let names: Vec<String> = indices.iter().map(|i| format!("c{i}")).collect();
        let parser = RowParser::new(Path::new("t.csv"), n_fields, indices, &names);
        let rows = text
            .lines()
            .filter(|l| !l.trim_matches('\r').is_empty())
            .count();
        let mut out = Array2::zeros((rows, indices.len()));
        parser.parse(text.as_bytes(), 2, out.view_mut(), None)?;
        Ok(out)
    }

    #[test]
    fn ordinary_records_take_the_fast_path_and_the_others_do_not() {
        let used = [0, UNUSED, 1];
        assert_eq!(fast(b"1.5,P1,-2e3\n", &used), Some(vec![1.5, -2e3]));
        assert_eq!(fast(b"1.5,P1,-2e3\r\n", &used), Some(vec![1.5, -2e3]));
        assert_eq!(fast(b"1.5,P1,-2e3", &used), Some(vec![1.5, -2e3]));
        assert_eq!(
            fast(b"1,,2\n", &[UNUSED, 0, UNUSED]),
            None,
            "empty used cell"
        );
        for text in [
            &b"\"1.5\",P1,2\n"[..],
            b"1.5,\"P,1\",2\n",
            b" 1.5,P1,2\n",
            b"1.5 ,P1,2\n",
            b"1.5,P1\r,2\n",
            b"1.5,P\xc3\xa9,2\n",
            b"1.5,P1\n",
            b"1.5,P1,2,3\n",
            b"NaN,P1,2\n",
            b"inf,P1,2\n",
            b"1.5e,P1,2\n",
            b"\n1,P1,2\n",
            b"\r\n1,P1,2\n",
        ] {
            assert_eq!(
                fast(text, &used),
                None,
                "{:?}",
                String::from_utf8_lossy(text)
            );
        }
        assert_eq!(fast(b"1,a,b\n", &[0, UNUSED, UNUSED]), Some(vec![1.0]));
        assert_eq!(fast(b"1,a,\"b\"\n", &[0, UNUSED, UNUSED]), None);
        assert_eq!(fast(b"1,a\n", &[0, UNUSED, UNUSED]), None);
        assert_eq!(fast(b"1,a,b,c\n", &[0, UNUSED, UNUSED]), None);
        assert_eq!(fast("1,a,é\n".as_bytes(), &[0, UNUSED, UNUSED]), None);
    }

    #[test]
    fn the_general_path_takes_over_record_by_record() {
        let text = "1,P1,2\r\n\r\n3,\"P,2\",4\n5,P3,6\n\n7, P4 ,\"8\"\n9,P5,10";
        let out = parse(text, 3, &[2, 0]).unwrap();
        assert_eq!(
            out,
            ndarray::array![[2.0, 1.0], [4.0, 3.0], [6.0, 5.0], [8.0, 7.0], [10.0, 9.0]]
        );
    }

    #[test]
    fn errors_keep_their_line_column_and_text() {
        let at = |text: &str| match parse(text, 3, &[0, 2]) {
            Err(CoreError::BadCell {
                line,
                column,
                problem,
                ..
            }) => (line, column, problem),
            other => panic!("{other:?}"),
        };
        let (line, column, problem) = at("1,a,2\n3,b,4x\n");
        assert_eq!((line, column.as_str()), (3, "c2"));
        assert!(problem.contains("\"4x\" is not a number"), "{problem}");
        let (line, _, problem) = at("1,a,2\r\n\r\n3,b,\r\n");
        assert_eq!(line, 4);
        assert!(problem.contains("empty"), "{problem}");
        let fields = |text: &str| parse(text, 3, &[0, 2]).unwrap_err().to_string();
        assert!(fields("1,a,2\n3,b\n").contains("line 3 has 2 fields"));
        assert!(fields("1,a,2\n3,b,4,5\n").contains("line 3 has 4 fields"));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2_000))]

        /// Random numeric records, with now and then a quote, spaces, a CR, an empty or a text
        /// cell: the fast path, where it takes a record, gives the general path's values bit
        /// for bit, and it takes every record of plain numbers.
        #[test]
        fn the_fast_path_equals_csv_core(
            cells in prop::collection::vec(
                (any::<u64>(), 0usize..12, prop::sample::select(vec!["", "", "", "\"", " ", "\r", "x"])),
                1..8,
            ),
            used in prop::collection::vec(any::<bool>(), 8),
            crlf in any::<bool>(),
        ) {
            let mut text = String::new();
            let mut plain = true;
            for (k, (bits, digits, odd)) in cells.iter().enumerate() {
                let v = f64::from_bits(*bits);
                let v = if v.is_finite() { v } else { *bits as f64 };
                let cell = match digits % 3 {
                    0 => format!("{v}"),
                    1 => format!("{v:.digits$e}"),
                    _ => format!("{v:?}"),
                };
                if k > 0 { text.push(','); }
                match *odd {
                    "\"" => text.push_str(&format!("\"{cell}\"")),
                    "" => text.push_str(&cell),
                    odd => text.push_str(&format!("{cell}{odd}")),
                }
                plain &= odd.is_empty();
            }
            text.push_str(if crlf { "\r\n" } else { "\n" });
            let mut next = 0;
            let output_of: Vec<usize> = (0..cells.len())
                .map(|i| if used[i] { next += 1; next - 1 } else { UNUSED })
                .collect();
            let reference = general(text.as_bytes(), &output_of);
            match fast(text.as_bytes(), &output_of) {
                Some(values) => {
                    let reference = reference.expect("the general path reads it too");
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    prop_assert_eq!(bits(&values), bits(&reference));
                }
                None => prop_assert!(!plain, "{:?} refused", text),
            }
        }
    }
}
