//! Axis geometry of the indexing table.
//!
//! A position of the table is a turn θ of the sensitive axis about the vertical, clockwise from
//! U1, and an elevation ε above the horizontal (+90° = axis up, −90° = axis down). Its unit vector
//! in the table frame (x = U1, y = 90° clockwise of x, z = up) is
//! d = (cos ε cos θ, cos ε sin θ, sin ε).

use crate::math;
use crate::units::deg_to_rad;

/// Elevations with |ε| above this are *vertical* dwells (scale k_v, bias U0_v); at or below,
/// *horizontal* (k_h, U0_h). Tilted positions go to whichever they are closer to.
pub const VERTICAL_ELEVATION_THRESHOLD_RAD: f64 = core::f64::consts::FRAC_PI_4;

/// [`VERTICAL_ELEVATION_THRESHOLD_RAD`] in degrees, for positions given in degrees.
pub const VERTICAL_ELEVATION_THRESHOLD_DEG: f64 = 45.0;

/// Whether an elevation in degrees is a vertical dwell's (|ε| > 45°), as [`Axis::orientation`]
/// decides for an axis.
pub fn is_vertical_deg(elevation_deg: f64) -> bool {
    elevation_deg.abs() > VERTICAL_ELEVATION_THRESHOLD_DEG
}

/// Whether a dwell counts as horizontal or vertical for the scale and bias split (paper eq. 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Orientation {
    /// Axis in (or near) the horizontal plane.
    Horizontal,
    /// Axis up or down (or near it).
    Vertical,
}

/// An axis direction in degrees, for [`Axis::from_deg`]: named fields, so that the table angle
/// and the elevation cannot trade places at a call site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisDeg {
    /// Table angle θ, degrees clockwise from U1.
    pub theta_deg: f64,
    /// Elevation ε, degrees, +90 = up.
    pub elevation_deg: f64,
}

/// A sensitive-axis direction in the table frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// Table angle θ in radians, clockwise from U1.
    pub theta_rad: f64,
    /// Elevation ε in radians, +π/2 = up.
    pub elevation_rad: f64,
}

impl Axis {
    /// A horizontal axis turned `theta_deg` clockwise from U1.
    pub fn horizontal_deg(theta_deg: f64) -> Self {
        Self::from_deg(AxisDeg {
            theta_deg,
            elevation_deg: 0.0,
        })
    }

    /// An axis from table angle and elevation in degrees.
    ///
    /// ```
    /// use gyrocompass_core::geometry::{Axis, AxisDeg};
    /// let up = Axis::from_deg(AxisDeg { theta_deg: 0.0, elevation_deg: 90.0 });
    /// assert_eq!(up.unit_vector(), [0.0, 0.0, 1.0]);
    /// ```
    pub fn from_deg(deg: AxisDeg) -> Self {
        Self {
            theta_rad: deg_to_rad(deg.theta_deg),
            elevation_rad: deg_to_rad(deg.elevation_deg),
        }
    }

    /// The axis pointing up (U5).
    pub fn up() -> Self {
        Self::from_deg(AxisDeg {
            theta_deg: 0.0,
            elevation_deg: 90.0,
        })
    }

    /// The axis pointing down (U6).
    pub fn down() -> Self {
        Self::from_deg(AxisDeg {
            theta_deg: 0.0,
            elevation_deg: -90.0,
        })
    }

    /// Unit vector in the table frame. Exactly (0, 0, ±1) for ε = ±90°, so that vertical rows
    /// carry no spurious horizontal component from cos(π/2) ≈ 6e-17.
    pub fn unit_vector(&self) -> [f64; 3] {
        let half_pi = core::f64::consts::FRAC_PI_2;
        if (self.elevation_rad - half_pi).abs() < 1e-12 {
            return [0.0, 0.0, 1.0];
        }
        if (self.elevation_rad + half_pi).abs() < 1e-12 {
            return [0.0, 0.0, -1.0];
        }
        let ce = math::cos(self.elevation_rad);
        let (ct, st) = exact_cos_sin(self.theta_rad);
        [ce * ct, ce * st, math::sin(self.elevation_rad)]
    }

    /// d · v for a table-frame vector v.
    pub fn dot(&self, v: &[f64; 3]) -> f64 {
        let d = self.unit_vector();
        d[0] * v[0] + d[1] * v[1] + d[2] * v[2]
    }

    /// Horizontal or vertical, by [`VERTICAL_ELEVATION_THRESHOLD_RAD`].
    pub fn orientation(&self) -> Orientation {
        if self.elevation_rad.abs() > VERTICAL_ELEVATION_THRESHOLD_RAD {
            Orientation::Vertical
        } else {
            Orientation::Horizontal
        }
    }
}

/// cos and sin with exact values at multiples of 90° (to 1e-12 rad), so that the paper's
/// positions give the exact ±1/0 components the closed forms assume.
fn exact_cos_sin(theta_rad: f64) -> (f64, f64) {
    let quarter = core::f64::consts::FRAC_PI_2;
    let k = math::round(theta_rad / quarter);
    if (theta_rad - k * quarter).abs() < 1e-12 {
        match (k as i64).rem_euclid(4) {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        (math::cos(theta_rad), math::sin(theta_rad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_positions_have_exact_unit_vectors() {
        assert_eq!(Axis::horizontal_deg(0.0).unit_vector(), [1.0, 0.0, 0.0]);
        assert_eq!(Axis::horizontal_deg(90.0).unit_vector(), [0.0, 1.0, 0.0]);
        assert_eq!(Axis::horizontal_deg(180.0).unit_vector(), [-1.0, 0.0, 0.0]);
        assert_eq!(Axis::horizontal_deg(270.0).unit_vector(), [0.0, -1.0, 0.0]);
        assert_eq!(Axis::horizontal_deg(-90.0).unit_vector(), [0.0, -1.0, 0.0]);
        assert_eq!(Axis::up().unit_vector(), [0.0, 0.0, 1.0]);
        assert_eq!(Axis::down().unit_vector(), [0.0, 0.0, -1.0]);
        assert_eq!(Axis::up().orientation(), Orientation::Vertical);
        assert_eq!(
            Axis::from_deg(AxisDeg {
                theta_deg: 30.0,
                elevation_deg: 20.0
            })
            .orientation(),
            Orientation::Horizontal
        );
    }

    #[test]
    fn tilted_axis_is_unit_length() {
        let d = Axis::from_deg(AxisDeg {
            theta_deg: 33.0,
            elevation_deg: 20.0,
        })
        .unit_vector();
        let n = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        assert!((n - 1.0).abs() < 1e-15);
    }
}
