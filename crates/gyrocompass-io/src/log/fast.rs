//! The fastest way through the commonest lines: a log of `time_s,rate_dph[,position]` with
//! plain decimals, read eight bytes at a time.
//!
//! A number's digits are found and converted by SWAR (SIMD within a register): one 64-bit load
//! gives the count of leading digits (a mask of the bytes outside `'0'..='9'`) and three
//! multiplications give their value, so a field costs a few instructions and no branch per digit
//! (the digit loops' exits were the parser's mispredicted branches: field lengths vary from row
//! to row). A rate that fits in one word (`-29.6473`) has its dot taken out of the word and all
//! its digits converted at once. The value is then formed as [`super::parse`]'s fast path forms
//! it, an exact integer mantissa over an exact power of ten (Clinger), so the bits are the same;
//! the division itself waits for a pass after the half-block, where divisions do not hold up each
//! row.
//!
//! This way declines anything it does not fully take (more digits than it handles, the end of a
//! block within sixteen bytes, spaces, a quote, a field count other than the layout's); the line
//! then goes the one-pass and general ways, which alone decide errors.

/// Eight bytes of `b` from `at` as a little-endian integer, if there are eight.
#[inline(always)]
fn load8(b: &[u8], at: usize) -> Option<u64> {
    let chunk: [u8; 8] = b.get(at..at.checked_add(8)?)?.try_into().ok()?;
    Some(u64::from_le_bytes(chunk))
}

/// The count of leading ASCII digits among the eight bytes of `x` (the first byte lowest), and
/// `x` with `'0'` taken from each byte: the digit values in the bytes before the first
/// non-digit.
///
/// A byte b is a digit when neither b − 0x30 nor b + 0x46 sets its top bit. Borrows and carries
/// only travel upwards from a non-digit, so the bytes below the first non-digit, and the top bit
/// of that byte, are exact.
#[inline(always)]
fn leading_digits(x: u64) -> (usize, u64) {
    let below = x.wrapping_sub(0x3030_3030_3030_3030);
    let above = x.wrapping_add(0x4646_4646_4646_4646);
    let outside = (below | above) & 0x8080_8080_8080_8080;
    ((outside.trailing_zeros() / 8) as usize, below)
}

/// The value of the eight digits whose values sit in the bytes of `digits` (the first in the
/// lowest byte): pairs, then quads, then all eight (Lemire's eight-digit conversion).
#[inline(always)]
pub(crate) fn eight_digits_value(digits: u64) -> u64 {
    let v = ((digits & 0x0F0F_0F0F_0F0F_0F0F).wrapping_mul(2561)) >> 8;
    let v = ((v & 0x00FF_00FF_00FF_00FF).wrapping_mul(6_553_601)) >> 16;
    ((v & 0x0000_FFFF_0000_FFFF).wrapping_mul(42_949_672_960_001)) >> 32
}

/// The value of the first `n` (at most 7) digits whose values sit in the bytes of `digits`.
#[inline(always)]
fn digits_value(digits: u64, n: usize) -> u64 {
    // Shifted up so that the n digits fill the top bytes and zeros (leading zeros) the rest, in
    // two shifts that stay below the width for every n in 0..8 (no digit: 0).
    eight_digits_value((digits << 8) << (56 - 8 * n))
}

/// Powers of ten in u64, up to 10¹⁵.
const POW10_U64: [u64; 16] = {
    let mut powers = [1u64; 16];
    let mut i = 1;
    while i < powers.len() {
        powers[i] = powers[i - 1] * 10;
        i += 1;
    }
    powers
};

/// The run of up to 15 digits at `at`: its length and value. `None` for 16 or more, or too
/// near the end of `b` to load.
#[inline(always)]
fn digit_run(b: &[u8], at: usize) -> Option<(usize, u64)> {
    let (n, digits) = leading_digits(load8(b, at)?);
    if n < 8 {
        return Some((n, digits_value(digits, n)));
    }
    let (m, more) = leading_digits(load8(b, at + 8)?);
    if m == 8 {
        return None;
    }
    Some((
        8 + m,
        eight_digits_value(digits) * POW10_U64[m] + digits_value(more, m),
    ))
}

/// The plain decimal at `at` (`[+-]digits[.digits]`, at least one digit): where its characters
/// end and its value as a signed mantissa and a count of fraction digits, `mantissa /
/// EXACT_POW10[fraction]` being exactly [`super::parse`]'s fast path's value (Clinger: both are
/// exact in f64, so the one division rounds correctly; the sign commutes with it). `None` for
/// anything else.
#[inline(always)]
pub(crate) fn number_parts(b: &[u8], at: usize) -> Option<(usize, f64, u8)> {
    let first = *b.get(at)?;
    let negative = first == b'-';
    let start = at + usize::from(negative || first == b'+');
    let (integer, int_value) = digit_run(b, start)?;
    let mut end = start + integer;
    let (fraction, mantissa) = if b.get(end) == Some(&b'.') {
        let (fraction, frac_value) = digit_run(b, end + 1)?;
        end += 1 + fraction;
        // Up to 7 + 7 digits the mantissa is below 10¹⁴ < 2⁵³; longer parts are checked: beyond
        // 19 digits it could overflow u64.
        if (integer | fraction) >= 8 && integer + fraction > 19 {
            return None;
        }
        // `fraction` is at most 15 (`digit_run`): the mask only tells the compiler so.
        (fraction, int_value * POW10_U64[fraction & 15] + frac_value)
    } else {
        (0, int_value)
    };
    if integer + fraction == 0 || ((integer | fraction) >= 8 && mantissa >= 1 << 53) {
        return None;
    }
    // Below 2⁵³ (checked above or by the digit count): exact, and as an i64 one instruction.
    let m = mantissa as i64 as f64;
    Some((end, if negative { -m } else { m }, fraction as u8))
}

/// [`number_parts`] for a decimal whose digits and dot fit in one word (`[+-]` then at most six
/// integer digits, a dot and up to seven digits in all): the dot is taken out of the loaded word
/// and the digits converted at once, one conversion instead of two. `None` for any other
/// number (the caller then tries [`number_parts`]); where it gives a value, it is
/// [`number_parts`]'s.
#[inline(always)]
pub(crate) fn short_number_parts(b: &[u8], at: usize) -> Option<(usize, f64, u8)> {
    let first = *b.get(at)?;
    let negative = first == b'-';
    let start = at + usize::from(negative || first == b'+');
    let x = load8(b, start)?;
    let (integer, _) = leading_digits(x);
    if integer >= 7 || (x >> (8 * integer)) as u8 != b'.' {
        return None;
    }
    // The bytes above the dot moved down by one; the top byte is then 0, not a digit.
    let below_dot = low_bytes(integer);
    let merged = (x & below_dot) | ((x >> 8) & !below_dot);
    let (digits, values) = leading_digits(merged);
    // Seven digits fill the word: an eighth after them would belong to the number.
    if digits == 0 || (digits == 7 && b.get(start + 8).is_some_and(u8::is_ascii_digit)) {
        return None;
    }
    let m = digits_value(values, digits) as i64 as f64;
    Some((
        start + digits + 1,
        if negative { -m } else { m },
        (digits - integer) as u8,
    ))
}

/// [`number_parts`] as one value: where the number ends and its value.
#[cfg(test)]
pub(crate) fn number(b: &[u8], at: usize) -> Option<(usize, f64)> {
    let (end, m, fraction) = number_parts(b, at)?;
    Some((end, m / super::parse::EXACT_POW10[usize::from(fraction)]))
}

/// One line of a `time, rate[, position]` log taken the fast way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FastLine {
    /// The time as written (before any unit conversion), as [`number_parts`] gives it: a signed
    /// mantissa and its count of fraction digits.
    pub time: (f64, u8),
    /// The rate as written (before the unit's factor), the same way.
    pub rate: (f64, u8),
    /// The label field: its start and the newline's index.
    pub label: (usize, usize),
    /// The label field's bytes and length as one integer ([`label_key`]), a carriage return
    /// included, for a field of up to seven bytes (0 for none); `None` for a longer one, whose
    /// field was checked ([`check_label`]).
    pub key: Option<u64>,
    /// Where the next line starts.
    pub next: usize,
}

/// The longest label field taken the fast way, bytes.
const MAX_FAST_LABEL_BYTES: usize = 16;

/// Bytes of `x` equal to `byte`: the top bit of each such byte set. Exact at the lowest match
/// (a false match needs a borrow, which only a true match below it makes).
#[inline(always)]
fn bytes_equal(x: u64, byte: u8) -> u64 {
    let t = x ^ (u64::from(byte) * 0x0101_0101_0101_0101);
    t.wrapping_sub(0x0101_0101_0101_0101) & !t & 0x8080_8080_8080_8080
}

/// The low `n` (at most 7) bytes of a word set.
#[inline(always)]
fn low_bytes(n: usize) -> u64 {
    (1u64 << (8 * n)) - 1
}

/// [`label_key`] of the label held in the low `len` (at most 7) bytes of the word `x`.
#[inline(always)]
pub(crate) fn word_label_key(x: u64, len: usize) -> u64 {
    (x & low_bytes(len)) | (len as u64) << 56
}

/// A label of up to seven bytes as one integer: its bytes, and its length in the top byte, so
/// that equal keys are equal byte strings; 0 for the empty label. (The reader forms it from the
/// loaded word; this is its definition.)
#[cfg(test)]
fn label_key(label: &[u8]) -> Option<u64> {
    (label.len() <= 7).then(|| {
        let mut bytes = [0u8; 8];
        bytes[..label.len()].copy_from_slice(label);
        u64::from_le_bytes(bytes) | (label.len() as u64) << 56
    })
}

/// The label field at `start` when its newline is within eight bytes, read as one word: its
/// [`label_key`] as it stands (a carriage return before the newline included) and the newline's
/// index; `None` without a newline in the word. The field is not checked: a key the caller has
/// met before stands for the same bytes, checked then ([`check_label`]).
#[inline(always)]
fn short_label(block: &[u8], start: usize) -> Option<(u64, usize)> {
    let x = load8(block, start)?;
    let newlines = bytes_equal(x, b'\n');
    if newlines == 0 {
        return None;
    }
    let len = (newlines.trailing_zeros() / 8) as usize;
    Some((word_label_key(x, len), start + len))
}

/// The label field `block[start..newline]` checked as the fast way takes it: without a
/// delimiter or quote; its end before a carriage return.
pub(crate) fn check_label(
    block: &[u8],
    start: usize,
    newline: usize,
    delimiter: u8,
) -> Option<usize> {
    let field = &block[start..newline];
    if field.iter().any(|&b| b == delimiter || b == b'"') {
        return None;
    }
    Some(if field.last() == Some(&b'\r') {
        newline - 1
    } else {
        newline
    })
}

/// The label field at `start` found with `memchr` (a field of eight bytes or more, checked by
/// [`check_label`]): the newline's index.
fn long_label(block: &[u8], start: usize, delimiter: u8) -> Option<usize> {
    let rel = memchr::memchr(b'\n', block.get(start..)?)?;
    if rel > MAX_FAST_LABEL_BYTES {
        return None;
    }
    let newline = start + rel;
    check_label(block, start, newline, delimiter)?;
    Some(newline)
}

/// The line of `block` that starts at `at`, if it is `time<d>rate\n` (`with_label`: false) or
/// `time<d>rate<d>label\n` with plain decimals; a carriage return before the newline is allowed.
/// Checks of the values (range) and of a short label field ([`check_label`], the label) are the
/// caller's.
#[inline(always)]
pub(crate) fn line(block: &[u8], at: usize, delimiter: u8, with_label: bool) -> Option<FastLine> {
    let (end, time_m, time_k) = number_parts(block, at)?;
    if *block.get(end)? != delimiter {
        return None;
    }
    // Rates are short (`-29.6473`); times often are not (`12345.678`), and go the general way.
    let (end, rate_m, rate_k) =
        short_number_parts(block, end + 1).or_else(|| number_parts(block, end + 1))?;
    let (label, key, newline) = if with_label {
        if *block.get(end)? != delimiter {
            return None;
        }
        let start = end + 1;
        match short_label(block, start) {
            Some((key, newline)) => ((start, newline), Some(key), newline),
            None => {
                let newline = long_label(block, start, delimiter)?;
                ((start, newline), None, newline)
            }
        }
    } else {
        let newline = match *block.get(end)? {
            b'\n' => end,
            b'\r' if block.get(end + 1) == Some(&b'\n') => end + 1,
            _ => return None,
        };
        ((end, end), Some(0), newline)
    };
    Some(FastLine {
        time: (time_m, time_k),
        rate: (rate_m, rate_k),
        label,
        key,
        next: newline + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::{digit_run, label_key, line, number, FastLine};
    use proptest::prelude::*;

    /// `text` followed by padding, so that the loads have their sixteen bytes.
    fn padded(text: &str) -> Vec<u8> {
        let mut b = text.as_bytes().to_vec();
        b.extend_from_slice(b",,,,,,,,,,,,,,,,");
        b
    }

    #[test]
    fn digit_runs_by_hand() {
        assert_eq!(digit_run(&padded("12345.6"), 0), Some((5, 12345)));
        assert_eq!(digit_run(&padded(".6"), 0), Some((0, 0)));
        assert_eq!(digit_run(&padded("00000007"), 0), Some((8, 7)));
        assert_eq!(
            digit_run(&padded("123456789012345x"), 0),
            Some((15, 123_456_789_012_345))
        );
        assert_eq!(digit_run(&padded("1234567890123456"), 0), None);
        // Bytes just outside the digits on both sides, and above 0x80.
        for b in [b'/', b':', 0x80, 0xBA, 0xFF, 0x00] {
            let mut text = b"98".to_vec();
            text.push(b);
            text.extend_from_slice(b"7777777777777777");
            assert_eq!(digit_run(&text, 0), Some((2, 98)), "{b:#x}");
        }
        // Too near the end to load eight bytes.
        assert_eq!(digit_run(b"1234567", 0), None);
    }

    #[test]
    fn short_numbers_by_hand() {
        let v = |t: &str| super::short_number_parts(&padded(t), 0);
        assert_eq!(v("-29.6473,"), Some((8, -296473.0, 4)));
        assert_eq!(v(".5,"), Some((2, 5.0, 1)));
        assert_eq!(v("12.,"), Some((3, 12.0, 0)));
        assert_eq!(v("123456.7,"), Some((8, 1234567.0, 1)));
        assert_eq!(v("1.234567,"), Some((8, 1234567.0, 6)));
        // An eighth digit, a long integer part, no dot: the other way.
        assert_eq!(v("1.2345678,"), None);
        assert_eq!(v("12345.678,"), None);
        assert_eq!(v("1234567.8,"), None);
        assert_eq!(v("12345,"), None);
        assert_eq!(v(".,"), None);
        assert_eq!(v("-,"), None);
    }

    #[test]
    fn numbers_by_hand() {
        let v = |t: &str| number(&padded(t), 0).map(|(end, v)| (end, v.to_bits()));
        assert_eq!(v("-29.6473"), Some((8, (-29.6473f64).to_bits())));
        assert_eq!(v("+1."), Some((3, 1f64.to_bits())));
        assert_eq!(v(".5"), Some((2, 0.5f64.to_bits())));
        assert_eq!(v("-0"), Some((2, (-0f64).to_bits())));
        assert_eq!(v("86399.999"), Some((9, 86399.999f64.to_bits())));
        assert_eq!(v("1734307200.123"), Some((14, 1734307200.123f64.to_bits())));
        // 2⁵³ and more digits than 19 go the general way.
        assert_eq!(v("9007199254740992"), None);
        assert_eq!(
            v("9007199254.740991"),
            Some((17, 9007199254.740991f64.to_bits()))
        );
        assert_eq!(v("1234567.1234567890123"), None);
        for declined in ["-", ".", "", "-.", "+-1", " 1", "e5"] {
            assert_eq!(v(declined), None, "{declined:?}");
        }
    }

    #[test]
    fn lines_by_hand() {
        let block = b"0.001,-29.6473,U1\n1,2\r\n3,4,\r\n5,6,U\"1\n7,8,U1,9\n";
        let first = line(block, 0, b',', true).unwrap();
        assert_eq!(
            first,
            FastLine {
                time: (1.0, 3),
                rate: (-296473.0, 4),
                label: (15, 17),
                key: label_key(b"U1"),
                next: 18
            }
        );
        assert_eq!(&block[15..17], b"U1");
        let second = line(block, 18, b',', false).unwrap();
        assert_eq!(
            (second.time, second.rate, second.next),
            ((1.0, 0), (2.0, 0), 23)
        );
        assert_eq!(line(block, 18, b',', true), None);
        let third = line(block, 23, b',', true).unwrap();
        assert_eq!((third.label, third.next), ((27, 28), 29));
        // A quote or a fourth field is the caller's to find (`check_label`) for a short field.
        assert!(line(block, 29, b',', true).is_some());
        assert!(line(b"7,8,U1,9\n1234567", 0, b',', true).is_some());
        assert_eq!(
            line(block, 37, b',', true),
            None,
            "too near the end for a word: checked"
        );
        assert_eq!(line(b"5,6,LONG\"LABEL\n", 0, b',', true), None, "a quote");
        assert_eq!(
            line(b"7,8,LONGLABEL,9\n", 0, b',', true),
            None,
            "a fourth field"
        );
        assert_eq!(line(b"1,2,U1", 0, b',', true), None, "no newline");
        // Labels of eight bytes and more are scanned; their key is for the caller to find.
        let long = b"1,2,LONGLABEL9\r\n1,2,U1\r\n3,4,\n";
        let l = line(long, 0, b',', true).unwrap();
        assert_eq!((l.label, l.key, l.next), ((4, 15), None, 16));
        assert_eq!(super::check_label(long, 4, 15, b','), Some(14));
        let l = line(long, 16, b',', true).unwrap();
        assert_eq!((l.label, l.key, l.next), ((20, 23), label_key(b"U1\r"), 24));
        assert_eq!(super::check_label(long, 20, 23, b','), Some(22));
        assert_eq!(super::check_label(b"U\"1\n", 0, 3, b','), None);
        assert_eq!(super::check_label(b"U,1\n", 0, 3, b','), None);
        assert_eq!(label_key(b""), Some(0));
        assert_ne!(label_key(b"U1"), label_key(b"U1\0"));
        assert_eq!(label_key(b"ABCDEFGH"), None);
    }

    proptest! {
        /// Every plain decimal it takes has `str::parse`'s bits and ends where the text does.
        #[test]
        fn numbers_equal_std(int in "[0-9]{0,17}", frac in proptest::option::of("[0-9]{0,17}"), sign in "[-+]?") {
            let text = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            if let Some((end, v)) = number(&padded(&text), 0) {
                prop_assert_eq!(end, text.len());
                prop_assert_eq!(v.to_bits(), text.parse::<f64>().unwrap().to_bits(), "{}", text);
            }
        }

        /// Where the one-word way takes a number, it gives `number_parts`'s end and parts.
        #[test]
        fn short_numbers_equal_number_parts(text in "[-+]?[0-9]{0,8}[.]?[0-9]{0,8}[,\n0-9.]?") {
            let bytes = padded(&text);
            if let Some(short) = super::short_number_parts(&bytes, 0) {
                let parts = super::number_parts(&bytes, 0);
                prop_assert_eq!(
                    Some((short.0, short.1.to_bits(), short.2)),
                    parts.map(|(e, m, k)| (e, m.to_bits(), k)),
                    "{}", text
                );
            }
        }

        /// It takes every plain decimal of up to 7 integer and 8 fraction digits.
        #[test]
        fn short_decimals_are_taken(int in "[0-9]{1,7}", frac in "[0-9]{0,8}") {
            let text = format!("-{int}.{frac}");
            prop_assert!(number(&padded(&text), 0).is_some(), "{}", text);
        }
    }
}
