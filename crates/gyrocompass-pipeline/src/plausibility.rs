//! Plausibility of a cycle's Earth-rate signal: a log in the wrong rate unit (°/s values under a
//! `rate_dph` header, rad/s under `rate_dps` …) still gives an azimuth, so the size of the
//! measured Earth-rate vector is checked against the Earth rate and the result warns instead of
//! staying silent.
//!
//! The rules (documented in `docs/output.md`), with Ω = 15.041 °/h and g the Earth rate the
//! cycle measured (the least-squares g when it solved, else the closed forms' signals):
//! - |g| (needs a vertical position) must be within a factor [`EARTH_RATE_FACTOR`] of Ω: with
//!   scales k_h, k_v near 1, |g|² = k_h² Ω² cos² φ + k_v² Ω² sin² φ lies between the smaller and
//!   the larger of k_h² Ω², k_v² Ω² at every latitude, so this needs no latitude.
//! - The horizontal amplitude g_h = k_h Ω cos φ is at most k_h Ω at any latitude, so without a
//!   latitude g_h above [`EARTH_RATE_FACTOR`]·Ω is implausible; a small g_h is plausible near a
//!   pole, so no lower bound is set without a latitude.
//! - With `--latitude`, the scales of eq. 10, k_h and k_v, must lie in [`SCALE_RANGE`].
//!
//! # References
//! Zamorskyi et al. 2022, eq. 10 (k_h, k_v); the sensor model `U = U0 + k·(d·Ω)`.

use gyrocompass_core::earth::EARTH_RATE_RAD_S;
use gyrocompass_core::units::rad_to_deg;

/// Largest accepted ratio between |g| and the Earth rate (either way).
pub const EARTH_RATE_FACTOR: f64 = 2.0;

/// Accepted range of the scale factors k_h and k_v of eq. 10 (dimensionless).
pub const SCALE_RANGE: (f64, f64) = (0.2, 5.0);

/// The Earth rate Ω in °/h.
fn earth_rate_dph() -> f64 {
    rad_to_deg(EARTH_RATE_RAD_S) * 3600.0
}

/// What one cycle measured, in the units of the interface.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeasuredEarthRate {
    /// Horizontal amplitude g_h = k_h Ω cos φ, °/h.
    pub horizontal_dph: Option<f64>,
    /// Vertical component g_v = k_v Ω sin φ, °/h (`None` without vertical positions).
    pub vertical_dph: Option<f64>,
    /// k_h of eq. 10 (needs the latitude).
    pub scale_h: Option<f64>,
    /// k_v of eq. 10 (needs the latitude).
    pub scale_v: Option<f64>,
}

/// The warning of one cycle, `None` when everything is plausible: one line naming each rule
/// that failed with the measured value, then the likely cause.
pub fn warning(m: &MeasuredEarthRate) -> Option<String> {
    let omega = earth_rate_dph();
    let mut findings = Vec::new();
    let outside = |ratio: f64| {
        !ratio.is_finite() || !(1.0 / EARTH_RATE_FACTOR..=EARTH_RATE_FACTOR).contains(&ratio)
    };
    match (m.horizontal_dph, m.vertical_dph) {
        (Some(h), Some(v)) if outside(h.hypot(v) / omega) => findings.push(format!(
            "|g| = {} °/h is {}× the Earth rate {omega:.3} °/h (accepted: within a factor \
             {EARTH_RATE_FACTOR})",
            sig(h.hypot(v)),
            sig(h.hypot(v) / omega)
        )),
        (Some(h), None) if !(h / omega).is_finite() || h / omega > EARTH_RATE_FACTOR => findings
            .push(format!(
                "the horizontal amplitude {} °/h is {}× the Earth rate {omega:.3} °/h (at most \
             {EARTH_RATE_FACTOR}× at any latitude)",
                sig(h),
                sig(h / omega)
            )),
        _ => {}
    }
    let (lo, hi) = SCALE_RANGE;
    let scales: Vec<String> = [("k_h", m.scale_h), ("k_v", m.scale_v)]
        .into_iter()
        .filter_map(|(name, k)| {
            k.filter(|k| !(lo..=hi).contains(k))
                .map(|k| format!("{name} = {}", sig(k)))
        })
        .collect();
    if !scales.is_empty() {
        findings.push(format!(
            "{} outside [{lo}, {hi}] at the given latitude",
            scales.join(" and ")
        ));
    }
    if findings.is_empty() {
        return None;
    }
    Some(format!(
        "implausible Earth-rate signal: {}; check the rate unit of the log (rate_dph is °/h, \
         rate_dps °/s, rate_radps rad/s){}",
        findings.join("; "),
        if scales.is_empty() {
            ""
        } else {
            ", the latitude and the sign of the vertical positions"
        }
    ))
}

/// Four significant digits, in decimal notation for the magnitudes a rate takes.
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = if a == 0.0 {
        3
    } else {
        (3 - a.log10().floor() as i32).clamp(0, 7) as usize
    };
    format!("{x:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn omega() -> f64 {
        earth_rate_dph()
    }

    #[test]
    fn a_plausible_cycle_has_no_warning() {
        // The paper's sensor: k_h ≈ 1.02, k_v ≈ 1.28 at 50.429°.
        let phi = 50.429_f64.to_radians();
        let m = MeasuredEarthRate {
            horizontal_dph: Some(1.021 * omega() * phi.cos()),
            vertical_dph: Some(1.280 * omega() * phi.sin()),
            scale_h: Some(1.021),
            scale_v: Some(1.280),
        };
        assert_eq!(warning(&m), None);
    }

    #[test]
    fn degrees_per_second_under_a_dph_header_warns() {
        // °/s values read as °/h: every rate 3600× too small.
        let phi = 50.429_f64.to_radians();
        let m = MeasuredEarthRate {
            horizontal_dph: Some(omega() * phi.cos() / 3600.0),
            vertical_dph: Some(omega() * phi.sin() / 3600.0),
            scale_h: Some(1.0 / 3600.0),
            scale_v: Some(1.0 / 3600.0),
        };
        let w = warning(&m).expect("a warning");
        assert!(
            w.starts_with(
                "implausible Earth-rate signal: |g| = 0.004178 °/h is 0.0002778× the Earth rate"
            ),
            "{w}"
        );
        assert!(
            w.contains("k_h = 0.0002778 and k_v = 0.0002778 outside [0.2, 5]"),
            "{w}"
        );
    }

    #[test]
    fn horizontal_only_without_latitude_checks_the_upper_bound() {
        let big = MeasuredEarthRate {
            horizontal_dph: Some(3600.0 * omega() * 0.6),
            ..Default::default()
        };
        let w = warning(&big).expect("a warning");
        assert!(w.contains("(at most 2× at any latitude)"), "{w}");
        // Near a pole the horizontal amplitude is small: no warning.
        let small = MeasuredEarthRate {
            horizontal_dph: Some(omega() * 0.01),
            ..Default::default()
        };
        assert_eq!(warning(&small), None);
    }

    #[test]
    fn factor_two_is_the_boundary() {
        let at = |r: f64| MeasuredEarthRate {
            horizontal_dph: Some(0.0),
            vertical_dph: Some(r * omega()),
            ..Default::default()
        };
        assert_eq!(warning(&at(1.99)), None);
        assert_eq!(warning(&at(0.51)), None);
        assert!(warning(&at(2.01)).is_some());
        assert!(warning(&at(0.49)).is_some());
        assert!(warning(&at(f64::NAN)).is_some());
    }

    #[test]
    fn a_negative_vertical_scale_warns() {
        let m = MeasuredEarthRate {
            scale_v: Some(-1.0),
            ..Default::default()
        };
        assert!(warning(&m)
            .expect("a warning")
            .contains("k_v = -1.000 outside"));
    }
}
