//! The bytes of a CSV row: an output buffer written in place, and fixed-point and integer
//! formatting without allocation, division by a variable or `memcpy` calls for a few bytes.
//!
//! A 24-hour 1 kHz log is 8.6·10⁷ rows of three or four numbers each, so the cost per number
//! decides the writer's speed (BENCHMARKS.md, `simulate`). The numbers are written straight
//! into the buffer, right to left, two digits at a time, after their length is known: no
//! scratch copy (whose wide reload after narrow stores stalls store-to-load forwarding), no
//! `u64` division by a power of ten that is not a constant (each count of decimals has its own
//! copy of the code).

/// The output buffer: bytes are written in place at `len`; the vector is kept at its full
/// size (zeroed once), so that a number is written by indexing instead of pushing.
#[derive(Debug)]
pub(crate) struct OutBuf {
    bytes: Vec<u8>,
    len: usize,
}

/// The longest number [`push_fixed`] and [`push_int`] write: a sign, 20 digits, a point and 9
/// decimals.
const NUMBER_MAX: usize = 32;

impl OutBuf {
    /// An empty buffer with room for `capacity` bytes before it grows.
    pub(crate) fn with_capacity(capacity: usize) -> Self {
        Self {
            bytes: vec![0; capacity.max(NUMBER_MAX)],
            len: 0,
        }
    }

    /// Bytes written.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The bytes written.
    pub(crate) fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    /// Forgets the bytes written (the room stays).
    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    /// Replaces the storage by `spare` (written from its start) and returns the old storage
    /// with the number of bytes written in it.
    pub(crate) fn swap(&mut self, mut spare: Vec<u8>) -> (Vec<u8>, usize) {
        if spare.len() < NUMBER_MAX {
            spare.resize(NUMBER_MAX, 0);
        }
        let len = std::mem::replace(&mut self.len, 0);
        (std::mem::replace(&mut self.bytes, spare), len)
    }

    /// The size of the storage.
    pub(crate) fn capacity(&self) -> usize {
        self.bytes.len()
    }

    /// The next `n` bytes, growing the storage when they do not fit.
    #[inline]
    fn room(&mut self, n: usize) -> &mut [u8] {
        let end = self.len + n;
        if end > self.bytes.len() {
            self.grow(end);
        }
        &mut self.bytes[self.len..end]
    }

    #[cold]
    fn grow(&mut self, end: usize) {
        let size = end.max(2 * self.bytes.len());
        self.bytes.resize(size, 0);
    }

    /// Appends one byte.
    #[inline]
    pub(crate) fn push(&mut self, b: u8) {
        self.room(1)[0] = b;
        self.len += 1;
    }

    /// Appends `s`; short ones (labels) byte by byte rather than through `memcpy`.
    #[inline]
    pub(crate) fn extend_from_slice(&mut self, s: &[u8]) {
        let out = self.room(s.len());
        if s.len() <= 16 {
            for (o, &b) in out.iter_mut().zip(s) {
                *o = b;
            }
        } else {
            out.copy_from_slice(s);
        }
        self.len += s.len();
    }
}

/// Powers of ten up to 10⁹.
pub(crate) const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// The same powers as doubles (all exact), so that scaling needs no `u64` → `f64` conversion.
const POW10_F64: [f64; 10] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];

/// "00" to "99": the digits are made two at a time.
const DIGIT_PAIRS: &[u8; 200] = b"\
0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Writes the `count` lowest decimal digits of `v` so that they end at `end` in `out`.
#[inline(always)]
fn put_digits(out: &mut [u8], mut end: usize, mut v: u64, mut count: usize) {
    while count >= 2 {
        let r = 2 * (v % 100) as usize;
        v /= 100;
        out[end - 2] = DIGIT_PAIRS[r];
        out[end - 1] = DIGIT_PAIRS[r + 1];
        end -= 2;
        count -= 2;
    }
    if count == 1 {
        out[end - 1] = b'0' + (v % 10) as u8;
    }
}

/// Number of decimal digits of `v` (1 for 0).
#[inline(always)]
fn digit_count(v: u64) -> usize {
    v.checked_ilog10().map_or(1, |d| d as usize + 1)
}

/// Appends `x` rounded to `decimals` (≤ 9; more are written as 9) decimals, fixed point.
///
/// The scaled value is rounded half away from zero as `f64::round` does, and converted to an
/// integer as `as i64` converts (saturating); a value that rounds to zero prints without a
/// sign.
#[inline]
pub(crate) fn push_fixed(buf: &mut OutBuf, x: f64, decimals: usize) {
    match decimals {
        0 => push_fixed_n::<0>(buf, x),
        1 => push_fixed_n::<1>(buf, x),
        2 => push_fixed_n::<2>(buf, x),
        3 => push_fixed_n::<3>(buf, x),
        4 => push_fixed_n::<4>(buf, x),
        5 => push_fixed_n::<5>(buf, x),
        6 => push_fixed_n::<6>(buf, x),
        7 => push_fixed_n::<7>(buf, x),
        8 => push_fixed_n::<8>(buf, x),
        _ => push_fixed_n::<9>(buf, x),
    }
}

/// [`push_fixed`] with `D` decimals.
#[inline(always)]
fn push_fixed_n<const D: usize>(buf: &mut OutBuf, x: f64) {
    let ticks = crate::signal::exact_round(x * POW10_F64[D]) as i64;
    let negative = ticks < 0;
    let ticks = ticks.unsigned_abs();
    let whole = ticks / POW10[D];
    let whole_digits = digit_count(whole);
    let sign = usize::from(negative);
    let len = sign + whole_digits + if D > 0 { D + 1 } else { 0 };
    let out = buf.room(len);
    out[0] = b'-';
    let mut end = len;
    if D > 0 {
        put_digits(out, end, ticks % POW10[D], D);
        end -= D + 1;
        out[end] = b'.';
    }
    put_digits(out, end, whole, whole_digits);
    buf.len += len;
}

/// Appends a signed integer.
#[inline]
pub(crate) fn push_int(buf: &mut OutBuf, x: i64) {
    let negative = x < 0;
    let v = x.unsigned_abs();
    let digits = digit_count(v);
    let len = usize::from(negative) + digits;
    let out = buf.room(len);
    out[0] = b'-';
    put_digits(out, len, v, digits);
    buf.len += len;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(f: impl Fn(&mut OutBuf)) -> String {
        let mut b = OutBuf::with_capacity(0);
        f(&mut b);
        String::from_utf8(b.as_slice().to_vec()).unwrap()
    }

    /// The writer's fixed-point formatting before this module: `f64::round`, a division by
    /// the power of ten, digits one at a time. The bytes must stay the same.
    fn reference_fixed(x: f64, decimals: usize) -> String {
        let scale = POW10[decimals];
        let ticks = (x * scale as f64).round() as i64;
        let sign = if ticks < 0 { "-" } else { "" };
        let ticks = ticks.unsigned_abs();
        if decimals == 0 {
            format!("{sign}{}", ticks / scale)
        } else {
            format!("{sign}{}.{:0decimals$}", ticks / scale, ticks % scale)
        }
    }

    #[test]
    fn fixed_point_is_the_same_bytes_as_before() {
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.004,
            -0.004,
            -0.006,
            0.5,
            -0.5,
            2.5,
            -2.5,
            1800.0005,
            86_399.999_5,
            0.499_999_999_999_999_94,
            4.5e15,
            -4.6e15,
            9.3e18,
            -9.3e18,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        values.extend(crate::signal::awkward_doubles(20_000));
        // Ties of the scaled value at two decimals.
        values.extend((0..2000).map(|i| (f64::from(i) - 1000.0 + 0.5) / 100.0));
        for &x in &values {
            for d in 0..=9 {
                assert_eq!(
                    text(|b| push_fixed(b, x, d)),
                    reference_fixed(x, d),
                    "{x:e} with {d} decimals"
                );
            }
        }
    }

    #[test]
    fn integers_and_growth() {
        assert_eq!(text(|b| push_int(b, i64::MIN)), "-9223372036854775808");
        assert_eq!(text(|b| push_int(b, 0)), "0");
        assert_eq!(text(|b| push_int(b, 1203)), "1203");
        // Far past the first room: the buffer grows.
        let long = text(|b| {
            for i in 0..1000 {
                push_int(b, i);
                b.push(b',');
                b.extend_from_slice(b"a label longer than sixteen bytes");
            }
        });
        assert!(long.starts_with("0,a label longer than sixteen bytes1,"));
        assert_eq!(long.matches(',').count(), 1000);
    }

    #[test]
    fn swap_hands_over_the_bytes_written() {
        let mut b = OutBuf::with_capacity(64);
        b.extend_from_slice(b"abc");
        let (old, len) = b.swap(Vec::new());
        assert_eq!(&old[..len], b"abc");
        assert_eq!(b.len(), 0);
        push_int(&mut b, -7);
        assert_eq!(b.as_slice(), b"-7");
    }
}
