//! clap value parsers for numeric flags: a value that is not finite, or not positive where a
//! positive number is needed, is refused while the arguments are parsed (bad usage, exit 2),
//! before any work starts.

/// Parses a finite number (no NaN, no infinity).
pub fn finite(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{text:?} is not a finite number"))
    }
}

/// Parses a finite number > 0.
pub fn positive(text: &str) -> Result<f64, String> {
    let v = finite(text)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{text:?} is not a positive number"))
    }
}

/// Parses a finite number >= 0.
pub fn non_negative(text: &str) -> Result<f64, String> {
    let v = finite(text)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{text:?} is negative"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_is_not_a_usable_number() {
        assert_eq!(finite("-1.5"), Ok(-1.5));
        assert!(finite("nan").is_err());
        assert!(finite("inf").is_err());
        assert!(finite("1e999").is_err());
        assert!(finite("abc").is_err());
        assert_eq!(positive("1e3"), Ok(1000.0));
        assert!(positive("0").is_err());
        assert!(positive("-2").is_err());
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-0.1").is_err());
    }
}
