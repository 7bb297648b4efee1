//! The paper's closed forms on the six positions U1…U6 (Zamorskyi et al. 2022).
//!
//! - Azimuth, eq. 2: A = atan2(U4 − U2, U1 − U3), in [0°, 360°).
//! - Latitude, eq. 3, and with the scale-ratio correction, eq. 12, in the stable form of
//!   docs/method.md §6: tan φ = κ·(U5 − U6)/h with h = √((U1 − U3)² + (U4 − U2)²), κ = k_h/k_v (1 for
//!   eq. 3). It equals atan(κ cos A (U5 − U6)/(U1 − U3)) with cos A inside the arctangent, and has
//!   no 0/0 at A = ±90°.
//! - Bias and scale with a known latitude, eq. 10.
//!
//! The forms need no bias or scale: U → a·U + b with a > 0 leaves A and φ unchanged.

use crate::earth::earth_rate_dph;
use crate::math;
use crate::CoreError;

/// The six dwell values the closed forms use, °/h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRates {
    /// Horizontal, θ = 0°.
    pub u1_dph: f64,
    /// Horizontal, θ = 90°.
    pub u2_dph: f64,
    /// Horizontal, θ = 180°.
    pub u3_dph: f64,
    /// Horizontal, θ = 270°.
    pub u4_dph: f64,
    /// Vertical up (absent: no latitude).
    pub u5_dph: Option<f64>,
    /// Vertical down (absent: no latitude).
    pub u6_dph: Option<f64>,
}

impl PaperRates {
    /// (U1 − U3, U4 − U2) = 2 k_h Ω cos φ · (cos A, sin A), °/h: the numerator and denominator of
    /// eq. 2.
    pub fn horizontal_differences(&self) -> (f64, f64) {
        (self.u1_dph - self.u3_dph, self.u4_dph - self.u2_dph)
    }
}

/// The closed-form solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperSolution {
    /// True azimuth of U1, radians in [0, 2π) (eq. 2).
    pub azimuth_rad: f64,
    /// Horizontal signal h = √((U1 − U3)² + (U4 − U2)²) = 2 k_h Ω cos φ, °/h.
    pub horizontal_signal_dph: f64,
    /// Vertical signal v = U5 − U6 = 2 k_v Ω sin φ, °/h (`None` without U5, U6).
    pub vertical_signal_dph: Option<f64>,
    /// Latitude by eq. 3 (κ = 1), radians.
    pub latitude_rad: Option<f64>,
    /// Latitude by eq. 12 with the given κ = k_h/k_v, radians (`None` without κ).
    pub latitude_corrected_rad: Option<f64>,
    /// The scale ratio κ used for `latitude_corrected_rad`.
    pub k_ratio: Option<f64>,
}

impl PaperSolution {
    /// Azimuth in degrees, [0, 360).
    pub fn azimuth_deg(&self) -> f64 {
        crate::units::rad_to_deg(self.azimuth_rad)
    }

    /// Latitude by eq. 3 in degrees.
    pub fn latitude_deg(&self) -> Option<f64> {
        self.latitude_rad.map(crate::units::rad_to_deg)
    }

    /// Latitude by eq. 12 in degrees.
    pub fn latitude_corrected_deg(&self) -> Option<f64> {
        self.latitude_corrected_rad.map(crate::units::rad_to_deg)
    }

    /// Latitude "as typeset" in the paper, φ = cos A · atan(κ (U5 − U6)/(U1 − U3)), with cos A
    /// outside the arctangent. Only for reproducing the paper's published latitudes; it is not
    /// physical (docs/method.md §4). `None` without U5/U6 or when U1 − U3 = 0.
    pub fn latitude_as_typeset_rad(&self, k_ratio: f64) -> Option<f64> {
        let v = self.vertical_signal_dph?;
        let ca = math::cos(self.azimuth_rad);
        let x = self.horizontal_signal_dph * ca; // U1 − U3
        (x != 0.0).then(|| ca * math::atan(k_ratio * v / x))
    }

    /// 1σ of azimuth and of the latitude (with κ, or 1) for a white error `sigma_dph` on each
    /// dwell value: σ_A = √2 σ/h, σ_φ = √2 σ √(h²κ² + κ²v²)/(h² + κ²v²) (first order).
    pub fn sigmas_rad(&self, sigma_dph: f64, k_ratio: Option<f64>) -> (f64, Option<f64>) {
        let h = self.horizontal_signal_dph;
        let sigma_a = core::f64::consts::SQRT_2 * sigma_dph / h;
        let sigma_phi = self.vertical_signal_dph.map(|v| {
            let k = k_ratio.unwrap_or(1.0);
            let kv = k * v;
            let den = h * h + kv * kv;
            core::f64::consts::SQRT_2 * sigma_dph * math::sqrt(k * k * h * h + kv * kv) / den
        });
        (sigma_a, sigma_phi)
    }
}

/// Solves eqs. 2, 3 and (with `k_ratio`) 12.
///
/// # Errors
/// [`CoreError::NonFinite`] if a value is NaN/∞; [`CoreError::DegenerateGeometry`] if the
/// horizontal signal is zero (at a pole, or a dead sensor), so that azimuth is undefined;
/// [`CoreError::InvalidParameter`] for a non-positive or non-finite `k_ratio`.
pub fn solve(rates: &PaperRates, k_ratio: Option<f64>) -> Result<PaperSolution, CoreError> {
    let all = [
        Some(rates.u1_dph),
        Some(rates.u2_dph),
        Some(rates.u3_dph),
        Some(rates.u4_dph),
        rates.u5_dph,
        rates.u6_dph,
    ];
    if let Some(index) = all.iter().position(|u| u.is_some_and(|u| !u.is_finite())) {
        return Err(CoreError::NonFinite { index });
    }
    if let Some(k) = k_ratio {
        if !(k.is_finite() && k > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "k_ratio",
                reason: "the scale ratio k_h/k_v must be a positive finite number",
            });
        }
    }
    let (x, y) = rates.horizontal_differences();
    let h = math::hypot(x, y);
    if h == 0.0 || !h.is_finite() {
        return Err(CoreError::DegenerateGeometry {
            reason: "no horizontal Earth-rate signal (U1 = U3 and U2 = U4): azimuth is undefined",
        });
    }
    let azimuth_rad = math::wrap_two_pi(math::atan2(y, x));
    let v = match (rates.u5_dph, rates.u6_dph) {
        (Some(u5), Some(u6)) => Some(u5 - u6),
        _ => None,
    };
    let latitude_rad = v.map(|v| math::atan2(v, h));
    let latitude_corrected_rad = match (v, k_ratio) {
        (Some(v), Some(k)) => Some(math::atan2(k * v, h)),
        _ => None,
    };
    Ok(PaperSolution {
        azimuth_rad,
        horizontal_signal_dph: h,
        vertical_signal_dph: v,
        latitude_rad,
        latitude_corrected_rad,
        k_ratio,
    })
}

/// Bias and scale of the horizontal and vertical dwells for a known latitude (eq. 10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasScale {
    /// U0_h = (U1 + U2 + U3 + U4)/4, °/h.
    pub bias_h_dph: f64,
    /// k_h = h / (2 Ω cos φ) (`None` at a pole).
    pub scale_h: Option<f64>,
    /// U0_v = (U5 + U6)/2, °/h.
    pub bias_v_dph: Option<f64>,
    /// k_v = (U5 − U6) / (2 Ω sin φ) (`None` at the equator or without U5/U6).
    pub scale_v: Option<f64>,
}

impl BiasScale {
    /// k = k_h / k_v (eq. 11), when both are known.
    pub fn k_ratio(&self) -> Option<f64> {
        match (self.scale_h, self.scale_v) {
            (Some(h), Some(v)) if v != 0.0 => Some(h / v),
            _ => None,
        }
    }
}

/// Minimum |cos φ| or |sin φ| for a scale factor to be computed (≈ 0.06° from a pole or the
/// equator, where the signal it divides by vanishes).
const SCALE_DIVISOR_MIN: f64 = 1e-3;

/// Eq. 10 at the known latitude `latitude_rad`.
pub fn bias_scale(rates: &PaperRates, latitude_rad: f64) -> BiasScale {
    let omega = earth_rate_dph();
    let (x, y) = rates.horizontal_differences();
    let (c, s) = (math::cos(latitude_rad), math::sin(latitude_rad));
    let vertical = match (rates.u5_dph, rates.u6_dph) {
        (Some(u5), Some(u6)) => Some((u5, u6)),
        _ => None,
    };
    BiasScale {
        bias_h_dph: (rates.u1_dph + rates.u2_dph + rates.u3_dph + rates.u4_dph) / 4.0,
        scale_h: (c.abs() > SCALE_DIVISOR_MIN).then(|| math::hypot(x, y) / (2.0 * omega * c)),
        bias_v_dph: vertical.map(|(u5, u6)| (u5 + u6) / 2.0),
        scale_v: vertical
            .filter(|_| s.abs() > SCALE_DIVISOR_MIN)
            .map(|(u5, u6)| (u5 - u6) / (2.0 * omega * s)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::earth::{site_projection_dph, Site, SiteDeg};
    use crate::geometry::Axis;
    use crate::units::{deg_to_rad, rad_to_deg};

    /// Rates of a gyro with separate horizontal/vertical bias and scale at a site.
    fn rates(site: &Site, bh: f64, kh: f64, bv: f64, kv: f64) -> PaperRates {
        let h = |theta: f64| bh + kh * site_projection_dph(site, &Axis::horizontal_deg(theta));
        PaperRates {
            u1_dph: h(0.0),
            u2_dph: h(90.0),
            u3_dph: h(180.0),
            u4_dph: h(270.0),
            u5_dph: Some(bv + kv * site_projection_dph(site, &Axis::up())),
            u6_dph: Some(bv + kv * site_projection_dph(site, &Axis::down())),
        }
    }

    /// The hand-computed case from the paper's eq. 10 numbers.
    /// docs/method.md §5 prints U1 = −28.89 and U6 = −52.71 to two decimals.
    #[test]
    fn paper_eq10_numbers_by_hand() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.429,
            azimuth_deg: 18.887,
        });
        let r = rates(&site, -38.15, 1.021, -37.87, 1.280);
        let printed = 0.005;
        assert!((r.u1_dph - -28.89).abs() < printed, "U1 = {}", r.u1_dph);
        assert!(
            (r.u6_dph.unwrap() - -52.71).abs() < printed,
            "U6 = {}",
            r.u6_dph.unwrap()
        );
        let sol = solve(&r, Some(0.797)).unwrap();
        assert!((sol.azimuth_deg() - 18.887).abs() < 1e-9);
        // Uncorrected: tan φ = (k_v/k_h) tan 50.429° → 56.56°; corrected with the rounded
        // k = 0.797 (true ratio 1.021/1.280 = 0.79766) → 50.41°.
        let phi3 = sol.latitude_deg().unwrap();
        let expected3 = rad_to_deg((1.280 / 1.021 * deg_to_rad(50.429).tan()).atan());
        assert!((phi3 - expected3).abs() < 1e-9);
        assert!((phi3 - 56.6).abs() < 0.05, "{phi3}");
        let phi12 = sol.latitude_corrected_deg().unwrap();
        assert!((phi12 - 50.41).abs() < 0.01, "{phi12}");
        let bs = bias_scale(&r, deg_to_rad(50.429));
        assert!((bs.bias_h_dph - -38.15).abs() < 1e-12);
        assert!((bs.scale_h.unwrap() - 1.021).abs() < 1e-12);
        assert!((bs.bias_v_dph.unwrap() - -37.87).abs() < 1e-12);
        assert!((bs.scale_v.unwrap() - 1.280).abs() < 1e-12);
    }

    #[test]
    fn typeset_form_differs_from_physical() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.429,
            azimuth_deg: 18.887,
        });
        let r = rates(&site, 0.0, 1.0, 0.0, 1.0);
        let sol = solve(&r, None).unwrap();
        let typeset = rad_to_deg(sol.latitude_as_typeset_rad(1.0).unwrap());
        // cos A · atan(tan φ / cos A) = 0.946 · 51.9° ≈ 49.1°, not 50.429°.
        assert!((typeset - 50.429).abs() > 1.0);
        assert!((sol.latitude_deg().unwrap() - 50.429).abs() < 1e-9);
    }

    #[test]
    fn no_signal_is_degenerate_not_nan() {
        let r = PaperRates {
            u1_dph: 5.0,
            u2_dph: 5.0,
            u3_dph: 5.0,
            u4_dph: 5.0,
            u5_dph: None,
            u6_dph: None,
        };
        assert!(matches!(
            solve(&r, None),
            Err(CoreError::DegenerateGeometry { .. })
        ));
        let r = PaperRates {
            u1_dph: f64::NAN,
            ..r
        };
        assert_eq!(solve(&r, None), Err(CoreError::NonFinite { index: 0 }));
    }

    #[test]
    fn white_noise_sigmas_match_domain_closed_forms() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.0,
            azimuth_deg: 40.0,
        });
        let kh = 1.1;
        let kv = 0.9;
        let sol = solve(&rates(&site, 3.0, kh, 2.0, kv), Some(kh / kv)).unwrap();
        let sigma_d = 0.01;
        let (sa, sp) = sol.sigmas_rad(sigma_d, Some(kh / kv));
        let omega = earth_rate_dph();
        let phi = deg_to_rad(50.0);
        let expect_a = sigma_d / (2f64.sqrt() * kh * omega * phi.cos());
        let kappa = kh / kv;
        let expect_p = sigma_d * (kappa * kappa * phi.cos().powi(2) + phi.sin().powi(2)).sqrt()
            / (2f64.sqrt() * kh * omega);
        assert!((sa / expect_a - 1.0).abs() < 1e-12);
        assert!((sp.unwrap() / expect_p - 1.0).abs() < 1e-12);
    }
}
