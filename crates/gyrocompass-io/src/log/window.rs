//! The fastest way through a short line: a `time_s,rate_dph[,position]` line of fewer than 32
//! bytes, whose structure is read from 16-byte vectors at once.
//!
//! Four comparisons of the line's 32 bytes give four bit masks (digits, delimiters, dots,
//! newlines): the newline ends the line, the delimiters bound the fields, and a field is a plain
//! decimal when every byte but one dot (and a leading sign) is a digit. The digits of a field of
//! up to eight, its dot taken out, are then converted by [`super::fast`]'s eight-digit SWAR step in
//! one go. Nothing here waits on a digit count to find where the next field starts, so the work
//! of one line is short and mostly independent of the one before.
//!
//! A log's lines mostly repeat one layout: the same field widths, signs, dots and label
//! characters, only the digits changing. The layout of the last line taken is kept
//! ([`Template`]); a line whose bytes other than digits are the template's, at the same places,
//! and whose other bytes are all digits, has the template's fields (every check the full read
//! makes is on those bytes), so only its digits are read: two comparisons and two conversions.
//! Any other line is read in full and becomes the template.
//!
//! The value of a field is formed as [`super::fast::number_parts`] forms it (a signed mantissa
//! below 10⁸ and its count of fraction digits), so the bits are the same. A line this way does
//! not take (longer, more digits, near the end of the block) goes to [`super::fast::line`].
//! The vectors are `wide`'s (safe SIMD: SSE2 on x86-64, NEON on AArch64, scalar elsewhere).

use wide::u8x16;

use super::fast::{eight_digits_value, FastLine};

/// Bytes read past a line's start: the line's 32 and room for a word at any offset up to 63, so
/// that a masked offset needs no bounds check.
const WINDOW_BYTES: usize = 72;

/// The bits `from..to` (`to` at most 32) of a mask.
#[inline(always)]
fn span(from: u32, to: u32) -> u32 {
    let below_to = ((1u64 << to) - 1) as u32;
    below_to & !(((1u64 << from) - 1) as u32)
}

/// The word of `window` at `at` (at most 32: a field's digits or a label), little-endian.
#[inline(always)]
fn word(window: &[u8; WINDOW_BYTES], at: usize) -> u64 {
    // Offsets are below 64: the mask only tells the compiler so.
    let at = at & 63;
    let mut bytes = [0u8; 8];
    bytes.copy_from_slice(&window[at..at + 8]);
    u64::from_le_bytes(bytes)
}

/// Where a field's digits are and how they make its value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Field {
    /// The first digit (or the dot) after any sign.
    start: u32,
    /// The bytes of the word at `start` before the dot (the rest come from one byte on).
    before: u64,
    /// The shift that moves the digits to the top bytes of the word.
    shift: u32,
    fraction: u8,
    negative: bool,
}

impl Field {
    /// The field `from..to` of the window if it is a plain decimal of at most eight digits
    /// (`[+-]digits[.digits]`, one digit at least); `None` for anything else.
    #[inline(always)]
    fn layout(
        window: &[u8; WINDOW_BYTES],
        [digits, _, dots, _]: [u32; 4],
        from: u32,
        to: u32,
    ) -> Option<Self> {
        let first = window[(from as usize).min(WINDOW_BYTES - 1)];
        let negative = first == b'-';
        let start = from + u32::from(negative || first == b'+');
        let others = span(start, to) & !digits;
        // Nothing but digits and at most one dot.
        if others & !dots != 0 || others & others.wrapping_sub(1) != 0 {
            return None;
        }
        let has_dot = others != 0;
        let dot = (others | 1u32.checked_shl(to).unwrap_or(0))
            .trailing_zeros()
            .min(to);
        let integer = dot.checked_sub(start)?;
        let count = to.checked_sub(start + u32::from(has_dot))?;
        if count == 0 || count > 8 {
            return None;
        }
        Some(Self {
            start,
            before: ((1u64 << (4 * integer)) << (4 * integer)).wrapping_sub(1),
            shift: 8 * (8 - count),
            fraction: (count - integer) as u8,
            negative,
        })
    }

    /// The field's signed mantissa and count of fraction digits, as
    /// [`super::fast::number_parts`] gives them, in a window whose field has this layout.
    #[inline(always)]
    fn value(&self, window: &[u8; WINDOW_BYTES]) -> (f64, u8) {
        // The digits before the dot from the word at the start, those after it from the word
        // one byte on: the dot taken out.
        let start = self.start as usize;
        let merged = (word(window, start) & self.before) | (word(window, start + 1) & !self.before);
        // The digits moved to the top bytes, zeros (leading zeros) below.
        let value = eight_digits_value(merged << self.shift) as f64;
        (if self.negative { -value } else { value }, self.fraction)
    }
}

/// The layout of the last line taken this way: a line whose bytes other than digits are the
/// same, at the same places, has the same fields, and only its digits need reading.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Template {
    bytes: [u8; 32],
    /// The bits of the bytes other than digits, up to the newline's (included); all ones in
    /// the default, which no line matches.
    others: u32,
    newline: u32,
    time: Field,
    rate: Field,
    /// The label's start and length (`len` 0 for none).
    label: (u32, u32),
}

impl Default for Template {
    /// A template no line matches.
    fn default() -> Self {
        Self {
            bytes: [0; 32],
            others: u32::MAX,
            newline: 0,
            time: Field::default(),
            rate: Field::default(),
            label: (0, 0),
        }
    }
}

/// The two halves of 32 bytes.
#[inline(always)]
fn halves(bytes: &[u8; 32]) -> [u8x16; 2] {
    let (lo, hi) = bytes.split_at(16);
    // The halves are 16 bytes by construction; the conversion cannot fail.
    let v = |h: &[u8]| u8x16::from(<[u8; 16]>::try_from(h).unwrap_or([0; 16]));
    [v(lo), v(hi)]
}

/// The bits of the bytes that are digits.
#[inline(always)]
fn digit_bits([lo, hi]: [u8x16; 2]) -> u32 {
    let digit = |v: u8x16| {
        let shifted = v - u8x16::splat(b'0');
        shifted.min(u8x16::splat(9)).simd_eq(shifted).to_bitmask()
    };
    digit(lo) | digit(hi) << 16
}

/// The line of `block` that starts at `at`, if it is shorter than 32 bytes and is
/// `time<d>rate\n` (`with_label`: false) or `time<d>rate<d>label\n` with plain decimals of at
/// most eight digits each; a carriage return before the newline is allowed. As
/// [`super::fast::line`] gives it; `None` where that way must decide. A line laid out as the
/// last one taken ([`Template`]) has only its digits read; any other becomes the template.
#[inline(always)]
pub(crate) fn line(
    block: &[u8],
    at: usize,
    delimiter: u8,
    with_label: bool,
    template: &mut Template,
) -> Option<FastLine> {
    let window: &[u8; WINDOW_BYTES] = block
        .get(at..at.checked_add(WINDOW_BYTES)?)?
        .try_into()
        .ok()?;
    let (head, _) = window.split_at(32);
    let head: &[u8; 32] = head.try_into().ok()?;
    let vectors = halves(head);
    let digits = digit_bits(vectors);
    let t = *template;
    let [tlo, thi] = halves(&t.bytes);
    let same = vectors[0].simd_eq(tlo).to_bitmask() | vectors[1].simd_eq(thi).to_bitmask() << 16;
    let layout = if !digits & span(0, t.newline + 1) == t.others && t.others & !same == 0 {
        #[cfg(test)]
        tests::TEMPLATE_HITS.with(|h| h.set(h.get() + 1));
        t
    } else {
        let layout = layout(window, head, (vectors, digits), delimiter, with_label)?;
        *template = layout;
        layout
    };
    let key = if !with_label {
        Some(0)
    } else if layout.label.1 <= 7 {
        let (start, len) = layout.label;
        Some(super::fast::word_label_key(
            word(window, start as usize),
            len as usize,
        ))
    } else {
        None
    };
    let label_start = at + layout.label.0 as usize;
    Some(FastLine {
        time: layout.time.value(window),
        rate: layout.rate.value(window),
        label: (label_start, label_start + layout.label.1 as usize),
        key,
        next: at + layout.newline as usize + 1,
    })
}

/// The layout of the line at the window's start (`head`, as two vectors, and its digits' bits),
/// found from its bytes' masks ([`line`]'s conditions); a label of eight bytes or more is checked ([`super::fast::check_label`]).
#[inline(always)]
fn layout(
    window: &[u8; WINDOW_BYTES],
    head: &[u8; 32],
    ([lo, hi], digits): ([u8x16; 2], u32),
    delimiter: u8,
    with_label: bool,
) -> Option<Template> {
    let bits = |byte: u8| {
        let b = u8x16::splat(byte);
        lo.simd_eq(b).to_bitmask() | hi.simd_eq(b).to_bitmask() << 16
    };
    let masks = [digits, bits(delimiter), bits(b'.'), bits(b'\n')];
    let newline = masks[3].trailing_zeros();
    if newline == 32 {
        return None;
    }
    let delimiters = masks[1] & span(0, newline);
    let first = delimiters.trailing_zeros();
    let rest = delimiters & delimiters.wrapping_sub(1);
    let (rate_end, label) = if with_label {
        // Exactly two delimiters: the label holds none.
        if rest == 0 || rest & rest.wrapping_sub(1) != 0 {
            return None;
        }
        let second = rest.trailing_zeros();
        let (start, len) = (second + 1, newline - second - 1);
        if len > 7 {
            super::fast::check_label(head, start as usize, newline as usize, delimiter)?;
        }
        (second, (start, len))
    } else {
        if rest != 0 {
            return None;
        }
        let cr = newline > 0 && head[(newline as usize - 1).min(31)] == b'\r';
        let end = newline - u32::from(cr);
        (end, (end, 0))
    };
    if first >= rate_end {
        return None;
    }
    Some(Template {
        bytes: *head,
        others: !digits & span(0, newline + 1),
        newline,
        time: Field::layout(window, masks, 0, first)?,
        rate: Field::layout(window, masks, first + 1, rate_end)?,
        label,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::Template;
    use crate::log::fast::{self, FastLine};
    use proptest::prelude::*;
    use std::cell::Cell;

    thread_local! {
        /// Lines read by template on this thread.
        pub(crate) static TEMPLATE_HITS: Cell<usize> = const { Cell::new(0) };
    }

    /// `text` followed by padding, so that the window has its bytes.
    fn padded(text: &str) -> Vec<u8> {
        let mut b = text.as_bytes().to_vec();
        b.extend_from_slice(&[b'#'; 96]);
        b
    }

    /// The line at `at` with no template to match.
    fn line(b: &[u8], at: usize, delimiter: u8, with_label: bool) -> Option<FastLine> {
        super::line(b, at, delimiter, with_label, &mut Template::default())
    }

    /// A line's parts as bits, to compare.
    fn bits(l: &FastLine) -> (u64, u8, u64, u8, (usize, usize), Option<u64>, usize) {
        let (t, r) = (l.time, l.rate);
        (
            t.0.to_bits(),
            t.1,
            r.0.to_bits(),
            r.1,
            l.label,
            l.key,
            l.next,
        )
    }

    #[test]
    fn lines_by_hand() {
        let b = padded("12345.678,-29.6473,U1\n");
        let l = line(&b, 0, b',', true).unwrap();
        assert_eq!(l.time, (12_345_678.0, 3));
        assert_eq!(l.rate, (-296_473.0, 4));
        assert_eq!(l.label, (19, 21));
        assert_eq!(l.next, 22);
        assert_eq!(
            l.key,
            Some(u64::from(b'U') | u64::from(b'1') << 8 | 2 << 56)
        );
        let b = padded("0.001,+5,\r\n");
        let l = line(&b, 0, b',', true).unwrap();
        assert_eq!(
            (l.time, l.rate, l.key),
            ((1.0, 3), (5.0, 0), Some(u64::from(b'\r') | 1 << 56))
        );
        let b = padded(".5;12.\r\n");
        let l = line(&b, 0, b';', false).unwrap();
        assert_eq!(
            (l.time, l.rate, l.label, l.next),
            ((5.0, 1), (12.0, 0), (6, 6), 8)
        );
        for declined in [
            "1,2\n",                                 // a label expected
            "1,2,U1,3\n",                            // a fourth field
            "1.2.3,4,U1\n",                          // two dots
            "-,4,U1\n",                              // no digit
            ".,4,U1\n",                              // no digit
            "1,+-4,U1\n",                            // two signs
            "1, 4,U1\n",                             // a space
            "123456789,4,U1\n",                      // nine digits
            "1,2,U1",                                // no newline in the window
            "1,2,A-VERY-LONG-LABEL-FOR-THIS-LINE\n", // 32 bytes or more
            "1e5,2,U1\n",
            "1,2,U\"1234567\n", // a quote in a long label
        ] {
            assert_eq!(line(&padded(declined), 0, b',', true), None, "{declined:?}");
        }
        assert_eq!(line(&padded("1,2,U1\n"), 0, b',', false), None);
        assert_eq!(line(b"1,2,U1\n", 0, b',', true), None, "too near the end");
    }

    #[test]
    fn template_lines_by_hand() {
        let b = padded("12345.678,-29.6473,U1\n12345.679,-29.1234,U2\n12345.680,29.1234,U2\n");
        let mut template = Template::default();
        let mut at = 0;
        for _ in 0..3 {
            let shared = super::line(&b, at, b',', true, &mut template).unwrap();
            assert_eq!(bits(&shared), bits(&line(&b, at, b',', true).unwrap()));
            at = shared.next;
        }
        assert_eq!(
            TEMPLATE_HITS.with(Cell::get),
            1,
            "the second line: the third has no sign"
        );
        // The same layout but a letter for a digit: not taken by the template.
        let b = padded("1.5,2,U1\n1.X,2,U1\n");
        let mut template = Template::default();
        assert!(super::line(&b, 0, b',', true, &mut template).is_some());
        assert_eq!(super::line(&b, 9, b',', true, &mut template), None);
    }

    /// Lines of a few layouts, each of its fields from digits of its own.
    fn lines() -> impl Strategy<Value = String> {
        let line = (
            "[-+]?[0-9]{0,6}[.]?[0-9]{0,4}",
            "[-+]?[0-9]{0,5}[.]?[0-9]{0,5}",
            "[A-Z0-9\"]{0,9}",
            any::<bool>(),
        )
            .prop_map(|(time, rate, label, cr)| {
                let end = if cr { "\r\n" } else { "\n" };
                format!("{time},{rate},{label}{end}")
            });
        proptest::collection::vec(line, 1..5).prop_flat_map(|layouts| {
            // Each line is one of the layouts with its digits drawn afresh.
            let n = layouts.len();
            proptest::collection::vec((0..n, any::<u64>()), 1..12).prop_map(move |picks| {
                let mut text = String::new();
                for (i, seed) in picks {
                    let mut s = seed;
                    for c in layouts[i].chars() {
                        text.push(if c.is_ascii_digit() {
                            s = s.rotate_left(7) ^ 0x9E37_79B9;
                            char::from(b'0' + (s % 10) as u8)
                        } else {
                            c
                        });
                    }
                }
                text
            })
        })
    }

    proptest! {
        /// Where it takes a line, [`fast::line`] takes it the same way; and it takes every
        /// line of short plain decimals and a short label.
        #[test]
        fn equals_the_word_way(
            time in "[-+]?[0-9]{0,6}[.]?[0-9]{0,4}",
            rate in "[-+]?[0-9]{0,5}[.]?[0-9]{0,5}",
            label in "[A-Z0-9\"]{0,9}",
            cr in any::<bool>(),
            with_label in any::<bool>(),
            noise in "[0-9.,\n]{0,3}",
        ) {
            let end = if cr { "\r\n" } else { "\n" };
            let text = if with_label {
                format!("{time},{rate},{label}{end}{noise}")
            } else {
                format!("{time},{rate}{end}{noise}")
            };
            let b = padded(&text);
            let here = line(&b, 0, b',', with_label);
            let there = fast::line(&b, 0, b',', with_label);
            if let Some(h) = here {
                let t = there.expect("the word way takes it too");
                prop_assert_eq!((h.time.0.to_bits(), h.time.1), (t.time.0.to_bits(), t.time.1));
                prop_assert_eq!((h.rate.0.to_bits(), h.rate.1), (t.rate.0.to_bits(), t.rate.1));
                prop_assert_eq!((h.label, h.next), (t.label, t.next));
                if let (Some(a), Some(b)) = (h.key, t.key) {
                    prop_assert_eq!(a, b);
                }
            } else if let Some(t) = there {
                // Only a field of more than eight digits or a long line is left to the other way.
                let digits = |s: &str| s.bytes().filter(u8::is_ascii_digit).count();
                prop_assert!(
                    digits(&time) > 8 || digits(&rate) > 8 || t.next >= 32 || label.len() > 7,
                    "{:?}", text
                );
            }
        }

        /// Lines read one after another through the template are read as each would be alone.
        #[test]
        fn template_equals_a_fresh_read(text in lines()) {
            let b = padded(&text);
            let mut template = Template::default();
            let mut at = 0;
            while at < text.len() {
                let shared = super::line(&b, at, b',', true, &mut template);
                let alone = line(&b, at, b',', true);
                prop_assert_eq!(shared.map(|l| bits(&l)), alone.map(|l| bits(&l)), "{:?} at {}", text, at);
                match memchr::memchr(b'\n', &b[at..]) {
                    Some(i) => at += i + 1,
                    None => break,
                }
            }
        }
    }
}
