//! Numbers in and out of the probe, without allocation.

/// A field as a finite `f64`, in the syntax of `str::parse::<f64>`: an
/// optional sign, digits with an optional `.` (`5.` and `.5` too), an
/// optional exponent. Hexadecimal, `inf`, `nan` and anything else are
/// `None`. The field is already trimmed.
#[inline]
pub(super) fn parse_finite(field: &[u8]) -> Option<f64> {
    parse_number_prefix(field)
        .filter(|&(_, len)| len == field.len())
        .map(|(number, _)| number.value())
        .filter(|value| value.is_finite())
}

/// A parsed number as `numerator / denominator`, both exact doubles, so
/// that the one division that makes it is correctly rounded. Kept apart so
/// that a row's twelve divisions can run side by side instead of each
/// stalling its own check.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Fraction {
    numerator: f64,
    denominator: f64,
}

impl Fraction {
    /// The number.
    #[inline]
    pub(super) fn value(self) -> f64 {
        self.numerator / self.denominator
    }
}

/// The number at the start of `bytes` and its length in bytes, as
/// `str::parse::<f64>` reads it (the longest prefix that parses; `inf` and
/// `nan` too, for the caller to reject).
///
/// Plain decimals (`-3523.34`: at most 19 digits, no exponent) take Clinger's
/// fast path: the digits as an integer `m ≤ 2⁵³` and `10^f` for `f ≤ 22`
/// fraction digits are exact doubles, so `m / 10^f` is correctly rounded, the
/// same double as any exact parser's. Everything else goes to `fast-float2`
/// (Eisel–Lemire, the algorithm of `std`'s parser, on bytes: twice as fast
/// as `str::parse` on these fields, measured).
#[inline]
pub(super) fn parse_number_prefix(bytes: &[u8]) -> Option<(Fraction, usize)> {
    if let Some(parsed) = parse_plain_decimal(bytes) {
        return Some(parsed);
    }
    parse_general(bytes)
}

/// Out of line, so that the fast path stays small enough to inline.
#[cold]
#[inline(never)]
fn parse_general(bytes: &[u8]) -> Option<(Fraction, usize)> {
    let (value, len) = fast_float2::parse_partial::<f64, _>(bytes).ok()?;
    Some((
        Fraction {
            numerator: value,
            denominator: 1.0,
        },
        len,
    ))
}

/// Exact powers of ten, 10⁰ to 10²².
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Clinger's fast path for `[+-]digits[.digits]`; `None` when the number
/// has an exponent, too many digits, or none (the general parser decides).
#[inline]
fn parse_plain_decimal(bytes: &[u8]) -> Option<(Fraction, usize)> {
    let negative = bytes.first() == Some(&b'-');
    let start = usize::from(matches!(bytes.first(), Some(b'-' | b'+')));
    let (mut mantissa, mut pos) = digit_run(bytes, start, 0);
    let mut digits = pos - start;
    let mut fraction_digits = 0;
    if bytes.get(pos) == Some(&b'.') {
        let fraction_start = pos + 1;
        (mantissa, pos) = digit_run(bytes, fraction_start, mantissa);
        fraction_digits = pos - fraction_start;
        digits += fraction_digits;
    }
    // Beyond 19 digits the mantissa may have wrapped: refused here.
    if digits == 0
        || digits > 19
        || mantissa > 1 << 53
        || fraction_digits >= POWERS_OF_TEN.len()
        || matches!(bytes.get(pos), Some(b'e' | b'E'))
    {
        return None;
    }
    let magnitude = mantissa as f64;
    Some((
        Fraction {
            numerator: if negative { -magnitude } else { magnitude },
            denominator: POWERS_OF_TEN[fraction_digits],
        },
        pos,
    ))
}

/// The digits from `pos` on, appended to `mantissa` (wrapping: the caller
/// refuses more than 19 digits); the new mantissa and the position after
/// them.
#[inline]
fn digit_run(bytes: &[u8], mut pos: usize, mut mantissa: u64) -> (u64, usize) {
    while let Some(&b) = bytes.get(pos) {
        let digit = b.wrapping_sub(b'0');
        if digit > 9 {
            break;
        }
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(digit));
        pos += 1;
    }
    (mantissa, pos)
}

/// Writes a time in seconds rounded to the nanosecond, as the shortest
/// decimal that parses back to the rounded value: what
/// `format!("{}", (t * 1e9).round() / 1e9)` prints, without its machinery.
///
/// Below 10⁶ s the rounded value is a decimal of at most 15 significant
/// digits, and such a decimal is the shortest one of its double (15 digits
/// always round-trip), so the digits of the integer nanosecond count are
/// the answer. Larger times fall back to `{}`.
pub(super) fn write_time(out: &mut Vec<u8>, time_s: f64) {
    let ns = (time_s * 1e9).round();
    if ns == 0.0 {
        out.push(b'0');
        return;
    }
    if !(ns > 0.0 && ns < 1e15) {
        use std::io::Write;
        // Infallible: writing to a Vec.
        let _ = write!(out, "{}", ns / 1e9);
        return;
    }
    // Exact: an integer below 2⁵³.
    let ns = ns as u64;
    write_u64(out, ns / 1_000_000_000);
    let fraction = ns % 1_000_000_000;
    if fraction != 0 {
        let mut digits = [b'0'; 9];
        let mut rest = fraction;
        for d in digits.iter_mut().rev() {
            *d = b'0' + (rest % 10) as u8;
            rest /= 10;
        }
        let mut len = digits.len();
        while digits[len - 1] == b'0' {
            len -= 1;
        }
        out.push(b'.');
        out.extend_from_slice(&digits[..len]);
    }
}

fn write_u64(out: &mut Vec<u8>, mut value: u64) {
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (value % 10) as u8;
        value /= 10;
        if value == 0 {
            break;
        }
    }
    out.extend_from_slice(&digits[i..]);
}

/// Writes `field` as a CSV field, quoted when it holds `,`, `"` or a line
/// break.
pub(super) fn write_csv_field(out: &mut Vec<u8>, field: &[u8]) {
    if !field
        .iter()
        .any(|b| matches!(b, b',' | b'"' | b'\n' | b'\r'))
    {
        out.extend_from_slice(field);
        return;
    }
    out.push(b'"');
    for &b in field {
        if b == b'"' {
            out.push(b'"');
        }
        out.push(b);
    }
    out.push(b'"');
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn number_syntax() {
        for (text, value) in [
            ("1e5", 1e5),
            ("1E+5", 1e5),
            ("2.5e-3", 2.5e-3),
            ("-0", -0.0),
            ("+3", 3.0),
            (".5", 0.5),
            ("5.", 5.0),
            ("-.5e1", -5.0),
            ("007", 7.0),
            ("1e-400", 0.0),
            ("609.6", 609.6),
            ("-1.7976931348623157e308", f64::MIN),
        ] {
            let parsed = parse_finite(text.as_bytes());
            assert_eq!(parsed, Some(value), "{text}");
            assert_eq!(
                parsed.map(f64::to_bits),
                text.parse::<f64>().ok().map(f64::to_bits)
            );
        }
        assert!(parse_finite(b"-0").unwrap().is_sign_negative());
        for text in [
            "", "-", "+", ".", "e5", "1e", "1e+", "0x10", "0x1p3", "inf", "-inf", "Infinity",
            "nan", "NaN", "1e400", "-1e400", "1_000", "1,5", "1.2.3", "--1", "1 2", " 1", "1 ",
            "\t1", "١", "1e5x", "0b1",
        ] {
            assert_eq!(parse_finite(text.as_bytes()), None, "{text:?}");
        }
        // Not UTF-8: not a number either.
        assert_eq!(parse_finite(b"1\xff"), None);
    }

    #[test]
    fn times_as_display_prints_them() {
        for (t, text) in [
            (0.0, "0"),
            (-0.0, "0"),
            (1e-10, "0"),
            (4e-10, "0"),
            (6e-10, "0.000000001"),
            (53.904, "53.904"),
            (66.096_000_000_4, "66.096"),
            (180.0, "180"),
            (0.5, "0.5"),
            (12.345_678_912_5, "12.345678913"),
            (999_999.999_999_999, "999999.999999999"),
            (1e6, "1000000"),
            // Beyond 10⁶ s, `{}` of the rounded value, as always.
            (1e20, "99999999999999980000"),
        ] {
            let mut out = Vec::new();
            write_time(&mut out, t);
            assert_eq!(String::from_utf8(out).unwrap(), text, "{t}");
        }
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        for (field, text) in [
            ("a", "a"),
            ("a b", "a b"),
            ("a,b", "\"a,b\""),
            ("say \"hi\"", "\"say \"\"hi\"\"\""),
            ("two\nlines", "\"two\nlines\""),
            ("cr\r", "\"cr\r\""),
        ] {
            let mut out = Vec::new();
            write_csv_field(&mut out, field.as_bytes());
            assert_eq!(String::from_utf8(out).unwrap(), text);
        }
    }

    /// The text of a finite float in one of the forms people and programs
    /// write.
    fn float_text() -> impl Strategy<Value = String> {
        (
            any::<f64>().prop_filter("finite", |v| v.is_finite()),
            0usize..8,
            0usize..12,
        )
            .prop_map(|(v, form, digits)| match form {
                0 => format!("{v}"),
                1 => format!("{v:e}"),
                2 => format!("{v:E}"),
                3 => format!("{v:.digits$}"),
                4 => format!("{v:+.digits$e}"),
                5 => format!("{:.digits$}", v / 1e300 * 1e3),
                6 => format!("0{v:.digits$}"),
                _ => format!("{}.", v.trunc()),
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5000))]

        #[test]
        fn parser_agrees_with_std(text in float_text()) {
            let std = text.parse::<f64>().ok().filter(|v| v.is_finite());
            prop_assert_eq!(parse_finite(text.as_bytes()).map(f64::to_bits), std.map(f64::to_bits), "{}", text);
        }

        #[test]
        fn parser_agrees_with_std_on_any_short_text(text in "[-+0-9.eE]{0,8}") {
            let std = text.parse::<f64>().ok().filter(|v| v.is_finite());
            prop_assert_eq!(parse_finite(text.as_bytes()).map(f64::to_bits), std.map(f64::to_bits), "{}", text);
        }

        #[test]
        fn number_prefixes_as_fast_float2_reads_them(text in "[-+]?[0-9]{0,22}[.]?[0-9]{0,22}([eE][-+]?[0-9]{1,3})?[,x. ]?") {
            let expected = fast_float2::parse_partial::<f64, _>(text.as_bytes()).ok();
            let got = parse_number_prefix(text.as_bytes());
            prop_assert_eq!(got.map(|(v, n)| (v.value().to_bits(), n)), expected.map(|(v, n)| (v.to_bits(), n)), "{}", text);
        }

        #[test]
        fn time_text_is_display_of_the_rounded_time(
            t in prop_oneof![0.0f64..200.0, 0.0f64..1e7, (0u64..2_000_000_000_000).prop_map(|ns| ns as f64 / 1e9)],
        ) {
            let rounded = (t * 1e9).round() / 1e9;
            let mut out = Vec::new();
            write_time(&mut out, t);
            prop_assert_eq!(String::from_utf8(out).unwrap(), format!("{}", if rounded == 0.0 { 0.0 } else { rounded }));
        }
    }
}
