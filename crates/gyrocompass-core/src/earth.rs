//! The Earth-rate model: what a static sensitive axis sees.
//!
//! In the local level frame North-East-Up at latitude φ the Earth's rotation is
//! Ω = (Ω cos φ, 0, Ω sin φ) with the sidereal rate Ω = 7.292115·10⁻⁵ rad/s (WGS 84 / GRS 80 value).
//! A horizontal axis at azimuth α (clockwise from true north) sees Ω cos φ cos α; the vertical
//! axis up sees Ω sin φ.

use crate::geometry::Axis;
use crate::math;
use crate::units::{deg_to_rad, rad_per_s_to_dph};

/// Sidereal Earth rate in rad/s (WGS 84 ω_ie).
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;

/// Sidereal Earth rate in °/h (≈ 15.041 067 °/h).
pub fn earth_rate_dph() -> f64 {
    rad_per_s_to_dph(EARTH_RATE_RAD_S)
}

/// A site and the orientation of the table on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Geodetic latitude φ in radians, positive north.
    pub latitude_rad: f64,
    /// True azimuth A of the table's reference direction (the axis at U1), radians clockwise from
    /// true north.
    pub azimuth_rad: f64,
}

/// A site in degrees, for [`Site::from_deg`]: named fields, so that the two angles cannot
/// trade places at a call site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteDeg {
    /// Geodetic latitude φ, degrees, positive north.
    pub latitude_deg: f64,
    /// True azimuth A of the table's reference direction, degrees clockwise from true north.
    pub azimuth_deg: f64,
}

impl Site {
    /// A site from latitude and azimuth in degrees.
    ///
    /// ```
    /// use gyrocompass_core::earth::{Site, SiteDeg};
    /// let site = Site::from_deg(SiteDeg { latitude_deg: 50.429, azimuth_deg: 18.887 });
    /// assert!((site.latitude_rad.to_degrees() - 50.429).abs() < 1e-12);
    /// ```
    pub fn from_deg(deg: SiteDeg) -> Self {
        Self {
            latitude_rad: deg_to_rad(deg.latitude_deg),
            azimuth_rad: deg_to_rad(deg.azimuth_deg),
        }
    }

    /// The Earth-rate vector in the table frame (x = U1 axis, y = 90° clockwise, z = up), rad/s:
    /// Ω·(cos φ cos A, −cos φ sin A, sin φ). docs/method.md §6.
    pub fn earth_rate_table_rad_s(&self) -> [f64; 3] {
        let (cl, sl) = (math::cos(self.latitude_rad), math::sin(self.latitude_rad));
        let (ca, sa) = (math::cos(self.azimuth_rad), math::sin(self.azimuth_rad));
        [
            EARTH_RATE_RAD_S * cl * ca,
            -EARTH_RATE_RAD_S * cl * sa,
            EARTH_RATE_RAD_S * sl,
        ]
    }
}

/// The Earth-rate projection d·Ω that an ideal gyro along `axis` sees at `site`, rad/s.
pub fn site_projection_rad_s(site: &Site, axis: &Axis) -> f64 {
    axis.dot(&site.earth_rate_table_rad_s())
}

/// The Earth-rate projection d·Ω that an ideal gyro along `axis` sees at `site`, °/h.
pub fn site_projection_dph(site: &Site, axis: &Axis) -> f64 {
    rad_per_s_to_dph(site_projection_rad_s(site, axis))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value 15.041067 of docs/method.md §1 is printed to 8 significant digits.
    const PRINTED_DIGITS_DPH: f64 = 5e-7;

    #[test]
    fn earth_rate_in_dph_matches_domain() {
        assert!((earth_rate_dph() - 15.041_067).abs() < PRINTED_DIGITS_DPH);
    }

    #[test]
    fn north_axis_at_equator_sees_full_rate_and_east_sees_none() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 0.0,
            azimuth_deg: 0.0,
        });
        assert!(
            (site_projection_dph(&site, &Axis::horizontal_deg(0.0)) - earth_rate_dph()).abs()
                < 1e-12
        );
        assert!(site_projection_dph(&site, &Axis::horizontal_deg(90.0)).abs() < 1e-12);
        assert!(site_projection_dph(&site, &Axis::up()).abs() < 1e-12);
    }

    #[test]
    fn axis_pointing_east_after_turn_sees_nothing() {
        // U1 points 30° east of north; turning 60° clockwise points due east.
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 45.0,
            azimuth_deg: 30.0,
        });
        assert!(site_projection_dph(&site, &Axis::horizontal_deg(60.0)).abs() < 1e-12);
        // The vertical sees Ω sin φ.
        let up = site_projection_dph(&site, &Axis::up());
        assert!((up - earth_rate_dph() * (45f64).to_radians().sin()).abs() < 1e-12);
    }
}
