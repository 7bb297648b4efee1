//! Measured table tilt: each dwell's sensing axis in the local level frame
//! (docs/method.md §7.1).
//!
//! A tilted table is a small rotation of the table frame (x = U1, y = 90° clockwise of x,
//! z = the turning axis) against the *level frame* (x_L horizontal, in the vertical plane of the
//! table's x axis, so that the azimuth A of U1 is the azimuth of x_L; y_L horizontal, 90°
//! clockwise of x_L; z_L up). [`TableTilt`] says by how much the +x end (θ = 0) and the +y end
//! (θ = 90°) of the table are lowered; [`LevelFrame`] is the rotation, built exactly as the
//! simulator builds it (x_T in the x_L–z_L plane, y_T orthogonalised against it).
//!
//! To the gyro the tilt adds a first harmonic in θ, d_z(θ)·Ω sin φ with
//! d_z(θ) = (R e_θ)_z = X cos θ + Y sin θ (X, Y the sines of the elevations of the table's x and
//! y axes), that it cannot tell from the Earth rate's own first harmonic (docs/method.md §7).
//! Measured, it is removed: [`level_observations`] turns the observations of a tilted table into
//! those of a level one (the level-frame axis of every dwell, and the vertical Earth rate that
//! the tilt mixes into the horizontal dwells subtracted), so that every estimator — the closed
//! forms through [`paper_rates`], least squares and GLS through the axes — solves in the level
//! frame.
//!
//! Two sensors give the tilt:
//! - accelerometers on the turning mount ([`fit_accelerometers`]): one along the sensitive axis,
//!   one horizontal 90° clockwise of it. A static accelerometer reads the specific force, +g up,
//!   so along(θ) = b_a + g (X cos θ + Y sin θ) and cross(θ) = b_c + g (−X sin θ + Y cos θ).
//!   The biases b_a, b_c turn with the mount and the tilt signal does not, so they separate as
//!   the gyro's bias does: a linear fit of (b_a, b_c, X, Y) over the horizontal dwells, exact
//!   for any set of at least two opposite positions (the differences of opposite positions give
//!   X and Y, the sums the biases). A fixed tip of the accelerometer out of the table plane
//!   (like the gyro's own elevation misalignment) is constant in θ and is part of b_a.
//! - an inclinometer on the base (x towards θ = 0, y towards θ = 90°): the tilt directly, per
//!   dwell. It does not turn, so its bias cannot cancel: it is the calibration of the
//!   inclinometer and passes into A as a tilt would (tan φ per radian, §7).

use crate::estimate::paper::PaperRates;
use crate::estimate::{least_squares, Observation};
use crate::geometry::{Axis, Orientation};
use crate::math;
use crate::CoreError;
use nalgebra::{SMatrix, SVector};

/// Standard gravity, m/s² (CGPM 1901): the g by which accelerometer readings are turned into
/// sines of elevation. Local gravity differs by up to 0.3 %, a scale error of the tilt, not a
/// bias (0.3 % of a 0.3° tilt is 0.001°).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// The level error of the table, radians: the +x end (θ = 0) lowered by `x_rad`, the +y end
/// (θ = 90°) lowered by `y_rad` (the simulator's `tilt_x_deg`, `tilt_y_deg`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TableTilt {
    /// Angle by which the θ = 0 end is lower than level, radians.
    pub x_rad: f64,
    /// Angle by which the θ = 90° end is lower than level, radians.
    pub y_rad: f64,
}

impl TableTilt {
    /// A tilt from degrees.
    pub fn from_deg(x_deg: f64, y_deg: f64) -> Self {
        Self {
            x_rad: crate::units::deg_to_rad(x_deg),
            y_rad: crate::units::deg_to_rad(y_deg),
        }
    }

    /// The rotation of the table frame in the level frame.
    pub fn frame(&self) -> LevelFrame {
        let (sa, ca) = (math::sin(self.x_rad), math::cos(self.x_rad));
        let (sb, cb) = (math::sin(self.y_rad), math::cos(self.y_rad));
        let x = [ca, 0.0, -sa];
        let y0 = [0.0, cb, -sb];
        let xy = dot(&x, &y0);
        let y1 = [y0[0] - xy * x[0], y0[1] - xy * x[1], y0[2] - xy * x[2]];
        let ny = math::sqrt(dot(&y1, &y1));
        let y = [y1[0] / ny, y1[1] / ny, y1[2] / ny];
        LevelFrame {
            axes: [x, y, cross(&x, &y)],
        }
    }

    /// The tilt whose table x and y axes have elevations with sines `sx`, `sy` (the level z
    /// components of the table's x and y axes, as accelerometers measure them); `None` when they
    /// are not those of a rotation (|sx| ≥ 1, or the pair out of range).
    pub fn from_axis_sines(sx: f64, sy: f64) -> Option<Self> {
        if !(sx.is_finite() && sy.is_finite() && sx.abs() < 1.0 && sy.abs() < 1.0) {
            return None;
        }
        // x = (cos a, 0, −sin a): sx = −sin a.
        let sin_a = -sx;
        let cos2_a = 1.0 - sin_a * sin_a;
        // y_z = −sin b cos²a / √(1 − sin²a sin²b) (the orthogonalised y of `frame`), inverted.
        let s2 = sy * sy / (cos2_a * cos2_a + sy * sy * sin_a * sin_a);
        if s2 >= 1.0 {
            return None;
        }
        let sin_b = -sy.signum() * math::sqrt(s2);
        Some(Self {
            x_rad: asin(sin_a),
            y_rad: asin(sin_b),
        })
    }
}

/// The table frame's axes in the level frame: `axes[j]` is the table's j-th axis (x, y, z) in
/// level coordinates (x_L at the azimuth of U1, y_L 90° clockwise of it, z_L up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelFrame {
    /// Rows: the table's x, y and z axes in the level frame.
    pub axes: [[f64; 3]; 3],
}

impl LevelFrame {
    /// A level table.
    pub const LEVEL: LevelFrame = LevelFrame {
        axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// A table-frame vector in the level frame.
    pub fn to_level(&self, v: &[f64; 3]) -> [f64; 3] {
        let a = &self.axes;
        [
            v[0] * a[0][0] + v[1] * a[1][0] + v[2] * a[2][0],
            v[0] * a[0][1] + v[1] * a[1][1] + v[2] * a[2][1],
            v[0] * a[0][2] + v[1] * a[1][2] + v[2] * a[2][2],
        ]
    }

    /// A table-frame axis as the axis it is in the level frame.
    pub fn level_axis(&self, axis: &Axis) -> Axis {
        axis_of(&self.to_level(&axis.unit_vector()))
    }
}

/// The axis (θ, ε) of a unit vector, ε by atan2 so that it stays accurate near ±90°.
pub fn axis_of(d: &[f64; 3]) -> Axis {
    let h = math::hypot(d[0], d[1]);
    Axis {
        theta_rad: if h == 0.0 {
            0.0
        } else {
            math::atan2(d[1], d[0])
        },
        elevation_rad: math::atan2(d[2], h),
    }
}

fn asin(x: f64) -> f64 {
    math::atan2(x, math::sqrt((1.0 - x * x).max(0.0)))
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// One horizontal dwell's mean accelerometer readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelDwell {
    /// Nominal table angle θ of the dwell, radians.
    pub theta_rad: f64,
    /// Mean of the accelerometer along the sensitive axis, m/s².
    pub along_mps2: f64,
    /// Mean of the accelerometer horizontal and 90° clockwise of the axis, m/s².
    pub cross_mps2: f64,
}

/// The tilt and the accelerometer biases fitted over a cycle's horizontal dwells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelTiltFit {
    /// The table's tilt.
    pub tilt: TableTilt,
    /// Sines of the elevations of the table's x and y axes (X, Y).
    pub axis_sines: [f64; 2],
    /// Bias of the along accelerometer (with any fixed tip of it), m/s².
    pub bias_along_mps2: f64,
    /// Bias of the cross accelerometer, m/s².
    pub bias_cross_mps2: f64,
    /// Number of dwells used.
    pub dwells: usize,
    /// RMS of the fit's residuals, m/s² (0 for an exactly determined fit).
    pub residual_rms_mps2: f64,
    /// (AᵀA)⁻¹ of (X, Y) for unit reading variance: times σ² (in (m/s²)²) of one dwell's mean
    /// reading it is the covariance of (X, Y).
    pub unit_covariance: [[f64; 2]; 2],
}

/// Fits (b_a, b_c, X, Y) to the accelerometer means of horizontal dwells (see the module
/// documentation), with `gravity_mps2` the g of the readings.
///
/// # Errors
/// [`CoreError::TooFewObservations`] with fewer than two dwells, [`CoreError::NonFinite`] for a
/// NaN reading, [`CoreError::DegenerateGeometry`] when the positions do not separate the tilt
/// from the biases (all dwells at one θ), [`CoreError::InvalidParameter`] when the fitted
/// sines are not those of a tilt (|X| or |Y| ≥ 1: readings not in m/s², or not gravity).
pub fn fit_accelerometers(
    dwells: &[AccelDwell],
    gravity_mps2: f64,
) -> Result<AccelTiltFit, CoreError> {
    if dwells.len() < 2 {
        return Err(CoreError::TooFewObservations {
            got: dwells.len(),
            need: 2,
        });
    }
    let mut normal = SMatrix::<f64, 4, 4>::zeros();
    let mut rhs = SVector::<f64, 4>::zeros();
    let rows = |d: &AccelDwell| {
        let (s, c) = (math::sin(d.theta_rad), math::cos(d.theta_rad));
        (
            SVector::<f64, 4>::new(1.0, 0.0, c, s),
            SVector::<f64, 4>::new(0.0, 1.0, -s, c),
        )
    };
    for (index, d) in dwells.iter().enumerate() {
        if !(d.along_mps2.is_finite() && d.cross_mps2.is_finite() && d.theta_rad.is_finite()) {
            return Err(CoreError::NonFinite { index });
        }
        let (ra, rc) = rows(d);
        normal += ra * ra.transpose() + rc * rc.transpose();
        rhs += ra * (d.along_mps2 / gravity_mps2) + rc * (d.cross_mps2 / gravity_mps2);
    }
    let degenerate = CoreError::DegenerateGeometry {
        reason: "the accelerometer dwells do not separate the tilt from the biases (one table angle only)",
    };
    let chol = normal.cholesky().ok_or(degenerate.clone())?;
    let inverse = chol.inverse();
    if !(inverse[(2, 2)].is_finite() && inverse[(2, 2)] < 1e8 && inverse[(3, 3)] < 1e8) {
        return Err(degenerate);
    }
    let x = chol.solve(&rhs);
    let mut rss = 0.0;
    for d in dwells {
        let (ra, rc) = rows(d);
        let ea = d.along_mps2 / gravity_mps2 - (ra.transpose() * x)[(0, 0)];
        let ec = d.cross_mps2 / gravity_mps2 - (rc.transpose() * x)[(0, 0)];
        rss += ea * ea + ec * ec;
    }
    let tilt = TableTilt::from_axis_sines(x[2], x[3]).ok_or(CoreError::InvalidParameter {
        name: "accelerometer",
        reason: "the readings give an elevation sine of 1 or more: not m/s² of gravity",
    })?;
    let g2 = gravity_mps2 * gravity_mps2;
    Ok(AccelTiltFit {
        tilt,
        axis_sines: [x[2], x[3]],
        bias_along_mps2: x[0] * gravity_mps2,
        bias_cross_mps2: x[1] * gravity_mps2,
        dwells: dwells.len(),
        residual_rms_mps2: gravity_mps2 * math::sqrt(rss / (2 * dwells.len()) as f64),
        unit_covariance: [
            [inverse[(2, 2)] / g2, inverse[(2, 3)] / g2],
            [inverse[(3, 2)] / g2, inverse[(3, 3)] / g2],
        ],
    })
}

/// Most passes of the known-latitude correction: each shrinks the error by |τ| tan φ (0.1 for a
/// 2° tilt at 70°), so that 20 reach rounding for any tilt a table stands at.
const MAX_LATITUDE_PASSES: usize = 20;

/// Relative change of the vertical rate and the bias (°/h, relative to at least 1 °/h) at which
/// the passes stop: a few ulps.
const LATITUDE_CONVERGED: f64 = 1e-15;

/// Where the vertical Earth rate that a tilt mixes into the horizontal dwells comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VerticalRate {
    /// A known latitude φ (radians): the horizontal dwells' vertical rate is |ĝ_h| tan φ, exact
    /// whatever the gyro's k_v/k_h.
    KnownLatitude {
        /// Latitude, radians.
        latitude_rad: f64,
    },
    /// The vertical dwells, scaled by κ = k_h/k_v (1 when not calibrated: with a gyro whose
    /// k_v ≠ k_h a fraction (k_v/k_h − 1) of the tilt's term is left).
    VerticalDwells {
        /// κ = k_h/k_v.
        k_ratio: f64,
    },
}

/// The correction [`level_observations`] applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelCorrection {
    /// The vertical Earth rate k_h Ω sin φ subtracted from the horizontal dwells through their
    /// level elevation, °/h.
    pub vertical_rate_dph: f64,
}

/// Turns the observations of a tilted table (`nominal`, table-frame axes) into those of a level
/// one, written to `out` (as long as `nominal`): with `frames[i]` the table's frame during dwell
/// i, every axis becomes its level-frame axis; a horizontal dwell, whose level axis has a small
/// elevation ε, loses sin ε · ĝ_z from its value, has its Earth-rate part divided by cos ε
/// (about the preliminary solve's horizontal bias) and is then horizontal (ε = 0, its level θ
/// kept), so that its row in any estimator is exactly the level table's. Vertical dwells keep
/// their level axes (their small horizontal part enters the estimators' rows). ĝ_z is the
/// vertical Earth rate as the horizontal scale sees it, from `vertical`.
///
/// # Errors
/// [`CoreError::InvalidParameter`] when the slices differ in length or κ is not positive,
/// [`CoreError::DegenerateGeometry`] for [`VerticalRate::VerticalDwells`] without a vertical
/// dwell (the tilt's term cannot then be told from the Earth rate: give the latitude), and
/// the least-squares errors of the preliminary solve.
pub fn level_observations(
    nominal: &[Observation],
    frames: &[LevelFrame],
    measured_dz: Option<&[f64]>,
    vertical: VerticalRate,
    out: &mut [Observation],
) -> Result<LevelCorrection, CoreError> {
    if nominal.len() != frames.len()
        || nominal.len() != out.len()
        || measured_dz.is_some_and(|m| m.len() != nominal.len())
    {
        return Err(CoreError::InvalidParameter {
            name: "frames",
            reason: "one level frame and one output per observation",
        });
    }
    // The level axes, horizontal dwells with their small elevation: the exact rows of the tilted
    // table when κ is right.
    for ((o, f), dst) in nominal.iter().zip(frames).zip(out.iter_mut()) {
        *dst = Observation {
            axis: f.level_axis(&o.axis),
            ..*o
        };
    }
    let correct = |out: &mut [Observation], vertical_rate_dph: f64, bias_dph: f64| {
        for (i, ((o, f), dst)) in nominal.iter().zip(frames).zip(out.iter_mut()).enumerate() {
            if o.axis.orientation() == Orientation::Horizontal {
                let mut d = f.to_level(&o.axis.unit_vector());
                if let Some(dz) = measured_dz.map(|m| m[i]).filter(|z| z.abs() < 1.0) {
                    let h = math::sqrt(1.0 - dz * dz);
                    d = [h, 0.0, dz];
                }
                dst.axis.elevation_rad = 0.0;
                // The row is b + cos ε ĥ·g_h + sin ε g_z: less sin ε g_z and the bias b̂ of the
                // preliminary solve, divided by cos ε and b̂ added back, it is the level row
                // b + ĥ·g_h up to (b − b̂)(1/cos ε − 1), a second-order product of two small
                // numbers.
                let h = math::hypot(d[0], d[1]);
                dst.value_dph = (o.value_dph - d[2] * vertical_rate_dph - bias_dph) / h + bias_dph;
            }
        }
    };
    let (vertical_rate_dph, bias_dph) = match vertical {
        VerticalRate::KnownLatitude { latitude_rad } => {
            // |ĝ_h| of the corrected dwells, corrected with it again: each pass shrinks the
            // error by about |τ| tan φ (10⁻² for a 0.5° tilt), so a few are exact.
            let tan_phi = math::sin(latitude_rad) / math::cos(latitude_rad);
            let (mut rate, mut bias) = (0.0, 0.0);
            for _ in 0..MAX_LATITUDE_PASSES {
                let previous = (rate, bias);
                correct(out, rate, bias);
                let prelim = least_squares::solve(
                    out,
                    &least_squares::LsqOptions {
                        bias_model: least_squares::BiasModel::ConstHv,
                        k_ratio: 1.0,
                    },
                )?;
                rate = math::hypot(prelim.g_dph[0], prelim.g_dph[1]) * tan_phi;
                bias = prelim.bias_dph;
                // The bias converges too: the correction divides the dwells about it.
                let settled = |now: f64, before: f64| {
                    (now - before).abs() <= LATITUDE_CONVERGED * now.abs().max(1.0)
                };
                if settled(rate, previous.0) && settled(bias, previous.1) {
                    break;
                }
            }
            (rate, bias)
        }
        VerticalRate::VerticalDwells { k_ratio } => {
            if !(k_ratio.is_finite() && k_ratio > 0.0) {
                return Err(CoreError::InvalidParameter {
                    name: "k_ratio",
                    reason: "the scale ratio k_h/k_v must be a positive finite number",
                });
            }
            if !nominal
                .iter()
                .any(|o| o.axis.orientation() == Orientation::Vertical)
            {
                return Err(CoreError::DegenerateGeometry {
                    reason: "a measured tilt needs vertical dwells or a known latitude to remove its first harmonic",
                });
            }
            let prelim = least_squares::solve(
                out,
                &least_squares::LsqOptions {
                    bias_model: least_squares::BiasModel::ConstHv,
                    k_ratio,
                },
            )?;
            (prelim.g_dph[2], prelim.bias_dph)
        }
    };
    correct(out, vertical_rate_dph, bias_dph);
    Ok(LevelCorrection { vertical_rate_dph })
}

/// The readings a level table would have given in the paper's six roles, from observations
/// levelled by [`level_observations`] (`roles[r]` the index of role r's dwell, U1…U6): the
/// closed forms of eqs. 2, 3, 10 and 12 on these are the exact geometry of the tilted table.
/// The horizontal Earth rate ĝ_h solves the 2×2 system of the differences U1 − U3, U2 − U4 along
/// the dwells' level directions; the vertical pair loses its level horizontal part ĝ_h/κ
/// (`k_ratio` κ as in eq. 12, 1 for eq. 3) and is scaled to a vertical axis.
/// `None` without the four horizontal roles or when their directions do not span the plane.
pub fn paper_rates(
    levelled: &[Observation],
    roles: &[Option<usize>; 6],
    k_ratio: f64,
) -> Option<PaperRates> {
    let get = |r: usize| roles[r].and_then(|i| levelled.get(i));
    let (o1, o2, o3, o4) = (get(0)?, get(1)?, get(2)?, get(3)?);
    let (d1, d2, d3, d4) = (
        o1.axis.unit_vector(),
        o2.axis.unit_vector(),
        o3.axis.unit_vector(),
        o4.axis.unit_vector(),
    );
    // (d1 − d3)·g_h = U1 − U3, (d2 − d4)·g_h = U2 − U4.
    let (a11, a12) = (d1[0] - d3[0], d1[1] - d3[1]);
    let (a21, a22) = (d2[0] - d4[0], d2[1] - d4[1]);
    let (r1, r2) = (o1.value_dph - o3.value_dph, o2.value_dph - o4.value_dph);
    let det = a11 * a22 - a12 * a21;
    if det.is_nan() || det.abs() <= 1e-6 {
        return None;
    }
    let gx = (r1 * a22 - r2 * a12) / det;
    let gy = (a11 * r2 - a21 * r1) / det;
    let mean_h = 0.25 * (o1.value_dph + o2.value_dph + o3.value_dph + o4.value_dph);
    let (u5, u6) = match (get(4), get(5)) {
        (Some(o5), Some(o6)) => {
            let (d5, d6) = (o5.axis.unit_vector(), o6.axis.unit_vector());
            let dz = d5[2] - d6[2];
            let horizontal = ((d5[0] - d6[0]) * gx + (d5[1] - d6[1]) * gy) / k_ratio;
            let half_v = (o5.value_dph - o6.value_dph - horizontal) / dz;
            let mean_v = 0.5 * (o5.value_dph + o6.value_dph);
            (Some(mean_v + half_v), Some(mean_v - half_v))
        }
        _ => (None, None),
    };
    // A level table at θ = 0, 90, 180, 270° reads b + g_x, b + g_y, b − g_x, b − g_y.
    Some(PaperRates {
        u1_dph: mean_h + gx,
        u2_dph: mean_h + gy,
        u3_dph: mean_h - gx,
        u4_dph: mean_h - gy,
        u5_dph: u5,
        u6_dph: u6,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::earth::{Site, SiteDeg};
    use crate::units::{deg_to_rad, rad_per_s_to_dph, rad_to_deg};

    /// Rounding of a few dozen floating-point operations on numbers of order 1.
    const EXACT: f64 = 1e-12;

    #[test]
    fn a_known_tilt_gives_a_known_first_harmonic() {
        // Hand computation: the +x end lowered by 0.5°, y level. The table's x axis is then
        // (cos 0.5°, 0, −sin 0.5°) in the level frame, so a horizontal axis at θ has level
        // elevation sine −sin 0.5° cos θ, and the gyro sees Ω sin φ · (−sin 0.5° cos θ) more:
        // a first harmonic of amplitude Ω sin φ sin 0.5° in phase with θ = 180°.
        let f = TableTilt::from_deg(0.5, 0.0).frame();
        let s = deg_to_rad(0.5).sin();
        for theta_deg in [0.0, 90.0, 180.0, 270.0, 33.0] {
            let d = f.to_level(&Axis::horizontal_deg(theta_deg).unit_vector());
            let expected = -s * deg_to_rad(theta_deg).cos();
            assert!((d[2] - expected).abs() < EXACT, "{theta_deg}: {}", d[2]);
        }
        // The y end lowered by 1° alone: the axis at θ = 90° points 1° down.
        let f = TableTilt::from_deg(0.0, 1.0).frame();
        let d = f.to_level(&Axis::horizontal_deg(90.0).unit_vector());
        assert!((d[2] + deg_to_rad(1.0).sin()).abs() < EXACT);
        assert!(
            (rad_to_deg(f.level_axis(&Axis::horizontal_deg(90.0)).elevation_rad) + 1.0).abs()
                < 1e-10
        );
    }

    #[test]
    fn frame_is_a_rotation_and_the_sines_invert_it() {
        for (x, y) in [(0.211, 0.301), (-2.0, 0.7), (5.0, -4.0), (0.0, 0.0)] {
            let t = TableTilt::from_deg(x, y);
            let f = t.frame();
            for i in 0..3 {
                for j in 0..3 {
                    let e = if i == j { 1.0 } else { 0.0 };
                    assert!((dot(&f.axes[i], &f.axes[j]) - e).abs() < EXACT);
                }
            }
            let back = TableTilt::from_axis_sines(f.axes[0][2], f.axes[1][2]).unwrap();
            assert!((back.x_rad - t.x_rad).abs() < EXACT, "{x}");
            assert!((back.y_rad - t.y_rad).abs() < EXACT, "{y}");
        }
    }

    #[test]
    fn accelerometer_biases_cancel_between_opposite_positions() {
        // Four positions, biases 1 mg and −2 mg: the fit returns the tilt and both biases.
        let t = TableTilt::from_deg(0.211, 0.301);
        let f = t.frame();
        let g = STANDARD_GRAVITY_MPS2;
        let (ba, bc) = (0.001 * g, -0.002 * g);
        let dwells: [AccelDwell; 4] = [0.0, 90.0, 180.0, 270.0].map(|th| {
            let a = Axis::horizontal_deg(th);
            let c = Axis::horizontal_deg(th + 90.0);
            AccelDwell {
                theta_rad: a.theta_rad,
                along_mps2: ba + g * f.to_level(&a.unit_vector())[2],
                cross_mps2: bc + g * f.to_level(&c.unit_vector())[2],
            }
        });
        let fit = fit_accelerometers(&dwells, g).unwrap();
        assert!((fit.tilt.x_rad - t.x_rad).abs() < EXACT);
        assert!((fit.tilt.y_rad - t.y_rad).abs() < EXACT);
        assert!((fit.bias_along_mps2 - ba).abs() < 1e-12);
        assert!((fit.bias_cross_mps2 - bc).abs() < 1e-12);
        assert!(fit.residual_rms_mps2 < 1e-12);
        // One position only: the tilt cannot be told from the biases.
        assert!(fit_accelerometers(&[dwells[0], dwells[0]], g).is_err());
        // Hand value: four positions, unit reading variance → var(X) = 1/(4 g²).
        assert!((fit.unit_covariance[0][0] * 4.0 * g * g - 1.0).abs() < 1e-12);
    }

    fn tilted_observations(
        site: &Site,
        tilt: TableTilt,
        scale_h: f64,
        scale_v: f64,
    ) -> [Observation; 6] {
        let f = tilt.frame();
        let earth = site.earth_rate_table_rad_s().map(rad_per_s_to_dph);
        let axes = [
            Axis::horizontal_deg(0.0),
            Axis::horizontal_deg(90.0),
            Axis::horizontal_deg(180.0),
            Axis::horizontal_deg(270.0),
            Axis::up(),
            Axis::down(),
        ];
        let mut k = 0.0;
        axes.map(|axis| {
            k += 600.0;
            let d = f.to_level(&axis.unit_vector());
            let (scale, bias) = if axis.orientation() == Orientation::Vertical {
                (scale_v, -37.0)
            } else {
                (scale_h, -38.0)
            };
            Observation {
                axis,
                time_s: k,
                value_dph: bias + scale * dot(&d, &earth),
                sigma_dph: None,
            }
        })
    }

    #[test]
    fn levelled_closed_forms_recover_the_azimuth_of_a_tilted_table() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.429,
            azimuth_deg: 18.887,
        });
        let tilt = TableTilt::from_deg(0.211, 0.301);
        let roles = [Some(0), Some(1), Some(2), Some(3), Some(4), Some(5)];
        // k_h = k_v: both sources of the vertical rate are exact.
        let obs = tilted_observations(&site, tilt, 1.02, 1.02);
        let frames = [tilt.frame(); 6];
        // Uncorrected, the tilt moves A by tan φ (sin A τx + cos A τy) ≈ 0.40° (method §7).
        let raw =
            crate::estimate::paper::solve(&paper_rates(&obs, &roles, 1.0).unwrap(), None).unwrap();
        assert!(rad_to_deg(raw.azimuth_rad) - 18.887 > 0.3);
        for vertical in [
            VerticalRate::VerticalDwells { k_ratio: 1.0 },
            VerticalRate::KnownLatitude {
                latitude_rad: deg_to_rad(50.429),
            },
        ] {
            let mut out = obs;
            level_observations(&obs, &frames, None, vertical, &mut out).unwrap();
            let rates = paper_rates(&out, &roles, 1.0).unwrap();
            let s = crate::estimate::paper::solve(&rates, None).unwrap();
            assert!(
                (rad_to_deg(s.azimuth_rad) - 18.887).abs() < 1e-9,
                "{vertical:?} {}",
                rad_to_deg(s.azimuth_rad)
            );
            let lsq = least_squares::solve(&out, &least_squares::LsqOptions::default()).unwrap();
            assert!((rad_to_deg(lsq.azimuth_rad) - 18.887).abs() < 1e-9);
            assert!((rad_to_deg(lsq.latitude_rad.unwrap()) - 50.429).abs() < 1e-9);
        }
        // k_v ≠ k_h: the known latitude is exact for the azimuth; the vertical dwells with the
        // right κ too.
        let obs = tilted_observations(&site, tilt, 1.021, 1.280);
        for vertical in [
            VerticalRate::VerticalDwells {
                k_ratio: 1.021 / 1.280,
            },
            VerticalRate::KnownLatitude {
                latitude_rad: deg_to_rad(50.429),
            },
        ] {
            let mut out = obs;
            level_observations(&obs, &frames, None, vertical, &mut out).unwrap();
            let s = crate::estimate::paper::solve(&paper_rates(&out, &roles, 1.0).unwrap(), None)
                .unwrap();
            assert!(
                (rad_to_deg(s.azimuth_rad) - 18.887).abs() < 1e-9,
                "{vertical:?}"
            );
        }
        // Horizontal dwells only and no latitude: refused.
        let mut out = [obs[0]; 4];
        let err = level_observations(
            &obs[..4],
            &frames[..4],
            None,
            VerticalRate::VerticalDwells { k_ratio: 1.0 },
            &mut out,
        );
        assert!(err.is_err());
    }

    #[test]
    fn a_level_frame_changes_nothing() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: -33.0,
            azimuth_deg: 250.0,
        });
        let obs = tilted_observations(&site, TableTilt::default(), 1.0, 1.0);
        let mut out = obs;
        level_observations(
            &obs,
            &[LevelFrame::LEVEL; 6],
            None,
            VerticalRate::VerticalDwells { k_ratio: 1.0 },
            &mut out,
        )
        .unwrap();
        for (a, b) in obs.iter().zip(&out) {
            assert_eq!(a.value_dph, b.value_dph);
            assert_eq!(a.axis.unit_vector(), b.axis.unit_vector());
        }
    }
}
