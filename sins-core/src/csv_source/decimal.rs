//! A plain decimal cell parsed straight from the record's bytes, for the common case of CSV
//! numbers: at most 19 digits, a decimal exponent in the range where the powers of five are
//! exact, the cell ending at a separator.
//!
//! `fast-float2` reads such a number digit by digit, with a branch per digit whose outcome
//! depends on the data; here the digits are read eight at a time (SWAR), their count found from
//! a bit mask, so a cell costs a few loads and multiplications and no unpredictable loop. The
//! value is then Eisel and Lemire's (the algorithm `fast-float2` and the standard library use),
//! restricted to decimal exponents in `-27..=55`, where the 128-bit powers of five are exact or
//! rounded up by one unit and the algorithm never needs its slow path — so it is exact, as
//! `str::parse::<f64>` gives it; the table is computed at compile time. Clinger's fast path
//! (one exact multiplication or division when the digits fit 53 bits) was tried before it and
//! did not pay: whether a 16- or 17-digit cell takes it is a branch the data decides, and
//! Eisel–Lemire alone was faster on the benchmark's file.
//!
//! Anything else — a `+` sign, more than 19 digits (leading zeros counted), an exponent out of
//! that range or with more than three digits, no digit, the cell not ending at `,`, `\n`, `\r`
//! or within 64 bytes of the end of the buffer — is `None`, for the caller's general parser.

/// Smallest and largest decimal exponent handled: the range in which Eisel–Lemire's 128-bit
/// product decides the rounding alone (`fast-float2`'s "safe exponent" range).
const MIN_Q: i32 = -27;
const MAX_Q: i32 = 55;

/// Bytes that must follow a cell's start: room for every word load of a cell that is taken.
const LOOKAHEAD: usize = 64;

/// Digits read into one mantissa at most: 10¹⁹ − 1 fits a `u64`.
const MAX_DIGITS: usize = 19;

/// 10ⁿ for the digits of one word.
const POW10_WORD: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// Parses the number that starts at `bytes[start]` if it is a plain decimal that ends at a
/// separator (`,`, `\n`, `\r`): its value, equal bit for bit to `str::parse::<f64>` of the cell,
/// and its length. `None` for anything else (see the module's documentation).
#[inline]
pub(crate) fn plain_decimal(bytes: &[u8], start: usize) -> Option<(f64, usize)> {
    let window = bytes.get(start..start.checked_add(LOOKAHEAD)?)?;
    let negative = window[0] == b'-';
    let mut p = usize::from(negative);
    // The integer part: fewer than 8 digits (longer ones are left to the general parser).
    let (mut mantissa, int_digits) = word_digits(window, p);
    if int_digits == 8 {
        return None;
    }
    p += int_digits;
    let mut digits = int_digits;
    let mut q = 0_i32;
    if window[p] == b'.' {
        p += 1;
        loop {
            let (value, n) = word_digits(window, p);
            mantissa = mantissa.wrapping_mul(POW10_WORD[n]).wrapping_add(value);
            digits += n;
            p += n;
            q -= n as i32;
            if digits > MAX_DIGITS {
                return None;
            }
            if n < 8 {
                break;
            }
        }
    }
    if digits == 0 {
        return None;
    }
    if window[p] | 0x20 == b'e' {
        let (exponent, n) = exponent(&window[p + 1..])?;
        q += exponent;
        p += 1 + n;
    }
    if !matches!(window[p], b',' | b'\n' | b'\r') {
        return None;
    }
    let magnitude = if mantissa == 0 {
        0.0
    } else {
        eisel_lemire(mantissa, q)?
    };
    Some((if negative { -magnitude } else { magnitude }, p))
}

/// The value and number (0 to 8) of the decimal digits that start `window[at..]`, read as one
/// little-endian word.
#[inline(always)]
fn word_digits(window: &[u8], at: usize) -> (u64, usize) {
    let word = u64::from_le_bytes(window[at..at + 8].try_into().expect("8 bytes"));
    // Digits become 0..=9; every other byte is 10 or more, or has its top bit set. Adding 0x76
    // sets the top bit of a byte ≥ 10; a carry out of a byte only reaches bytes after the first
    // non-digit, which the count ignores.
    let values = word ^ 0x3030_3030_3030_3030;
    let non_digits = (values.wrapping_add(0x7676_7676_7676_7676) | values) & 0x8080_8080_8080_8080;
    let n = (non_digits.trailing_zeros() / 8) as usize;
    // The n digits moved to the top bytes, zeros (leading zero digits) below them.
    let aligned = (u128::from(values) << (64 - 8 * n)) as u64;
    (eight_digits(aligned), n)
}

/// The number written by eight digit values (0..=9), the first in the lowest byte.
#[inline(always)]
fn eight_digits(v: u64) -> u64 {
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    const MUL1: u64 = 0x000F_4240_0000_0064; // 100 + (1_000_000 << 32)
    const MUL2: u64 = 0x0000_2710_0000_0001; // 1 + (10_000 << 32)
    let v = v * 10 + (v >> 8); // pairs of digits
    let v1 = (v & MASK).wrapping_mul(MUL1);
    let v2 = ((v >> 16) & MASK).wrapping_mul(MUL2);
    u64::from((v1.wrapping_add(v2) >> 32) as u32)
}

/// An exponent after the `e`: optional sign, one to three digits; its value and length.
#[inline]
fn exponent(text: &[u8]) -> Option<(i32, usize)> {
    let negative = text[0] == b'-';
    let signed = usize::from(negative || text[0] == b'+');
    let digits = text[signed..]
        .iter()
        .take(4)
        .take_while(|b| b.is_ascii_digit())
        .count();
    if !(1..=3).contains(&digits) {
        return None;
    }
    let value = text[signed..signed + digits]
        .iter()
        .fold(0, |acc, &b| acc * 10 + i32::from(b - b'0'));
    Some((if negative { -value } else { value }, signed + digits))
}

/// Eisel–Lemire: `mantissa × 10^q` (mantissa not 0) correctly rounded, for `q` in
/// `MIN_Q..=MAX_Q` (`fast-float2`'s `compute_float` for `f64`, without the cases of subnormal,
/// infinite or undecided results, which cannot arise in that range with at most 19 digits).
#[inline]
fn eisel_lemire(mantissa: u64, q: i32) -> Option<f64> {
    const MANTISSA_BITS: u32 = 52;
    const MINIMUM_EXPONENT: i32 = -1023;
    if !(MIN_Q..=MAX_Q).contains(&q) {
        return None;
    }
    let lz = mantissa.leading_zeros();
    let w = mantissa << lz;
    let (hi5, lo5) = POWERS_OF_FIVE[(q - MIN_Q) as usize];
    // The product w × 5^q to 128 bits; the second half of the power of five is only needed
    // when the first product's low bits could carry into the kept ones.
    let mask = u64::MAX >> (MANTISSA_BITS + 3);
    let (mut lo, mut hi) = full_product(w, hi5);
    if hi & mask == mask {
        let (_, second_hi) = full_product(w, lo5);
        lo = lo.wrapping_add(second_hi);
        if second_hi > lo {
            hi += 1;
        }
    }
    let upper_bit = (hi >> 63) as u32;
    let shift = upper_bit + 64 - MANTISSA_BITS - 3;
    let mut m = hi >> shift;
    // ⌊log2(10^q)⌋ + 63 by the fixed-point product of fast-float's `power`.
    let log2 = ((q.wrapping_mul(152_170 + 65_536)) >> 16) + 63;
    let mut power2 = log2 + upper_bit as i32 - lz as i32 - MINIMUM_EXPONENT;
    if power2 <= 0 {
        return None;
    }
    // An exact halfway case rounds to even.
    if lo <= 1 && (-4..=23).contains(&q) && m & 3 == 1 && (m << shift) == hi {
        m &= !1;
    }
    m += m & 1;
    m >>= 1;
    if m >= 2 << MANTISSA_BITS {
        m = 1 << MANTISSA_BITS;
        power2 += 1;
    }
    m &= !(1 << MANTISSA_BITS);
    if power2 >= 0x7FF {
        return None;
    }
    Some(f64::from_bits(m | (power2 as u64) << MANTISSA_BITS))
}

#[inline(always)]
fn full_product(a: u64, b: u64) -> (u64, u64) {
    let r = u128::from(a) * u128::from(b);
    (r as u64, (r >> 64) as u64)
}

/// `5^q` for `q` in `MIN_Q..=MAX_Q`, normalised to 128 bits (top bit set), as (high, low) words:
/// exact for `q ≥ 0` (5⁵⁵ < 2¹²⁸), `⌊2^b / 5^-q⌋ + 1` with `b` putting it in `[2¹²⁷, 2¹²⁸)` for
/// `q < 0` — the entries of the Eisel–Lemire table.
const POWERS_OF_FIVE: [(u64, u64); (MAX_Q - MIN_Q + 1) as usize] = {
    let mut table = [(0, 0); (MAX_Q - MIN_Q + 1) as usize];
    let mut q = MIN_Q;
    while q <= MAX_Q {
        let c: u128 = if q >= 0 {
            let p = 5_u128.pow(q as u32);
            p << p.leading_zeros()
        } else {
            // 5^k < 2⁶³ for k ≤ 27; z = ⌈log2 5^k⌉, so 2^(z+127) / 5^k lies in [2¹²⁷, 2¹²⁸).
            let d = 5_u64.pow((-q) as u32) as u128;
            let z = 128 - (d - 1).leading_zeros();
            // ⌊2^(z+127) / d⌋ as ⌊2^(z+63) / d⌋ · 2⁶⁴ + ⌊r · 2⁶⁴ / d⌋ (r < d < 2⁶⁴).
            let high = 1_u128 << (z + 63);
            let (quotient, rest) = (high / d, high % d);
            (quotient << 64) + ((rest << 64) / d) + 1
        };
        table[(q - MIN_Q) as usize] = ((c >> 64) as u64, c as u64);
        q += 1;
    }
    table
};

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `text` as a cell followed by a separator and padding, parsed here; `None` if declined.
    fn parsed(text: &str) -> Option<f64> {
        let mut bytes = text.as_bytes().to_vec();
        bytes.push(b',');
        bytes.extend_from_slice(&[b'0'; LOOKAHEAD]);
        let (v, n) = plain_decimal(&bytes, 0)?;
        assert_eq!(n, text.len(), "{text:?}: length");
        Some(v)
    }

    /// Taken here, the value is `str::parse`'s bit for bit.
    fn same_if_taken(text: &str) -> bool {
        match parsed(text) {
            Some(v) => {
                let reference: f64 = text.parse().expect("a number");
                assert_eq!(v.to_bits(), reference.to_bits(), "{text:?}");
                true
            }
            None => false,
        }
    }

    #[test]
    fn the_table_is_fast_floats() {
        // Entries of fast-float2's POWER_OF_FIVE_128 (itself checked against a big-integer
        // computation there).
        for (q, entry) in [
            (-27, (0x9e74d1b791e07e48, 0x775ea264cf55347e)),
            (-13, (0xe12e13424bb40e13, 0x2865a5f206b06fba)),
            (-1, (0xcccccccccccccccc, 0xcccccccccccccccd)),
            (0, (0x8000000000000000, 0x0)),
            (1, (0xa000000000000000, 0x0)),
            (27, (0xcecb8f27f4200f3a, 0x0)),
            (55, (0xd0cf4b50cfe20765, 0xfff4b4e3f741cf6d)),
        ] {
            assert_eq!(POWERS_OF_FIVE[(q - MIN_Q) as usize], entry, "5^{q}");
        }
    }

    #[test]
    fn hard_cases_match_the_standard_library() {
        for text in [
            "0",
            "-0",
            "0.0",
            "-0.000",
            "1",
            "-1",
            "9007199254740992",
            "9007199254740993",
            "9007199254740993.0",
            "18014398509481985",
            "123456789012345678",
            "1234567890123456789",
            "0.1",
            "0.3",
            "0.1000000000000000055511151231257827",
            "2.2250738585072014e-30",
            "1.7976931348623157e30",
            "4.35e-27",
            "9.999999999999999999e-9",
            "9.999999999999999999e-10",
            "9.999999999999999999e73",
            "9.999999999999999999e74",
            "1e55",
            "1e-27",
            "5e-27",
            "7.3177701707893310e15",
            "2.5",
            "3.5",
            "9007199254740993e-4",
            "1.00000000000000011102230246251565404236316680908203125",
            "1.00000000000000011102230246251565404236316680908203124",
            "123.45678901234567",
            "-1234.5678901234567",
            "0.06123456789012345",
            "1e22",
            "1e23",
            "8.98846567431158e307",
            ".5",
            "5.",
            "1.e5",
            "1E+5",
            "1e-005",
        ] {
            same_if_taken(text);
        }
        for taken in [
            "0",
            "-1.5",
            "123.45678901234567",
            "0.06123456789012345",
            "1e55",
            "9.999999999999999999e-9",
            "9.999999999999999999e73",
            "5e-27",
            ".5",
            "5.",
        ] {
            assert!(same_if_taken(taken), "{taken:?} declined");
        }
    }

    #[test]
    fn unusual_cells_are_declined() {
        for text in [
            "", "-", ".", "+1", "1e", "1e+", "1e1000", "1e-28", "1e56", "12345678", "1x", "1.5.2",
            "1 ", "- 1", "NaN", "inf", "1_0",
        ] {
            assert_eq!(parsed(text), None, "{text:?}");
        }
        assert_eq!(parsed("12345678901234567890"), None, "20 digits");
        assert_eq!(
            parsed("0.0000000000000000001"),
            None,
            "20 digits with zeros"
        );
        // Too close to the end of the buffer for the word loads.
        assert_eq!(plain_decimal(b"1.5,", 0), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(50_000))]

        /// Random doubles as `{}` and `{:e}` print them (and shortened): taken whenever they
        /// have few enough digits and a moderate exponent, and then exact.
        #[test]
        fn random_doubles_are_exact(bits in any::<u64>(), digits in 0usize..19, scale in -30i32..60) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            // A value of moderate magnitude, so that most are taken.
            let moderate = (v.abs().log10().fract() * 10f64.powi(scale % 20)).copysign(v);
            for x in [v, moderate] {
                for text in [format!("{x}"), format!("{x:e}"), format!("{x:.digits$e}"),
                             format!("{x:.digits$}")] {
                    same_if_taken(&text);
                }
            }
        }

        /// Digit strings of every length and exponent in and around the range.
        #[test]
        fn decimals_of_every_exponent_are_exact(
            int in "[0-9]{0,7}", frac in "[0-9]{0,19}", exp in -40i32..70, e in any::<bool>(),
            negative in any::<bool>(),
        ) {
            let mut text = format!("{}{int}.{frac}", if negative { "-" } else { "" });
            if e {
                text.push_str(&format!("e{exp}"));
            }
            if !int.is_empty() || !frac.is_empty() {
                same_if_taken(&text);
            }
        }
    }
}
