//! Deterministic input generation: seed inputs mutated by a generator seeded per input.
//!
//! The mutations are the ones that find bugs in text parsers and numeric code: bit flips,
//! random bytes, deleted, repeated and spliced ranges, and tokens chosen to hit edge cases —
//! numbers at the ends of the `f64` range, NaN and infinity spelled in several ways, integers
//! past `u64::MAX`, signs, quotes, separators, brackets, a byte-order mark, long runs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Longest input the mutator makes: large enough for a CSV of a few hundred rows or a model
/// file, small enough to keep a million inputs in minutes.
pub const MAX_LEN: usize = 64 * 1024;

/// Tokens spliced into inputs: each one an edge case of a parser or of arithmetic.
const TOKENS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "5e-324",
    "1e-320",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e400",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775809",
    "4294967296",
    "1e15",
    "0.5",
    "999999999999",
    "\"",
    "\"\"",
    ",",
    ",,",
    "\n",
    "\r\n",
    "\r",
    " ",
    "\t",
    "{",
    "}",
    "[",
    "]",
    ":",
    "null",
    "true",
    "false",
    "\u{feff}",
    "\\u0000",
    "\\",
    "e",
    "E+",
    ".",
    "-",
    "+",
    "ÿ",
    "\u{10ffff}",
];

/// The generator of input `index` of a run with `seed`: one independent ChaCha stream per
/// input, so input `i` is the same whatever ran before it.
pub fn rng_for(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// Input `index` of a run with `seed` over `seeds`: usually a seed input with 1–8 mutations
/// (fewer more often; sometimes spliced with another), now and then plain random bytes.
pub fn input(seeds: &[Vec<u8>], seed: u64, index: u64) -> Vec<u8> {
    let mut rng = rng_for(seed, index);
    if seeds.is_empty() || rng.random_ratio(1, 16) {
        let len = rng.random_range(0..512);
        return (0..len).map(|_| rng.random()).collect();
    }
    let mut data = seeds[rng.random_range(0..seeds.len())].clone();
    // A few inputs go through unchanged: the seeds themselves must pass.
    if rng.random_ratio(1, 32) {
        return data;
    }
    // 1 mutation half the time, 2 a quarter, … up to 8: most inputs stay close enough to a
    // valid file to reach deep code, some are wrecked.
    let mut n = 1;
    while n < 8 && rng.random_bool(0.5) {
        n += 1;
    }
    for _ in 0..n {
        mutate_once(&mut data, seeds, &mut rng);
    }
    data.truncate(MAX_LEN);
    data
}

fn mutate_once(data: &mut Vec<u8>, seeds: &[Vec<u8>], rng: &mut ChaCha8Rng) {
    let len = data.len();
    let at = |rng: &mut ChaCha8Rng| {
        if len == 0 {
            0
        } else {
            rng.random_range(0..=len)
        }
    };
    match rng.random_range(0..9) {
        // Flip one bit.
        0 if len > 0 => {
            let i = rng.random_range(0..len);
            data[i] ^= 1 << rng.random_range(0..8);
        }
        // Overwrite a byte with an arbitrary one.
        1 if len > 0 => {
            let i = rng.random_range(0..len);
            data[i] = rng.random();
        }
        // Delete a range.
        2 if len > 0 => {
            let start = rng.random_range(0..len);
            let end = rng.random_range(start..=len.min(start + 64));
            data.drain(start..end);
        }
        // Repeat a range (long runs, repeated rows or fields).
        3 if len > 0 => {
            let start = rng.random_range(0..len);
            let end = rng.random_range(start..=len.min(start + 256));
            let chunk = data[start..end].to_vec();
            let times = rng.random_range(1..=16);
            let pos = at(rng);
            for _ in 0..times {
                if data.len() + chunk.len() > MAX_LEN {
                    break;
                }
                data.splice(pos..pos, chunk.iter().copied());
            }
        }
        // Splice in part of another seed.
        4 if !seeds.is_empty() => {
            let other = &seeds[rng.random_range(0..seeds.len())];
            if !other.is_empty() {
                let start = rng.random_range(0..other.len());
                let end = rng.random_range(start..=other.len());
                let pos = at(rng);
                data.splice(pos..pos, other[start..end].iter().copied());
            }
        }
        // Replace a number-looking run with an edge-case token.
        5 => replace_number(data, rng),
        // Insert a token.
        _ => {
            let token = TOKENS[rng.random_range(0..TOKENS.len())].as_bytes();
            let pos = at(rng);
            data.splice(pos..pos, token.iter().copied());
        }
    }
}

/// Replaces one maximal run of number characters (digits, `.`, `e`, signs) with a token, so
/// mutations hit the values of a file and not only its structure.
fn replace_number(data: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    let is_num = |b: u8| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'-' | b'+');
    let starts: Vec<usize> = (0..data.len())
        .filter(|&i| is_num(data[i]) && (i == 0 || !is_num(data[i - 1])))
        .collect();
    if starts.is_empty() {
        return;
    }
    let start = starts[rng.random_range(0..starts.len())];
    let end = (start..data.len())
        .find(|&i| !is_num(data[i]))
        .unwrap_or(data.len());
    let token = TOKENS[rng.random_range(0..TOKENS.len())].as_bytes();
    data.splice(start..end, token.iter().copied());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_deterministic_and_independent_of_order() {
        let seeds = vec![b"a,b\n1,2\n".to_vec(), b"{\"x\": [1, 2.5]}".to_vec()];
        let a: Vec<Vec<u8>> = (0..200).map(|i| input(&seeds, 7, i)).collect();
        let b: Vec<Vec<u8>> = (0..200).rev().map(|i| input(&seeds, 7, i)).collect();
        assert!(a.iter().eq(b.iter().rev()));
        // Different seeds, different inputs; and the mutations do change things.
        assert_ne!(a, (0..200).map(|i| input(&seeds, 8, i)).collect::<Vec<_>>());
        assert!(a.iter().filter(|x| !seeds.contains(x)).count() > 150);
        assert!(a.iter().all(|x| x.len() <= MAX_LEN));
    }
}
