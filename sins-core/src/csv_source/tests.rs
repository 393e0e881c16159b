//! The chunked reader against independent references: the values a generated file was written
//! from, the `csv` crate with `str::parse` (the path `Table` used before), and line numbers
//! counted on the text itself.

use std::path::Path;

use proptest::prelude::*;

use super::*;
use crate::Table;

/// splitmix64: the generator's own seeded randomness.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn chance(&mut self, percent: usize) -> bool {
        self.below(100) < percent
    }

    fn pick<'a>(&mut self, options: &[&'a str]) -> &'a str {
        options[self.below(options.len())]
    }
}

/// A generated CSV file and what reading it must give.
struct Generated {
    text: String,
    /// The numeric columns, in the order they are requested (not the file's).
    requested: Vec<String>,
    /// `rows × requested` values the numeric cells were printed from.
    values: Vec<Vec<f64>>,
}

fn number(rng: &mut Rng) -> f64 {
    loop {
        let v = match rng.below(4) {
            0 => f64::from_bits(rng.next()),
            1 => (rng.next() as f64 / u64::MAX as f64 - 0.5) * 4000.0,
            2 => (rng.below(2001) as f64 - 1000.0) / 8.0,
            _ => *[0.0, -0.0, 5e-324, 1e-300, 2.2250738585072014e-308, f64::MAX]
                .get(rng.below(6))
                .unwrap_or(&0.0),
        };
        if v.is_finite() {
            return v;
        }
    }
}

/// A number printed as a CSV writer might: shortest, exponent, leading `+`, padded, quoted.
fn number_cell(rng: &mut Rng, v: f64) -> String {
    let printed = match rng.below(5) {
        0 => format!("{v}"),
        1 => format!("{v:?}"),
        2 => format!("{v:e}"),
        3 => format!("{v:E}"),
        _ if v.is_sign_positive() => format!("+{v:?}"),
        _ => format!("{v:?}"),
    };
    let pad = |rng: &mut Rng| rng.pick(&["", "", " ", "\t", "  "]).to_owned();
    let padded = format!("{}{printed}{}", pad(rng), pad(rng));
    if rng.chance(20) {
        format!("\"{padded}\"")
    } else {
        padded
    }
}

/// Text no used column holds: a label, nothing, or a quoted field with a separator, doubled
/// quotes and a line break.
fn text_cell(rng: &mut Rng) -> String {
    rng.pick(&[
        "P1",
        "",
        "stop 2",
        "\"a,b\"",
        "\"say \"\"hi\"\"\"",
        "\"two\nlines\"",
        "\"crlf\r\ninside\"",
        "x\"y",
        "é",
    ])
    .to_owned()
}

fn generate(seed: u64) -> Generated {
    let mut rng = Rng(seed);
    let (n_numeric, n_text) = (1 + rng.below(4), rng.below(3));
    let n_rows = 1 + rng.below(30);
    // Which file columns hold numbers, and the order they are asked for in.
    let mut kinds: Vec<Option<usize>> =
        (0..n_numeric).map(Some).chain(vec![None; n_text]).collect();
    for i in (1..kinds.len()).rev() {
        kinds.swap(i, rng.below(i + 1));
    }
    let names: Vec<String> = (0..kinds.len()).map(|i| format!("c{i}")).collect();
    let mut requested = vec![String::new(); n_numeric];
    for (name, kind) in names.iter().zip(&kinds) {
        if let Some(k) = kind {
            requested[*k] = name.clone();
        }
    }
    let ending = |rng: &mut Rng| rng.pick(&["\n", "\n", "\r\n", "\r"]).to_owned();
    let header: Vec<String> = names
        .iter()
        .map(|n| {
            if rng.chance(20) {
                format!("\"{n}\"")
            } else {
                n.clone()
            }
        })
        .collect();
    let mut text = header.join(",") + &ending(&mut rng);
    let mut values = Vec::new();
    for row in 0..n_rows {
        if rng.chance(10) {
            text += &ending(&mut rng);
        }
        let mut row_values = vec![0.0; n_numeric];
        let cells: Vec<String> = kinds
            .iter()
            .map(|kind| match kind {
                Some(k) => {
                    row_values[*k] = number(&mut rng);
                    number_cell(&mut rng, row_values[*k])
                }
                None => text_cell(&mut rng),
            })
            .collect();
        text += &cells.join(",");
        if row + 1 < n_rows || rng.chance(70) {
            text += &ending(&mut rng);
        }
        values.push(row_values);
    }
    Generated {
        text,
        requested,
        values,
    }
}

/// The 1-based line of each data row, counted on the text: each `\n`, and each `\r` not before a
/// `\n`, is a line break; a row starts at its first byte after the previous row's terminator
/// and the blank lines after it.
fn lines_of(text: &str, n_rows: usize) -> Vec<u64> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let mut starts = Vec::new();
    let mut record = csv::ByteRecord::new();
    // The csv crate tells where each record's reading started (at the blank lines before it).
    rdr.headers().unwrap();
    let mut at = rdr.position().byte() as usize;
    while rdr.read_byte_record(&mut record).unwrap() {
        let bytes = text.as_bytes();
        while matches!(bytes[at], b'\n' | b'\r') {
            at += 1;
        }
        starts.push(at);
        at = rdr.position().byte() as usize;
    }
    assert_eq!(starts.len(), n_rows);
    let bytes = text.as_bytes();
    starts
        .iter()
        .map(|&s| {
            let breaks = (0..s)
                .filter(|&i| {
                    bytes[i] == b'\n' || (bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n'))
                })
                .count();
            1 + breaks as u64
        })
        .collect()
}

/// The old path: the `csv` crate's trimmed string records and `str::parse`.
fn old_path(text: &str, requested: &[String]) -> Vec<Vec<f64>> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = rdr.headers().unwrap().clone();
    let index: Vec<usize> = requested
        .iter()
        .map(|n| headers.iter().position(|h| h == n).unwrap())
        .collect();
    rdr.records()
        .map(|r| {
            let r = r.unwrap();
            index
                .iter()
                .map(|&i| r[i].parse::<f64>().unwrap())
                .collect()
        })
        .collect()
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect()
}

fn rows_of(data: &Array2<f64>) -> Vec<Vec<f64>> {
    data.rows().into_iter().map(|r| r.to_vec()).collect()
}

/// All chunks of `source`'s rows `range`, joined: rows, lines, first rows; read on the global
/// pool (records cut ahead, then parsed in parallel) and on one thread (framed as they are
/// parsed), which must agree bit for bit, errors included.
fn read_all(
    source: &CsvSource,
    names: &[String],
    range: Range<usize>,
    rows_per_chunk: usize,
) -> Result<(Vec<Vec<f64>>, Vec<u64>)> {
    let parallel = read_chunks(source, names, range.clone(), rows_per_chunk);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let alone = one.install(|| read_chunks(source, names, range, rows_per_chunk));
    match (&parallel, &alone) {
        (Ok((rows, lines)), Ok((alone_rows, alone_lines))) => {
            assert_eq!(bits(rows), bits(alone_rows));
            assert_eq!(lines, alone_lines);
        }
        (Err(e), Err(alone_e)) => assert_eq!(e.to_string(), alone_e.to_string()),
        _ => panic!("one thread disagrees: {parallel:?} against {alone:?}"),
    }
    parallel
}

/// All chunks of `source`'s rows `range` on the current pool, joined: rows, lines, first rows.
fn read_chunks(
    source: &CsvSource,
    names: &[String],
    range: Range<usize>,
    rows_per_chunk: usize,
) -> Result<(Vec<Vec<f64>>, Vec<u64>)> {
    let (mut rows, mut lines) = (Vec::new(), Vec::new());
    let mut expected_first = range.start;
    for chunk in source.chunks_in(names, range, rows_per_chunk)? {
        let chunk = chunk?;
        assert_eq!(chunk.first_row(), expected_first);
        assert!(chunk.data().nrows() <= rows_per_chunk && chunk.data().nrows() > 0);
        assert!(chunk.data().is_standard_layout() || chunk.data().t().is_standard_layout());
        expected_first = chunk.rows().end;
        lines.extend((0..chunk.data().nrows()).map(|i| chunk.line(i)));
        rows.extend(rows_of(chunk.data()));
    }
    Ok((rows, lines))
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("data.csv");
    std::fs::write(&path, text).unwrap();
    path
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn chunks_equal_the_written_values_and_the_old_path(
        seed in any::<u64>(), from in 0usize..40, len in 0usize..40,
    ) {
        let g = generate(seed);
        let n = g.values.len();
        let dir = tempfile::tempdir().unwrap();
        let path = write(dir.path(), &g.text);
        let lines = lines_of(&g.text, n);
        prop_assert_eq!(bits(&old_path(&g.text, &g.requested)), bits(&g.values));

        let table = Table::read(&path).unwrap();
        prop_assert_eq!(bits(&rows_of(&table.columns(&g.requested).unwrap())), bits(&g.values));
        prop_assert_eq!((0..n).map(|i| table.line(i)).collect::<Vec<_>>(), lines.clone());

        let source = CsvSource::open(&path).unwrap();
        prop_assert_eq!(source.count_rows().unwrap(), n);
        for rows_per_chunk in 1..=n + 1 {
            let (rows, got_lines) = read_all(&source, &g.requested, 0..usize::MAX, rows_per_chunk)
                .unwrap();
            prop_assert_eq!(bits(&rows), bits(&g.values));
            prop_assert_eq!(&got_lines, &lines);
        }
        // A row range: the rows skipped are only framed, the rest read as before.
        let range = from.min(n)..(from + len).min(n);
        let (rows, got_lines) = read_all(&source, &g.requested, from..from + len, 1 + len % 7)
            .unwrap();
        prop_assert_eq!(bits(&rows), bits(&g.values[range.clone()]));
        prop_assert_eq!(&got_lines[..], &lines[range]);
    }

    #[test]
    fn a_bad_cell_is_reported_on_its_line_in_any_chunk(
        seed in any::<u64>(), bad in prop::sample::select(vec!["x1", "", "NaN", "-inf", "1e999", "\"\""]),
        row_pick in any::<usize>(), col_pick in any::<usize>(),
    ) {
        let g = generate(seed);
        let n = g.values.len();
        let (row, col) = (row_pick % n, col_pick % g.requested.len());
        // Rewrite the file with that cell replaced, through the csv crate.
        let mut rdr = csv::ReaderBuilder::new().from_reader(g.text.as_bytes());
        let headers = rdr.headers().unwrap().clone();
        let at = headers.iter().position(|h| h == g.requested[col]).unwrap();
        // An empty cell alone on its line would be a blank line, not a row.
        let bad = if bad.is_empty() && headers.len() == 1 { "\"\"" } else { bad };
        let mut text = headers.iter().collect::<Vec<_>>().join(",") + "\n";
        for (i, r) in rdr.records().enumerate() {
            let r = r.unwrap();
            let cells: Vec<String> = r.iter().enumerate().map(|(j, c)| {
                if i == row && j == at { bad.to_string() } else { format!("\"{}\"", c.replace('"', "\"\"")) }
            }).collect();
            text += &(cells.join(",") + "\r\n");
        }
        let lines = lines_of(&text, n);
        let dir = tempfile::tempdir().unwrap();
        let path = write(dir.path(), &text);
        let expected = Table::read(&path).unwrap().columns(&g.requested).unwrap_err().to_string();
        prop_assert!(
            expected.contains(&format!("line {}, column \"{}\"", lines[row], g.requested[col])),
            "{}", expected
        );
        let source = CsvSource::open(&path).unwrap();
        for rows_per_chunk in 1..=n + 1 {
            let e = read_all(&source, &g.requested, 0..usize::MAX, rows_per_chunk).unwrap_err();
            prop_assert_eq!(e.to_string(), expected.clone());
        }
    }
}

#[test]
fn header_and_structure_errors_are_tables() {
    let dir = tempfile::tempdir().unwrap();
    let open = |text: &str| CsvSource::open(write(dir.path(), text)).map(|_| ());
    let table = |text: &str| Table::read(write(dir.path(), text)).map(|_| ());
    for text in ["", "a,,b\n1,2,3\n", "a,a\n1,2\n", "a,b\n", "a,b\n\r\n\n"] {
        let (a, b) = (open(text).unwrap_err(), table(text).unwrap_err());
        assert_eq!(a.to_string(), b.to_string(), "{text:?}");
    }
    assert!(matches!(open("a,b\n\n"), Err(CoreError::Empty(_))));
    // Ragged and non-UTF-8 rows: Table refuses them when reading, chunks when they reach them.
    let names = vec!["a".to_string()];
    for (text, needle) in [
        (
            &b"a,b\n1,2\n3\n"[..],
            "line 3 has 1 field but the header has 2; every row needs one field per column",
        ),
        (
            b"a,b\n1,2\n# note\n3,4\n",
            "line 3 has 1 field but the header has 2; every row needs one field per column (it \
             looks like a comment",
        ),
        (
            b"a,b\n1,2\n\"3,4\n5,6\n",
            "(a quote opened there is never closed",
        ),
        (b"a,b\r\n1,2\r\n3,4,5\r\n", "line 3 has 3 fields"),
        (b"a,b\n\"1\n\",2\n3,\xff\n", "line 4 is not valid UTF-8"),
    ] {
        let path = dir.path().join("bad.csv");
        std::fs::write(&path, text).unwrap();
        let e = Table::read(&path).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
        let source = CsvSource::open(&path).unwrap();
        let e = read_all(&source, &names, 0..usize::MAX, 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{e}");
    }
    let source = CsvSource::open(write(dir.path(), "a,b\n1,2\n")).unwrap();
    assert!(source.chunks(&names, 0).is_err());
    let e = source
        .chunks(&["c".to_string()], 1)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("\"c\"") && e.contains("a, b"), "{e}");
}

#[test]
fn a_consumer_may_stop_early() {
    let g = generate(11);
    let dir = tempfile::tempdir().unwrap();
    let source = CsvSource::open(write(dir.path(), &g.text)).unwrap();
    let first = source
        .chunks(&g.requested, 1)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(bits(&rows_of(first.data())), bits(&g.values[..1]));
}

/// Long plain runs, then a quoted record late in the file (across a chunk's end), CRLF lines
/// and blank lines: the bulk framing and the fast parse hand over to csv-core and back.
#[test]
fn a_late_quote_and_crlf_lines_between_plain_runs() {
    let mut text = String::from("a,b,c\n");
    let mut expected = Vec::new();
    for i in 0..300 {
        let (a, c) = (i as f64 * 0.25, -(i as f64) / 3.0);
        match i {
            250 => text.push_str(&format!("\"{a}\",\"x,\ny\",{c:?}\n")),
            260..=270 => text.push_str(&format!("{a},t,{c:?}\r\n\r\n")),
            _ => text.push_str(&format!("{a},t,{c:?}\n")),
        }
        expected.push(vec![c, a]);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), &text);
    let names = ["c".to_string(), "a".to_string()];
    let source = CsvSource::open(&path).unwrap();
    // usize::MAX: one chunk, framed before it is parsed on one thread too.
    for rows_per_chunk in [1, 97, 300, usize::MAX] {
        let (rows, lines) = read_all(&source, &names, 0..usize::MAX, rows_per_chunk).unwrap();
        assert_eq!(
            bits(&rows),
            bits(&expected),
            "{rows_per_chunk} rows per chunk"
        );
        assert_eq!(
            lines,
            lines_of(&text, 300),
            "{rows_per_chunk} rows per chunk"
        );
    }
    assert_eq!(source.count_rows().unwrap(), 300);
}
