//! Numbers as people read them: a fixed number of decimals for the values tables usually hold,
//! scientific notation for the rest, so a runaway 1e300 prints as `1.0000e300`, not as 300
//! digits.

/// `v` with `decimals` decimals when `|v|` is below 10⁶ (or zero), else in scientific notation
/// with as many decimals; `NaN` and infinities as Rust spells them.
///
/// ```
/// use sins_core::numbers::fixed;
/// assert_eq!(fixed(9.8437, 2), "9.84");
/// assert_eq!(fixed(-1e300, 4), "-1.0000e300");
/// ```
pub fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() || v.abs() < 1e6 {
        format!("{v:.decimals$}")
    } else {
        format!("{v:.decimals$e}")
    }
}

/// `v` with `digits` significant digits (at least 1), trailing zeros trimmed, scientific
/// notation for magnitudes below 10⁻⁴ or from 10⁶ on.
///
/// ```
/// use sins_core::numbers::significant;
/// assert_eq!(significant(2.342681, 6), "2.34268");
/// assert_eq!(significant(-1.5e-7, 3), "-1.50e-7");
/// ```
pub fn significant(v: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { v.to_string() };
    }
    let exp = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&exp) {
        return format!("{:.*e}", digits - 1, v);
    }
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// `v` exactly (the shortest text that reads back as `v`), in exponent form when it is huge
/// or tiny: `1e300`, not three hundred digits.
///
/// ```
/// use sins_core::numbers::brief;
/// assert_eq!(brief(1e300), "1e300");
/// assert_eq!(brief(-1e-7), "-1e-7");
/// assert_eq!(brief(319.5), "319.5");
/// ```
pub fn brief(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `text` as given, unless it is a number printed in more than 20 characters, which
/// [`brief`] then prints: a message's value reads `1e-300`, whatever type carried it.
pub fn brief_text(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if text.len() > 20 => brief(v),
        _ => text,
    }
}

/// `a / b` as an improvement ratio (`"1.23x"`): `"n/a"` when both are zero, `"inf"` when only
/// `b` is, so a perfect fit or an empty error never prints `NaNx`.
pub fn ratio(a: f64, b: f64) -> String {
    if b != 0.0 {
        format!("{}x", fixed(a / b, 2))
    } else if a == 0.0 {
        "n/a".into()
    } else {
        "inf".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A long number's text is shortened to the same value; other texts are kept.
    #[test]
    fn brief_text_shortens_long_numbers_only() {
        assert_eq!(brief_text(1e-300f64.to_string()), "1e-300");
        assert_eq!(brief_text(1e300f64.to_string()), "1e300");
        assert_eq!(brief_text("0.5".into()), "0.5");
        assert_eq!(
            brief_text("18446744073709551615".into()),
            "18446744073709551615"
        );
        assert_eq!(
            brief_text("184467440737095516150".into()),
            "1.844674407370955e20"
        );
        assert_eq!(
            brief_text("x_tx^2 * something long".into()),
            "x_tx^2 * something long"
        );
        for v in [1e-300, -3.7e250, 0.1 + 0.2] {
            assert_eq!(brief(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn fixed_switches_to_scientific_for_huge_values() {
        assert_eq!(fixed(0.0, 4), "0.0000");
        assert_eq!(fixed(999_999.0, 1), "999999.0");
        assert_eq!(fixed(1e6, 1), "1.0e6");
        assert_eq!(fixed(f64::INFINITY, 3), "inf");
        assert!(fixed(-3.2e250, 4).len() < 12);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(2.342681, 6), "2.34268");
        assert_eq!(significant(0.00318, 6), "0.00318");
        assert_eq!(significant(1234567.8, 6), "1.23457e6");
        assert_eq!(significant(1.5e-7, 3), "1.50e-7");
        assert_eq!(significant(5.0, 6), "5");
        assert_eq!(significant(-5.0, 6), "-5");
    }

    #[test]
    fn ratios_never_print_nan() {
        assert_eq!(ratio(9.84, 8.0), "1.23x");
        assert_eq!(ratio(0.0, 0.0), "n/a");
        assert_eq!(ratio(1.0, 0.0), "inf");
    }
}
