//! Quoting input in messages: cut to a length and with control characters escaped, so that a
//! huge or hostile field never becomes a huge or terminal-controlling error line.

use gyrocompass_core::text::Excerpt;
pub use gyrocompass_core::text::EXCERPT_CHARS;

/// `text` cut to [`EXCERPT_CHARS`] characters (with "…" when cut), for quoting with `{:?}`
/// (which escapes control characters itself), so that a huge bad field does not become a huge
/// message.
pub fn excerpt(text: &str) -> String {
    cut(text, EXCERPT_CHARS)
}

/// `text` cut to `chars` characters, with "…" when cut.
pub fn cut(text: &str, chars: usize) -> String {
    Excerpt {
        text,
        chars,
        escape: false,
    }
    .to_string()
}

/// `text` with control characters escaped (`\u{1b}`, `\r`), for texts printed without quotes.
pub fn escape_controls(text: &str) -> String {
    Excerpt {
        text,
        chars: usize::MAX,
        escape: true,
    }
    .to_string()
}

/// [`excerpt`] with control characters escaped.
pub fn excerpt_escaped(text: &str) -> String {
    Excerpt::new(text).to_string()
}
