//! Float functions that work with and without `std`, and give the same bits on every machine.
//!
//! Transcendental functions (sin, cos, atan, atan2, hypot) always come from the pure-Rust `libm`
//! crate, not the platform's C library, whose last bit differs between systems: the simulator
//! promises byte-identical output for a seed on any machine. Square root, floor and round are
//! exact in IEEE 754, so the inherent methods are used with `std`.

/// Square root.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

/// Sine of an angle in radians.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of an angle in radians.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// Four-quadrant arctangent of `y / x`, in (−π, π].
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// Arctangent, in (−π/2, π/2).
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// `sqrt(x² + y²)` without undue overflow or underflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// Largest integer not greater than `x`.
#[inline]
pub fn floor(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.floor()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::floor(x)
    }
}

/// Nearest integer, halfway cases away from zero.
#[inline]
pub fn round(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.round()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::round(x)
    }
}

/// Wraps an angle in radians into [0, 2π).
#[inline]
pub fn wrap_two_pi(x: f64) -> f64 {
    let tau = core::f64::consts::TAU;
    let r = x - tau * floor(x / tau);
    // `x - tau*floor(x/tau)` can round up to exactly tau for tiny negative x.
    if r >= tau {
        0.0
    } else {
        r
    }
}

/// Wraps an angle in radians into (−π, π].
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let r = wrap_two_pi(x);
    if r > core::f64::consts::PI {
        r - core::f64::consts::TAU
    } else {
        r
    }
}

/// Wraps an angle in degrees into [0, 360): `x.rem_euclid(360.0)`, except that the value
/// 360.0, which `rem_euclid` returns for tiny negative `x` (−1e−15 % 360 + 360 rounds up), is
/// 0.0.
#[inline]
pub fn wrap_360_deg(x: f64) -> f64 {
    let mut r = x % 360.0;
    if r < 0.0 {
        r += 360.0;
    }
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// Wraps an angle in degrees into (−180, 180].
#[inline]
pub fn wrap_180_deg(x: f64) -> f64 {
    let r = wrap_360_deg(x);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    #[test]
    fn wrapping_lands_in_range() {
        for x in [-7.0, -PI, -1e-18, 0.0, 1e-18, PI, TAU, 3.0 * TAU + 0.5] {
            let w = wrap_two_pi(x);
            assert!((0.0..TAU).contains(&w), "{x} -> {w}");
            let p = wrap_pi(x);
            assert!(p > -PI && p <= PI, "{x} -> {p}");
        }
        assert_eq!(wrap_pi(-PI), PI);
    }

    #[test]
    fn degree_wrapping_is_rem_euclid_in_range() {
        for x in [
            -725.5,
            -360.0,
            -180.0,
            -1e-3,
            0.0,
            12.25,
            180.0,
            359.5,
            360.0,
            1e6 + 0.5,
        ] {
            let w = wrap_360_deg(x);
            assert_eq!(w, x.rem_euclid(360.0), "{x}");
            let h = wrap_180_deg(x);
            assert!(h > -180.0 && h <= 180.0, "{x} -> {h}");
        }
        // rem_euclid rounds up to the excluded end here.
        assert_eq!((-1e-15f64).rem_euclid(360.0), 360.0);
        assert_eq!(wrap_360_deg(-1e-15), 0.0);
        assert_eq!(wrap_180_deg(-180.0), 180.0);
        assert_eq!(wrap_180_deg(190.0), -170.0);
    }
}
