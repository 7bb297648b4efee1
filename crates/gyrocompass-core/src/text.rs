//! Input text quoted in messages, without allocating: cut to a number of characters (with "…"),
//! control characters optionally escaped, so that neither a huge field nor a terminal escape
//! sequence from a file reaches the user's terminal as it is.

use core::fmt;

/// The characters of an input text quoted in a message by default.
pub const EXCERPT_CHARS: usize = 40;

/// A [`fmt::Display`] of the first `chars` characters of `text`, "…" when cut, and with
/// `escape`, every control character as its Rust escape (`\u{1b}`, `\r`, `\0`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Excerpt<'a> {
    /// The text.
    pub text: &'a str,
    /// The most characters shown.
    pub chars: usize,
    /// Whether control characters are escaped.
    pub escape: bool,
}

impl<'a> Excerpt<'a> {
    /// The first [`EXCERPT_CHARS`] characters, control characters escaped.
    pub fn new(text: &'a str) -> Self {
        Self {
            text,
            chars: EXCERPT_CHARS,
            escape: true,
        }
    }
}

impl fmt::Display for Excerpt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, c) in self.text.chars().enumerate() {
            if i == self.chars {
                return f.write_str("…");
            }
            if self.escape && c.is_control() {
                write!(f, "{}", c.escape_debug())?;
            } else {
                write!(f, "{c}")?;
            }
        }
        Ok(())
    }
}

/// A number in a message: the shortest text that reads back to the same `f64`, with an exponent
/// when the plain form would be long (`1e300`, not 301 digits; `1e-300`, not 300 zeros).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e16).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;

    #[test]
    fn cuts_and_escapes() {
        assert_eq!(format!("{}", Excerpt::new("1.5")), "1.5");
        let long = "é".repeat(50);
        assert_eq!(
            format!("{}", Excerpt::new(&long)),
            format!("{}…", "é".repeat(40))
        );
        assert_eq!(
            format!("{}", Excerpt::new("a\u{1b}[31m\r\0")),
            "a\\u{1b}[31m\\r\\0"
        );
        let raw = Excerpt {
            escape: false,
            ..Excerpt::new("a\rb")
        };
        assert_eq!(format!("{raw}"), "a\rb");
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(format!("{}", Num(1e300)), "1e300");
        assert_eq!(format!("{}", Num(-2.5e-300)), "-2.5e-300");
        assert_eq!(format!("{}", Num(0.1)), "0.1");
        assert_eq!(format!("{}", Num(123456.5)), "123456.5");
        assert_eq!(format!("{}", Num(-9.78)), "-9.78");
    }
}
