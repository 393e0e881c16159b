//! One cell of a used column: trimmed, parsed to a finite `f64`, or refused with a message; and
//! the quoting of names and text in messages.

/// Longest text quoted back in a message: enough to recognise a cell or a name, never the
/// gigabyte a broken file can hold in one field.
const MAX_QUOTED: usize = 60;

/// Names listed in a message before the rest are counted.
const MAX_LISTED: usize = 20;

/// `text`, cut to [`MAX_QUOTED`] characters with the omitted length said.
pub(crate) fn quoted(text: &str) -> String {
    match text.char_indices().nth(MAX_QUOTED) {
        None => text.to_owned(),
        Some((cut, _)) => format!("{}… ({} bytes in all)", &text[..cut], text.len()),
    }
}

/// The first [`MAX_LISTED`] names, comma-separated, then how many more there are.
pub(crate) fn list_of(names: &[String]) -> String {
    let shown: Vec<String> = names.iter().take(MAX_LISTED).map(|n| quoted(n)).collect();
    match names.len().saturating_sub(MAX_LISTED) {
        0 => shown.join(", "),
        more => format!("{}, … and {more} more", shown.join(", ")),
    }
}

/// A field without its surrounding whitespace, as the `csv` crate's `Trim::All` gives it for a
/// `StringRecord`: ASCII whitespace cut on bytes (the common case, no UTF-8 decoding), then
/// Unicode whitespace (a no-break space) where a non-ASCII byte is left at either end.
/// `field` must be valid UTF-8 (records are checked before their cells are read).
pub(crate) fn trim(field: &[u8]) -> &[u8] {
    let ascii = field.trim_ascii();
    match (ascii.first(), ascii.last()) {
        (Some(&first), Some(&last)) if !first.is_ascii() || !last.is_ascii() => {
            std::str::from_utf8(ascii).map_or(ascii, |s| s.trim().as_bytes())
        }
        _ => ascii,
    }
}

/// The problem with an empty cell, and the usual reason for one.
const EMPTY_CELL: &str = "the cell is empty; every cell of a used column must hold a number \
     (leave out the rows without one first: `sins simulate` leaves a frame's x cells empty when \
     the camera had no estimate, and gives the reason in its `missing` column)";

/// Parses a trimmed cell of a used column.
///
/// `fast_float2` is correctly rounded, so its value is the one `str::parse::<f64>` gives (the
/// tests check it bit for bit); whatever it refuses is handed to `str::parse`, so no text that
/// the standard library reads is ever refused here.
///
/// # Errors
/// The problem, as a sentence naming the cell: empty, not a number, or not finite.
pub(crate) fn parse_cell(cell: &[u8]) -> Result<f64, String> {
    if cell.is_empty() {
        return Err(EMPTY_CELL.into());
    }
    let text = || String::from_utf8_lossy(cell);
    let v = match fast_float2::parse::<f64, _>(cell) {
        Ok(v) => v,
        Err(_) => text()
            .parse::<f64>()
            .map_err(|_| format!("\"{}\" is not a number", quoted(&text())))?,
    };
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("\"{}\" is not a finite number", quoted(&text())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The reference: the rule `Table` had before the fast path, on `str`.
    fn std_parse(cell: &str) -> Result<f64, String> {
        if cell.is_empty() {
            return Err(EMPTY_CELL.into());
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

    fn same(text: &str) {
        let fast = parse_cell(text.as_bytes());
        let reference = std_parse(text);
        match (&fast, &reference) {
            (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{text:?}: {a:e} vs {b:e}"),
            _ => assert_eq!(fast, reference, "{text:?}"),
        }
    }

    #[test]
    fn edge_cases_match_the_standard_library() {
        for text in [
            "0",
            "-0",
            "+0",
            "-0.0",
            "0e0",
            "1e-300",
            "4.9406564584124654e-324",
            "5e-324",
            "2.2250738585072011e-308",
            "2.2250738585072014e-308",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "1e309",
            "1e-400",
            "+1.5",
            ".5",
            "5.",
            "1.e5",
            "1E+5",
            "1e",
            "e5",
            ".",
            "+",
            "-",
            "--1",
            "1..2",
            "0x10",
            "1_000",
            "NaN",
            "nan",
            "-inf",
            "+inf",
            "infinity",
            "Infinity",
            "infx",
            "1,5",
            " 1",
            "1 ",
            "١",
            "0.1000000000000000055511151231257827",
            "123456789012345678901234567890",
            "9007199254740993",
            "1e0000000000000000000001",
            "0.000000000000000000000000000000000000000000001e45",
        ] {
            same(text);
        }
    }

    #[test]
    fn messages_name_the_problem() {
        assert!(parse_cell(b"").unwrap_err().contains("empty"));
        assert!(
            parse_cell(b"five")
                .unwrap_err()
                .contains("\"five\" is not a number")
        );
        assert!(
            parse_cell(b"NaN")
                .unwrap_err()
                .contains("not a finite number")
        );
        let long = "7".repeat(100) + "x";
        let e = parse_cell(long.as_bytes()).unwrap_err();
        assert!(e.contains("(101 bytes in all)") && e.len() < 120, "{e}");
    }

    #[test]
    fn trim_is_the_csv_crates() {
        assert_eq!(trim(b" \t1.5\r "), b"1.5");
        assert_eq!(trim("\u{a0}2\u{a0}".as_bytes()), b"2");
        assert_eq!(trim("é ".as_bytes()), "é".as_bytes());
        assert_eq!(trim(b"   "), b"");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// Random finite doubles (every exponent, subnormals, both zeros) printed in the
        /// formats a CSV writer uses.
        #[test]
        fn random_doubles_parse_bit_for_bit(bits in any::<u64>(), digits in 0usize..25) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            for text in [
                format!("{v}"), format!("{v:?}"), format!("{v:e}"), format!("{v:E}"),
                format!("{v:+}"), format!("{v:.digits$e}"), format!("{v:.17e}"),
                format!("{:.digits$}", v / 1e280_f64.max(v.abs())),
            ] {
                same(&text);
            }
        }

        /// Numbers with many digits and every exponent, written digit by digit.
        #[test]
        fn long_decimals_parse_bit_for_bit(
            sign in prop::sample::select(vec!["", "+", "-"]),
            int in "[0-9]{0,30}", frac in "[0-9]{0,40}", exp in -350i32..350,
            dot in any::<bool>(), e in prop::sample::select(vec!["", "e", "E", "e+"]),
        ) {
            let mut text = format!("{sign}{int}");
            if dot { text.push('.'); text.push_str(&frac); }
            if !e.is_empty() { text.push_str(&format!("{e}{exp}")); }
            same(&text);
        }

        /// Any short text of number-like characters: accepted and refused alike.
        #[test]
        fn number_like_text_is_judged_alike(text in "[-+.eE0-9infatyINFATY ]{0,12}") {
            same(&text);
        }
    }
}
