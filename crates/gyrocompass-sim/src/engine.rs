//! The simulation engine: walks the campaign's timeline (power-ons, runs, cycles, moves,
//! settling, dwells) and produces one output row per output interval.
//!
//! # Time
//! All rows of a campaign sit on one grid: row n covers [n/f, (n+1)/f) of campaign time (f the
//! output rate) and is stamped at its middle. Every duration (dwell, move, settling, gaps) is
//! rounded to whole rows, so that a dwell of 120 s at 1 Hz is exactly 120 labelled rows.
//! Gaps (warm-up, between runs, between power-ons) are not logged; the random processes are
//! propagated exactly across them.
//!
//! # Signal
//! A row is the average over its interval of
//! `k(orientation, T)·ω·(1 + nonlinearity) + bias(t) + g-terms + white noise + ripple + ringing`,
//! then quantized. ω is the true rate about the misaligned sensitive axis: the Earth rate
//! projected on it (through the table's level error) plus, during a move, the table's own
//! rotation. Moves are integrated at `internal_rate_hz`; the white noise, the ripple and the
//! ringing are averaged in closed form; the slow bias and the temperature (correlation times of
//! seconds and longer) are stepped every second and interpolated.

use gyrocompass_core::earth::{site_projection_dph, Site, SiteDeg};
use gyrocompass_core::geometry::{Axis, AxisDeg};
use gyrocompass_core::math::wrap_360_deg;
use gyrocompass_core::units::{deg_to_rad, rad_per_s_to_dph, rad_to_deg};
use gyrocompass_pipeline::cyclogram::Rotation;
use gyrocompass_pipeline::Cyclogram;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::model::{Model, RippleShape};
use crate::noise::{self, normal, stream, Source, Ziggurat};
use crate::signal::{exact_floor, exact_round, exact_sqrt, Quantizer, Ripple, Slow};
use crate::timeline::{self, rows, trapezoid, Move};
use crate::truth::{DwellTruth, PowerOnTruth, RotationTruth, Truth};
use crate::SimError;

pub use crate::signal::{quantize, SLOW_STEP_S};
pub use crate::timeline::{
    campaign_size, check_size, cycle_rows, MAX_MOVE_SUBSTEPS, MAX_ROWS, MAX_SPAN_S,
};

/// One output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<'a> {
    /// Campaign time of the middle of the row's interval, s.
    pub time_s: f64,
    /// Output rate after quantization, °/h.
    pub rate_dph: f64,
    /// Output as integer counts when the model asks for counts.
    pub counts: Option<i64>,
    /// Dwell label, `None` while the table moves, re-homes or settles.
    pub label: Option<&'a str>,
    /// Indexer reading of θ, degrees in [0, 360).
    pub table_azimuth_deg: f64,
    /// Indexer reading of the elevation, degrees.
    pub table_elevation_deg: f64,
    /// Sensor temperature, °C.
    pub temperature_c: f64,
    /// Power-on number, from 1.
    pub power_on: u32,
    /// The tilt sensor's reading, when the model has one.
    pub tilt: Option<gyrocompass_pipeline::source::TiltReading>,
}

/// Where the rows go.
pub trait Sink {
    /// A power-on begins (numbered from 1).
    fn begin_power_on(&mut self, power_on: u32) -> Result<(), SimError>;
    /// One row.
    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError>;
    /// The current power-on ends.
    fn end_power_on(&mut self) -> Result<(), SimError>;
    /// Whether the sink reads the rates of the rows of an indexing move (unlabelled rows
    /// while the table turns). A sink that does not — Monte Carlo's, which reduces the dwells
    /// only — returns `false`, and the simulator leaves out the moves' integration: those rows'
    /// `rate_dph` then holds the bias, noise, ripple and ringing without the Earth's and the
    /// table's rates. Every random number is drawn as always, so every other row is the same.
    fn reads_move_rates(&self) -> bool {
        true
    }
}

/// Extent of the ringing after a move, in decay times (e^−8 ≈ 3·10⁻⁴ of the amplitude).
const RING_WINDOW_DECAYS: f64 = 8.0;

/// Runs the whole campaign of `model` through `cyclogram` with `seed`, sending rows to `sink`,
/// and returns the truth.
///
/// # Errors
/// [`SimError::ModelInvalid`] for an invalid model, [`SimError::TooLarge`] for a simulation
/// beyond the size limits ([`check_size`]); whatever the sink returns.
pub fn simulate<S: Sink>(
    model: &Model,
    cyclogram: &Cyclogram,
    seed: u64,
    sink: &mut S,
) -> Result<Truth, SimError> {
    model.validate("model")?;
    check_size(model, cyclogram)?;
    let rate_hz = model.output.rate_hz;
    let site = Site::from_deg(SiteDeg {
        latitude_deg: model.site.latitude_deg,
        azimuth_deg: model.site.azimuth_deg,
    });
    let earth_dph = site.earth_rate_table_rad_s().map(rad_per_s_to_dph);
    let mut table_rng = stream(seed, noise::CAMPAIGN_STREAM, Source::Table);
    let sigma_sys = model.table.index_systematic_sigma_deg;
    let systematic: Vec<(f64, f64)> = cyclogram
        .labels()
        .iter()
        .map(|_| {
            let dt = sigma_sys * normal(&mut table_rng);
            let de = sigma_sys * normal(&mut table_rng);
            (dt, de)
        })
        .collect();
    let mut truth = Truth::new(model, seed, cyclogram);
    let mut n_next: u64 = 0;
    for p in 0..model.campaign.power_ons {
        let start = n_next;
        let mut po = PowerOn::new(
            model,
            cyclogram,
            seed,
            p,
            start,
            earth_dph,
            &site,
            &systematic,
        );
        sink.begin_power_on(p + 1)?;
        let end = po.run(sink, &mut truth)?;
        sink.end_power_on()?;
        truth.power_ons.push(po.truth(end));
        n_next = end + rows(model.campaign.power_on_gap_s, rate_hz);
    }
    Ok(truth)
}

/// A table pose in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pose {
    theta_deg: f64,
    elevation_deg: f64,
}

/// Unit vectors of the sensitive axis and its two cross axes in the table frame.
#[derive(Debug, Clone, Copy)]
struct AxisFrame {
    s: [f64; 3],
    p: [f64; 3],
    q: [f64; 3],
}

impl AxisFrame {
    fn at(pose: Pose) -> Self {
        let axis = Axis::from_deg(AxisDeg {
            theta_deg: pose.theta_deg,
            elevation_deg: pose.elevation_deg,
        });
        let s = axis.unit_vector();
        let (st, ct) = (libm::sin(axis.theta_rad), libm::cos(axis.theta_rad));
        let (se, ce) = (s[2], exact_sqrt((1.0 - s[2] * s[2]).max(0.0)));
        Self {
            s,
            p: [-st, ct, 0.0],
            q: [-se * ct, -se * st, ce],
        }
    }
}

/// Three-point Gauss–Legendre rule on [0, 1]: (node, weight), the weights adding up to 2.
const GAUSS_LEGENDRE_3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 9.0),
    (0.5, 8.0 / 9.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 9.0),
];

/// sin δ and cos δ for |δ| ≤ 0.05 rad by their series (exact to the last bit there: the first
/// term left out is below 10⁻¹⁹).
#[inline]
fn small_sin_cos(d: f64) -> (f64, f64) {
    let d2 = d * d;
    let sin = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))));
    let cos = 1.0
        - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (1.0 - d2 / 90.0))));
    (sin, cos)
}

/// (cos nψ, sin nψ) from (cos ψ, sin ψ) by powers of e^(iψ).
#[inline]
fn harmonic(c: f64, s: f64, n: u32) -> (f64, f64) {
    let (mut rc, mut rs) = (1.0, 0.0);
    let (mut bc, mut bs) = (c, s);
    let mut k = n;
    while k > 0 {
        if k & 1 == 1 {
            (rc, rs) = (rc * bc - rs * bs, rc * bs + rs * bc);
        }
        (bc, bs) = (bc * bc - bs * bs, 2.0 * bc * bs);
        k >>= 1;
    }
    (rc, rs)
}

/// One component of the rate ripple, ready to evaluate.
#[derive(Debug, Clone, Copy)]
struct RippleTerm {
    fraction: f64,
    /// The fraction times the average of its sine over a row (one-node rows).
    fraction_row: f64,
    over_n: f64,
    per_rev: u32,
    cos_phase: f64,
    sin_phase: f64,
}

/// A carousel's rotation, ready to evaluate: the commanded angle ψ = start + rate·u, the rate
/// ripple, and the real sensing axis as constant, cos θ and sin θ parts in the level frame
/// (the table's tilt at mid-rotation, the sensor's misalignment and the re-homing error folded
/// in), so that a node costs one sin/cos.
struct Carousel {
    start_deg: f64,
    rate_dps: f64,
    start_rad: f64,
    rate_rad: f64,
    /// The nominal table rate, °/h.
    rate_dph: f64,
    ripple: Vec<RippleTerm>,
    /// The axis in the level frame: constant, cos θ, sin θ parts.
    axis: [[f64; 3]; 3],
    /// Earth rate on the axis: constant, cos θ, sin θ parts, °/h.
    earth: [f64; 3],
    /// The fraction of the table's own rate the axis sees.
    coupling: f64,
    tilt_deg: [f64; 2],
    /// Whether a row is one node at its middle ([`Carousel::row_value`]), and the average of a
    /// first harmonic over a row relative to its middle value, sinc(Δ/2).
    one_node: bool,
    row_sinc: f64,
}

/// Largest change of phase over a row (the angle, or `per_rev` times it) for which a rotation
/// row is evaluated at one node ([`Carousel::row_value`]), rad: the left-out terms are then
/// below 10⁻¹⁴ of the signal.
const ONE_NODE_PHASE_RAD: f64 = 2.0e-3;

/// sin x / x.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)
    } else {
        libm::sin(x) / x
    }
}

impl Carousel {
    fn new(
        po: &PowerOn<'_>,
        rotation: &Rotation,
        table: &crate::model::TableModel,
        t_mid_s: f64,
        rehome_deg: f64,
    ) -> Self {
        let r = po.level_frame(t_mid_s);
        let row_rad = deg_to_rad(rotation.rate_dps) / po.rate_hz;
        let max_per_rev = table
            .rate_ripple
            .iter()
            .map(|c| c.per_rev)
            .max()
            .unwrap_or(1);
        let one_node = row_rad.abs() * f64::from(max_per_rev) <= ONE_NODE_PHASE_RAD;
        let (mp, mq) = (po.misalign_p_rad, po.misalign_q_rad);
        let norm = if mp != 0.0 || mq != 0.0 {
            exact_sqrt(1.0 + mp * mp + mq * mq)
        } else {
            1.0
        };
        // At elevation 0 the axis is s + m_p p + m_q q with s = (cos θ, sin θ, 0),
        // p = (−sin θ, cos θ, 0), q = (0, 0, 1) in the table frame; r[j] is the table's axis j
        // in the level frame. θ = θ_encoder + ρ: fold ρ into the cos and sin parts.
        let (sr, cr) = libm::sincos(deg_to_rad(rehome_deg));
        let mut axis = [[0.0; 3]; 3];
        for i in 0..3 {
            let c = (r[0][i] + mp * r[1][i]) / norm;
            let s = (r[1][i] - mp * r[0][i]) / norm;
            axis[0][i] = mq * r[2][i] / norm;
            axis[1][i] = c * cr + s * sr;
            axis[2][i] = s * cr - c * sr;
        }
        let earth = axis.map(|v| dot(&v, &po.earth_dph));
        let days = t_mid_s / 86_400.0;
        Self {
            start_deg: rotation.start_deg,
            rate_dps: rotation.rate_dps,
            start_rad: deg_to_rad(rotation.start_deg),
            rate_rad: deg_to_rad(rotation.rate_dps),
            rate_dph: rotation.rate_dps * 3600.0,
            ripple: table
                .rate_ripple
                .iter()
                .map(|c| {
                    let (sp, cp) = libm::sincos(deg_to_rad(c.phase_deg));
                    RippleTerm {
                        fraction: c.fraction,
                        fraction_row: c.fraction * sinc(0.5 * row_rad * f64::from(c.per_rev)),
                        over_n: c.fraction / f64::from(c.per_rev),
                        per_rev: c.per_rev,
                        cos_phase: cp,
                        sin_phase: sp,
                    }
                })
                .collect(),
            axis,
            earth,
            coupling: mq / norm,
            tilt_deg: [
                table.tilt_x_deg + table.tilt_creep_x_deg_per_day * days,
                table.tilt_y_deg + table.tilt_creep_y_deg_per_day * days,
            ],
            one_node,
            row_sinc: sinc(0.5 * row_rad),
        }
    }

    /// The ripple at commanded angle ψ (cos ψ, sin ψ): (the real angle's offset δ in rad, the
    /// real rate over the nominal).
    #[inline]
    fn ripple(&self, c: f64, s: f64) -> (f64, f64, f64) {
        let (mut delta, mut factor, mut factor_row) = (0.0, 1.0, 1.0);
        for r in &self.ripple {
            let (cn, sn) = harmonic(c, s, r.per_rev);
            let cos_arg = cn * r.cos_phase - sn * r.sin_phase;
            let sin_arg = sn * r.cos_phase + cn * r.sin_phase;
            delta -= r.over_n * cos_arg;
            factor += r.fraction * sin_arg;
            factor_row += r.fraction_row * sin_arg;
        }
        (delta, factor, factor_row)
    }

    /// cos and sin of the real angle ψ + δ from those of ψ.
    #[inline]
    fn turned(c: f64, s: f64, delta: f64) -> (f64, f64) {
        if delta == 0.0 {
            return (c, s);
        }
        let (sd, cd) = small_sin_cos(delta);
        (c * cd - s * sd, s * cd + c * sd)
    }

    /// The real angle `u` s after the rotation began.
    #[inline]
    fn node(&self, u: f64) -> Node {
        let (s1, c1) = libm::sincos(self.start_rad + self.rate_rad * u);
        let (delta, factor, factor_row) = self.ripple(c1, s1);
        let (c, s) = Self::turned(c1, s1, delta);
        Node {
            cos: c,
            sin: s,
            delta,
            factor,
            factor_row,
        }
    }

    /// The vertical component of the axis in the level frame at `node`.
    #[inline]
    fn dz(&self, node: &Node) -> f64 {
        self.axis[0][2] + self.axis[1][2] * node.cos + self.axis[2][2] * node.sin
    }

    /// The output without the bias and fast terms at `node`, °/h.
    #[inline]
    fn value(&self, po: &PowerOn<'_>, node: &Node, dt_c: f64, gravity: bool) -> f64 {
        self.output(po, node.cos, node.sin, node.factor, dt_c, gravity)
    }

    /// The row average of the output without the bias and fast terms from its middle `node`,
    /// for a row short enough to turn by at most [`ONE_NODE_PHASE_RAD`]: the first harmonic
    /// averages exactly to sinc(Δ/2) of its middle value (and each ripple harmonic to its own
    /// sinc), and what is left — the scale factor's and the nonlinearity's dependence on the
    /// angle, the ripple's angle offset — is second order in Δ times quantities of 10⁻⁴ or
    /// less: below 10⁻¹⁴ of the signal.
    #[inline]
    fn row_value(&self, po: &PowerOn<'_>, node: &Node, dt_c: f64, gravity: bool) -> f64 {
        let (c, s) = (self.row_sinc * node.cos, self.row_sinc * node.sin);
        self.output(po, c, s, node.factor_row, dt_c, gravity)
    }

    /// The output without the bias and fast terms for cos θ = `c`, sin θ = `s` and the real
    /// rate `factor` times the nominal, °/h.
    #[inline]
    fn output(
        &self,
        po: &PowerOn<'_>,
        c: f64,
        s: f64,
        factor: f64,
        dt_c: f64,
        gravity: bool,
    ) -> f64 {
        let [e0, ec, es] = self.earth;
        let omega = e0 + ec * c + es * s - self.rate_dph * factor * self.coupling;
        let dz = self.axis[0][2] + self.axis[1][2] * c + self.axis[2][2] * s;
        let k = po.scale(dz, dt_c);
        let out = po.scaled(k, omega);
        if gravity {
            out + po.gravity_dph(dz)
        } else {
            out
        }
    }

    /// The commanded angle `u` s after the rotation began, degrees (not wrapped).
    #[inline]
    fn psi_deg(&self, u: f64) -> f64 {
        self.start_deg + self.rate_dps * u
    }

    /// The geometric part of the rotation's truth.
    fn truth(&self, po: &PowerOn<'_>) -> RotationTruth {
        let [_, ec, es] = self.earth;
        RotationTruth {
            azimuth_deg: wrap_360_deg(po.model.site.azimuth_deg),
            latitude_deg: po.model.site.latitude_deg,
            rehome_deg: 0.0,
            effective_azimuth_deg: wrap_360_deg(rad_to_deg(libm::atan2(-es, ec))),
            earth_rate_dph: self.earth,
            axis_level: self.axis,
            table_rate_coupling: self.coupling,
            tilt_deg: self.tilt_deg,
            ..RotationTruth::default()
        }
    }
}

/// The rotation's state at one instant: cos and sin of the real angle, its offset δ from the
/// commanded angle (rad), and the real rate over the nominal.
#[derive(Debug, Clone, Copy)]
struct Node {
    cos: f64,
    sin: f64,
    delta: f64,
    factor: f64,
    /// The real rate over the nominal averaged over a row (one-node rows).
    factor_row: f64,
}

/// The table's encoder: a carousel's logged θ is a whole number of counts, wrapped into
/// [0, 360), as the log writes it (6 decimals).
#[derive(Debug, Clone, Copy)]
struct Encoder {
    counts: u64,
    quantum_deg: f64,
    inv_quantum: f64,
}

impl Encoder {
    fn new(counts: u64) -> Self {
        let quantum_deg = if counts > 0 {
            360.0 / counts as f64
        } else {
            0.0
        };
        Self {
            counts,
            quantum_deg,
            inv_quantum: if counts > 0 {
                counts as f64 / 360.0
            } else {
                0.0
            },
        }
    }

    /// The reading of the real angle `theta_deg`, degrees in [0, 360).
    #[inline]
    fn read(&self, theta_deg: f64) -> f64 {
        // A floor instead of `%` (a libm fmod call per row); the guards keep [0, 360).
        let mut wrapped = theta_deg - 360.0 * exact_floor(theta_deg * (1.0 / 360.0));
        if wrapped < 0.0 {
            wrapped += 360.0;
        }
        if wrapped >= 360.0 {
            wrapped -= 360.0;
        }
        let value = if self.counts > 0 {
            // wrapped < 360: the count is at most `counts`, which is 0 again (no division).
            let count = exact_round(wrapped * self.inv_quantum);
            if count >= self.counts as f64 {
                0.0
            } else {
                count * self.quantum_deg
            }
        } else {
            wrapped
        };
        let written = exact_round(value * CAROUSEL_ANGLE_SCALE) / CAROUSEL_ANGLE_SCALE;
        if written >= 360.0 {
            0.0
        } else {
            written
        }
    }
}

/// Decimals of a carousel log's table angles (10⁻⁶°, 0.0036″: finer than a 2²⁰ encoder's count).
pub const CAROUSEL_ANGLE_DECIMALS: usize = 6;

/// 10^[`CAROUSEL_ANGLE_DECIMALS`].
const CAROUSEL_ANGLE_SCALE: f64 = 1.0e6;

/// How a move takes the table from its pose to the next, at normalised time τ ∈ [0, 1].
trait Profile {
    /// The real pose and the table's rates (°/h, θ clockwise and elevation) at τ.
    fn actual(&self, tau: f64) -> (Pose, f64, f64);
    /// The indexer's reading at τ (θ not wrapped).
    fn reading(&self, tau: f64) -> Pose;
}

/// An indexing move: from rest to rest along the trapezoidal rate profile.
struct Trapezoid {
    from_nominal: Pose,
    from_actual: Pose,
    d_theta: f64,
    d_elev: f64,
    d_theta_actual: f64,
    d_elev_actual: f64,
    accel_fraction: f64,
    total_s: f64,
}

impl Profile for Trapezoid {
    #[inline]
    fn actual(&self, tau: f64) -> (Pose, f64, f64) {
        let (pos, vel) = trapezoid(tau, self.accel_fraction);
        let to_dph = rad_per_s_to_dph(1.0);
        let pose = Pose {
            theta_deg: self.from_actual.theta_deg + self.d_theta_actual * pos,
            elevation_deg: self.from_actual.elevation_deg + self.d_elev_actual * pos,
        };
        let theta_rate = deg_to_rad(self.d_theta_actual) * vel / self.total_s * to_dph;
        let elev_rate = deg_to_rad(self.d_elev_actual) * vel / self.total_s * to_dph;
        (pose, theta_rate, elev_rate)
    }

    fn reading(&self, tau: f64) -> Pose {
        let (pos, _) = trapezoid(tau, self.accel_fraction);
        Pose {
            theta_deg: self.from_nominal.theta_deg + self.d_theta * pos,
            elevation_deg: self.from_nominal.elevation_deg + self.d_elev * pos,
        }
    }
}

/// A carousel's spin-up or stop: θ along the cubic Hermite curve from rest or the rotation's
/// rate to the rotation's rate or rest, the elevation along the trapezoid.
struct Spin {
    /// Trapezoidal elevation and the endpoints (its θ part is not used).
    ends: Trapezoid,
    /// θ rate at τ = 0 and τ = 1, degrees per unit τ (rate times the move's duration).
    m0: f64,
    m1: f64,
}

impl Spin {
    #[inline]
    fn theta(&self, d: f64, tau: f64) -> (f64, f64) {
        timeline::hermite(tau, d, self.m0, self.m1)
    }
}

impl Profile for Spin {
    #[inline]
    fn actual(&self, tau: f64) -> (Pose, f64, f64) {
        let e = &self.ends;
        let (pos, vel) = trapezoid(tau, e.accel_fraction);
        let (th, th_vel) = self.theta(e.d_theta_actual, tau);
        let to_dph = rad_per_s_to_dph(1.0);
        let pose = Pose {
            theta_deg: e.from_actual.theta_deg + th,
            elevation_deg: e.from_actual.elevation_deg + e.d_elev_actual * pos,
        };
        let theta_rate = deg_to_rad(th_vel) / e.total_s * to_dph;
        let elev_rate = deg_to_rad(e.d_elev_actual) * vel / e.total_s * to_dph;
        (pose, theta_rate, elev_rate)
    }

    fn reading(&self, tau: f64) -> Pose {
        let e = &self.ends;
        let (pos, _) = trapezoid(tau, e.accel_fraction);
        Pose {
            theta_deg: e.from_nominal.theta_deg + self.theta(e.d_theta, tau).0,
            elevation_deg: e.from_nominal.elevation_deg + e.d_elev * pos,
        }
    }
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Everything about one power-on.
struct PowerOn<'a> {
    model: &'a Model,
    cyclogram: &'a Cyclogram,
    site: &'a Site,
    systematic: &'a [(f64, f64)],
    earth_dph: [f64; 3],
    rate_hz: f64,
    index: u32,
    start_s: f64,
    bias_dph: f64,
    scale_mult: f64,
    temperature_offset_c: f64,
    arw_sigma_dph: f64,
    misalign_p_rad: f64,
    misalign_q_rad: f64,
    substeps: u32,
    quantizer: Quantizer,
    ripple: Option<Ripple>,
    slow: Slow,
    arw_rng: ChaCha8Rng,
    table_rng: ChaCha8Rng,
    ring_rng: ChaCha8Rng,
    zig: &'static Ziggurat,
    /// Nominal and actual pose of the table now.
    nominal: Pose,
    actual: Pose,
    /// The ringing of the last move: (start time, amplitude, phase).
    ring: Option<(f64, f64, f64)>,
    /// The ringing's e^(λu)·e^(iφ) at the end of the last row averaged (the bits of u, the
    /// real and imaginary parts): the next row starts where it ended.
    ring_end: Option<(u64, f64, f64)>,
    /// The ripple's antiderivative at the end of the last row (the bits of the time, the value).
    ripple_end: Option<(u64, f64)>,
    /// The output row counter.
    n: u64,
    /// The tilt sensor, when the model has one.
    tilt_sensor: Option<crate::tilt_sensor::TiltSensor>,
    /// A carousel's encoder, which every row's θ is read from (`None`: an indexing table's
    /// readings, as they always were).
    encoder: Option<Encoder>,
}

/// The part of one row's value that is fixed over a static stretch.
#[derive(Debug, Clone, Copy)]
struct Static {
    omega_dph: f64,
    dz: f64,
    g_dph: f64,
}

impl<'a> PowerOn<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &'a Model,
        cyclogram: &'a Cyclogram,
        seed: u64,
        index: u32,
        start_row: u64,
        earth_dph: [f64; 3],
        site: &'a Site,
        systematic: &'a [(f64, f64)],
    ) -> Self {
        let s = &model.sensor;
        let rate_hz = model.output.rate_hz;
        let mut turn_on = stream(seed, index, Source::TurnOn);
        let bias_dph = s.bias_dph + s.bias_turn_on_sigma_dph * normal(&mut turn_on);
        let scale_mult = 1.0 + s.scale_turn_on_sigma * normal(&mut turn_on);
        let temperature_offset_c = model.temperature.turn_on_sigma_c * normal(&mut turn_on);
        let mut ripple_rng = stream(seed, index, Source::Ripple);
        let ripple_phase_rad = match s.ripple_shape {
            RippleShape::Square => 0.0,
            RippleShape::Sine => core::f64::consts::TAU * ripple_rng.random::<f64>(),
        };
        let start_s = start_row as f64 / rate_hz;
        let slow = Slow::new(model, seed, index, start_s, temperature_offset_c);
        // A carousel's table starts at its rotation's start; an indexing table at the first step.
        let home = match (cyclogram.rotation(), cyclogram.steps().first()) {
            (Some(r), _) => Pose {
                theta_deg: wrap_360_deg(r.start_deg),
                elevation_deg: 0.0,
            },
            (None, Some(step)) => {
                let first = &cyclogram.positions()[step.position];
                Pose {
                    theta_deg: first.theta_deg,
                    elevation_deg: first.elevation_deg,
                }
            }
            (None, None) => Pose {
                theta_deg: 0.0,
                elevation_deg: 0.0,
            },
        };
        Self {
            model,
            cyclogram,
            site,
            systematic,
            earth_dph,
            rate_hz,
            index,
            start_s,
            bias_dph,
            scale_mult,
            temperature_offset_c,
            arw_sigma_dph: 60.0 * s.arw_deg_per_rt_h * exact_sqrt(rate_hz),
            misalign_p_rad: deg_to_rad(s.misalignment_azimuth_deg),
            misalign_q_rad: deg_to_rad(s.misalignment_elevation_deg),
            substeps: ((model.output.internal_rate_hz / rate_hz).round() as u32).max(1),
            quantizer: Quantizer::new(model.output.quantization_dph),
            ripple: (s.ripple_amplitude_dph != 0.0).then_some(Ripple {
                amplitude_dph: s.ripple_amplitude_dph,
                period_s: s.ripple_period_s,
                inv_period: 1.0 / s.ripple_period_s,
                shape: s.ripple_shape,
                phase_rad: ripple_phase_rad,
            }),
            slow,
            arw_rng: stream(seed, index, Source::AngleRandomWalk),
            table_rng: stream(seed, index, Source::Table),
            ring_rng: stream(seed, index, Source::Ringing),
            zig: Ziggurat::tables(),
            nominal: home,
            actual: home,
            ring: None,
            ring_end: None,
            ripple_end: None,
            n: start_row,
            tilt_sensor: model
                .tilt_sensor
                .as_ref()
                .map(|t| crate::tilt_sensor::TiltSensor::new(t, seed, index, rate_hz)),
            encoder: cyclogram
                .is_carousel()
                .then(|| Encoder::new(model.table.encoder_counts_per_rev)),
        }
    }

    fn truth(&self, end_row: u64) -> PowerOnTruth {
        let s = &self.model.sensor;
        PowerOnTruth {
            index: self.index + 1,
            run: (self.index + 1).to_string(),
            start_s: self.start_s,
            end_s: end_row as f64 / self.rate_hz,
            bias_dph: self.bias_dph,
            bias_h_dph: self.bias_dph + s.g_across_dph_per_g,
            bias_v_dph: self.bias_dph,
            scale_h: s.scale_h * self.scale_mult,
            scale_v: s.scale_v * self.scale_mult,
            k_ratio: s.scale_h / s.scale_v,
            temperature_offset_c: self.temperature_offset_c,
            files: Vec::new(),
        }
    }

    /// Runs all cycles of the power-on; returns the row after its last.
    fn run<S: Sink>(&mut self, sink: &mut S, truth: &mut Truth) -> Result<u64, SimError> {
        let c = &self.model.campaign;
        self.n += rows(c.warmup_s, self.rate_hz);
        let per_run = c.cycles_per_run;
        for cycle in 0..c.cycles_per_power_on {
            if cycle > 0 && cycle % per_run == 0 {
                self.n += rows(c.run_gap_s, self.rate_hz);
            }
            match self.cyclogram.rotation() {
                Some(rotation) => {
                    self.carousel_cycle(sink, truth, rotation, cycle, cycle / per_run)?;
                }
                None => self.cycle(sink, truth, cycle, cycle / per_run)?,
            }
        }
        Ok(self.n)
    }

    fn cycle<S: Sink>(
        &mut self,
        sink: &mut S,
        truth: &mut Truth,
        cycle: u32,
        run: u32,
    ) -> Result<(), SimError> {
        let rehome_deg = self.model.table.rehome_sigma_deg * normal(&mut self.table_rng);
        self.static_steps(sink, truth, cycle, run, rehome_deg, true)
    }

    /// The static steps of a cycle (move, settle, dwell); the first move re-homes the table when
    /// `rehome_first` (an indexing cycle), not after a carousel's rotation.
    fn static_steps<S: Sink>(
        &mut self,
        sink: &mut S,
        truth: &mut Truth,
        cycle: u32,
        run: u32,
        rehome_deg: f64,
        rehome_first: bool,
    ) -> Result<(), SimError> {
        let t = &self.model.table;
        let cyclogram = self.cyclogram;
        for (step_index, step) in cyclogram.steps().iter().enumerate() {
            let spec = &cyclogram.positions()[step.position];
            let nominal = Pose {
                theta_deg: spec.theta_deg,
                elevation_deg: spec.elevation_deg,
            };
            let (sys_t, sys_e) = self.systematic[step.position];
            let actual = Pose {
                theta_deg: nominal.theta_deg
                    + sys_t
                    + rehome_deg
                    + t.index_random_sigma_deg * normal(&mut self.table_rng),
                elevation_deg: nominal.elevation_deg
                    + sys_e
                    + t.index_random_sigma_deg * normal(&mut self.table_rng),
            };
            let rehome = rehome_first && step_index == 0;
            self.move_to(sink, nominal, actual, rehome)?;
            self.stationary(sink, None, rows(t.settle_s, self.rate_hz), None)?;
            let n_dwell = timeline::dwell_rows(step.dwell_s, self.rate_hz);
            let mut acc = DwellTruth {
                power_on: self.index + 1,
                cycle: cycle + 1,
                run: run + 1,
                step: step_index as u32 + 1,
                label: step.label.clone(),
                repeat: step.repeat,
                theta_deg: nominal.theta_deg,
                elevation_deg: nominal.elevation_deg,
                actual_theta_deg: actual.theta_deg,
                actual_elevation_deg: actual.elevation_deg,
                start_s: timeline::row_time_s(self.n, self.rate_hz),
                end_s: ((self.n + n_dwell) as f64 - 0.5) / self.rate_hz,
                n: n_dwell,
                nominal_rate_dph: site_projection_dph(
                    self.site,
                    &Axis::from_deg(AxisDeg {
                        theta_deg: nominal.theta_deg,
                        elevation_deg: nominal.elevation_deg,
                    }),
                ),
                ..DwellTruth::default()
            };
            self.stationary(sink, Some(&step.label), n_dwell, Some(&mut acc))?;
            truth.dwells.push(acc);
        }
        Ok(())
    }

    /// One carousel cycle: the spin-up (back to the rotation's start, up to its rate), the
    /// rotation's rows labelled with its label, the stop, then the static steps.
    fn carousel_cycle<S: Sink>(
        &mut self,
        sink: &mut S,
        truth: &mut Truth,
        rotation: &'a Rotation,
        cycle: u32,
        run: u32,
    ) -> Result<(), SimError> {
        let t = &self.model.table;
        let rehome_deg = t.rehome_sigma_deg * normal(&mut self.table_rng);
        let range = self.cyclogram.move_s();
        let start = Pose {
            theta_deg: rotation.start_deg,
            elevation_deg: 0.0,
        };
        let start_actual = Pose {
            theta_deg: rotation.start_deg + rehome_deg,
            elevation_deg: 0.0,
        };
        let count = timeline::move_rows(timeline::spin_up_move_s(range, t.rehome_s), self.rate_hz);
        let total_s = count as f64 * (1.0 / self.rate_hz);
        let mv = Move::between(
            (self.nominal.theta_deg, self.nominal.elevation_deg),
            (start.theta_deg, start.elevation_deg),
        );
        let (from_nominal, from_actual) = (self.nominal, self.actual);
        let spin_up = Spin {
            ends: Trapezoid {
                from_nominal,
                from_actual,
                d_theta: mv.d_theta_deg,
                d_elev: mv.d_elevation_deg,
                d_theta_actual: mv.d_theta_deg + rehome_deg
                    - (from_actual.theta_deg - from_nominal.theta_deg),
                d_elev_actual: -from_actual.elevation_deg,
                accel_fraction: t.accel_fraction,
                total_s,
            },
            m0: 0.0,
            m1: rotation.rate_dps * total_s,
        };
        self.drive(sink, &spin_up, count)?;
        self.nominal = start;
        self.actual = start_actual;
        let turned = self.rotate(sink, rotation, rehome_deg, cycle, run)?;
        truth.rotations.push(turned);
        // The stop: a constant deceleration from the rate to rest.
        let count = timeline::move_rows(timeline::stop_move_s(range), self.rate_hz);
        let total_s = count as f64 * (1.0 / self.rate_hz);
        let d = 0.5 * rotation.rate_dps * total_s;
        let stop = Spin {
            ends: Trapezoid {
                from_nominal: self.nominal,
                from_actual: self.actual,
                d_theta: d,
                d_elev: 0.0,
                d_theta_actual: d,
                d_elev_actual: 0.0,
                accel_fraction: t.accel_fraction,
                total_s,
            },
            m0: rotation.rate_dps * total_s,
            m1: 0.0,
        };
        self.drive(sink, &stop, count)?;
        self.nominal = Pose {
            theta_deg: wrap_360_deg(self.nominal.theta_deg + d),
            elevation_deg: 0.0,
        };
        self.actual.theta_deg += d;
        self.static_steps(sink, truth, cycle, run, rehome_deg, false)
    }

    /// The rotation of a carousel cycle: its rows, labelled, each the exact average over its
    /// interval (three-point Gauss–Legendre on sub-intervals of at most
    /// [`timeline::ROTATION_NODE_STEP_RAD`] of phase); returns its truth.
    fn rotate<S: Sink>(
        &mut self,
        sink: &mut S,
        rotation: &'a Rotation,
        rehome_deg: f64,
        cycle: u32,
        run: u32,
    ) -> Result<RotationTruth, SimError> {
        let dt = 1.0 / self.rate_hz;
        let count = timeline::rotation_rows(rotation, self.rate_hz);
        let t0 = self.n as f64 * dt;
        let t_mid_rotation = t0 + 0.5 * count as f64 * dt;
        let table = &self.model.table;
        let axis = Carousel::new(self, rotation, table, t_mid_rotation, rehome_deg);
        let max_per_rev = table
            .rate_ripple
            .iter()
            .map(|r| r.per_rev)
            .max()
            .unwrap_or(1);
        let m = timeline::rotation_subintervals(rotation.rate_dps, max_per_rev, self.rate_hz);
        let h = dt / f64::from(m);
        let middle_row = self.n + count / 2;
        let label = Some(rotation.label.as_str());
        let mut acc = RotationTruth {
            power_on: self.index + 1,
            cycle: cycle + 1,
            run: run + 1,
            label: rotation.label.clone(),
            rate_dps: rotation.rate_dps,
            start_deg: rotation.start_deg,
            revolutions: rotation.revolutions,
            start_s: timeline::row_time_s(self.n, self.rate_hz),
            end_s: ((self.n + count) as f64 - 0.5) / self.rate_hz,
            n: count,
            rehome_deg,
            ..axis.truth(self)
        };
        let gravity = {
            let s = &self.model.sensor;
            s.g_along_dph_per_g != 0.0 || s.g_across_dph_per_g != 0.0
        };
        // With an odd number of sub-intervals the middle node of the middle one is the row's
        // middle: its state gives the encoder reading and the truth without another sin/cos.
        let middle_sub = (m % 2 == 1).then_some(m / 2);
        let (mut sum_expected, mut sum_bias, mut sum_t) = (0.0, 0.0, 0.0);
        for _ in 0..count {
            let a = self.n as f64 * dt;
            let t_mid = a + 0.5 * dt;
            let (bias, dt_c, temperature_c) = self.slow_terms(t_mid);
            let u0 = a - t0;
            let (mid, expected) = if axis.one_node {
                let mid = axis.node(u0 + 0.5 * dt);
                let v = axis.row_value(self, &mid, dt_c, gravity);
                (mid, v + bias)
            } else {
                let mut sum = 0.0;
                let mut mid = None;
                for j in 0..m {
                    let base = u0 + f64::from(j) * h;
                    for (i, (x, w)) in GAUSS_LEGENDRE_3.into_iter().enumerate() {
                        let node = axis.node(base + x * h);
                        sum += w * axis.value(self, &node, dt_c, gravity);
                        if i == 1 && middle_sub == Some(j) {
                            mid = Some(node);
                        }
                    }
                }
                let mid = mid.unwrap_or_else(|| axis.node(t_mid - t0));
                (mid, sum / f64::from(2 * m) + bias)
            };
            let value = expected + self.fast_terms(a, a + dt);
            let psi_deg = axis.psi_deg(t_mid - t0);
            let delta_rad = mid.delta;
            let reading = Pose {
                // Read through the encoder in `emit`.
                theta_deg: psi_deg + rad_to_deg(delta_rad),
                elevation_deg: 0.0,
            };
            let dz_mid = axis.dz(&mid);
            let g_mid = self.gravity_dph(dz_mid);
            sum_expected += expected;
            sum_bias += bias + g_mid;
            sum_t += temperature_c;
            if self.n == middle_row {
                acc.true_bias_dph = bias + g_mid;
                let k = self.scale(dz_mid, dt_c);
                acc.scale = k;
                acc.table_rate_dph = -k * axis.coupling * axis.rate_dph;
            }
            let tilt = if self.tilt_sensor.is_some() {
                let pose = Pose {
                    theta_deg: psi_deg + rad_to_deg(delta_rad) + rehome_deg,
                    elevation_deg: 0.0,
                };
                self.tilt_reading(pose, t_mid)
            } else {
                None
            };
            self.emit(sink, t_mid, value, label, reading, temperature_c, tilt)?;
        }
        let n = count as f64;
        acc.expected_mean_dph = sum_expected / n;
        acc.mean_bias_dph = sum_bias / n;
        acc.temperature_c = sum_t / n;
        self.nominal = Pose {
            theta_deg: rotation.theta_deg_at(count as f64 * dt),
            elevation_deg: 0.0,
        };
        self.actual = Pose {
            theta_deg: self.nominal.theta_deg + rehome_deg,
            elevation_deg: 0.0,
        };
        Ok(acc)
    }

    /// Table tilt rotation at campaign time `t_s`: the table frame's axes in the level frame.
    fn level_frame(&self, t_s: f64) -> [[f64; 3]; 3] {
        let t = &self.model.table;
        let days = t_s / 86_400.0;
        let a = deg_to_rad(t.tilt_x_deg + t.tilt_creep_x_deg_per_day * days);
        let b = deg_to_rad(t.tilt_y_deg + t.tilt_creep_y_deg_per_day * days);
        let x = [libm::cos(a), 0.0, -libm::sin(a)];
        let y0 = [0.0, libm::cos(b), -libm::sin(b)];
        let xy = dot(&x, &y0);
        let mut y = [y0[0] - xy * x[0], y0[1] - xy * x[1], y0[2] - xy * x[2]];
        let ny = exact_sqrt(dot(&y, &y));
        y = y.map(|v| v / ny);
        let z = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        [x, y, z]
    }

    /// The effective sensitive axis at `pose`, in the table frame and in the level frame.
    fn effective_axis(&self, frame: &AxisFrame, r: &[[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
        let (mp, mq) = (self.misalign_p_rad, self.misalign_q_rad);
        let mut d = [0.0; 3];
        for (i, v) in d.iter_mut().enumerate() {
            *v = frame.s[i] + mp * frame.p[i] + mq * frame.q[i];
        }
        if mp != 0.0 || mq != 0.0 {
            let norm = exact_sqrt(dot(&d, &d));
            d = d.map(|v| v / norm);
        }
        let level = [
            d[0] * r[0][0] + d[1] * r[1][0] + d[2] * r[2][0],
            d[0] * r[0][1] + d[1] * r[1][1] + d[2] * r[2][1],
            d[0] * r[0][2] + d[1] * r[1][2] + d[2] * r[2][2],
        ];
        (d, level)
    }

    /// The static part of the signal with the table at `pose` at time `t_s`.
    fn static_at(&self, pose: Pose, t_s: f64) -> Static {
        let r = self.level_frame(t_s);
        let (_, level) = self.effective_axis(&AxisFrame::at(pose), &r);
        let s = &self.model.sensor;
        let dz = level[2];
        Static {
            omega_dph: dot(&level, &self.earth_dph),
            dz,
            // Gravity points down: along the axis it is −dz g, across √(1 − dz²) g.
            g_dph: s.g_along_dph_per_g * (-dz)
                + s.g_across_dph_per_g * exact_sqrt((1.0 - dz * dz).max(0.0)),
        }
    }

    /// Scale factor for the axis' vertical component `dz` at temperature offset `dt_c`.
    #[inline]
    fn scale(&self, dz: f64, dt_c: f64) -> f64 {
        let s = &self.model.sensor;
        let v = dz * dz;
        let kh = s.scale_h * (1.0 + 1e-6 * s.scale_h_ppm_per_c * dt_c);
        let kv = s.scale_v * (1.0 + 1e-6 * s.scale_v_ppm_per_c * dt_c);
        self.scale_mult * (kh * (1.0 - v) + kv * v)
    }

    /// The gravity terms of the bias with the axis' vertical component `dz`, °/h: gravity
    /// points down, along the axis −dz g, across √(1 − dz²) g.
    #[inline]
    fn gravity_dph(&self, dz: f64) -> f64 {
        let s = &self.model.sensor;
        s.g_along_dph_per_g * (-dz) + s.g_across_dph_per_g * exact_sqrt((1.0 - dz * dz).max(0.0))
    }

    /// k·ω with asymmetry and quadratic nonlinearity.
    #[inline]
    fn scaled(&self, k: f64, omega_dph: f64) -> f64 {
        let s = &self.model.sensor;
        let sign = if omega_dph >= 0.0 { 0.5 } else { -0.5 };
        k * omega_dph
            * (1.0
                + s.scale_asymmetry * sign
                + s.scale_quadratic_per_dps * omega_dph.abs() / 3600.0)
    }

    /// Average of the ripple over [a, b] of power-on time, °/h. The antiderivative at a row's
    /// start is the previous row's at its end when the two times have the same bits.
    #[inline]
    fn ripple_average(&mut self, a: f64, b: f64) -> f64 {
        let Some(r) = self.ripple else {
            return 0.0;
        };
        let at_a = match self.ripple_end {
            Some((bits, v)) if bits == a.to_bits() => v,
            _ => r.antiderivative(a),
        };
        let at_b = r.antiderivative(b);
        self.ripple_end = Some((b.to_bits(), at_b));
        // Rows are one output interval long: multiply by the rate instead of dividing.
        (at_b - at_a) * self.rate_hz
    }

    /// Average of the ringing over [a, b] of campaign time, °/h. The antiderivative at a row's
    /// start is the one at the previous row's end when the two times have the same bits (every
    /// row at 1 Hz): the same `libm` calls on the same argument, made once.
    fn ring_average(&mut self, a: f64, b: f64) -> f64 {
        let Some((t0, amp, phase)) = self.ring else {
            return 0.0;
        };
        let s = &self.model.sensor;
        let (a, b) = (a.max(t0), b.max(t0));
        if b <= a {
            return 0.0;
        }
        // ∫ e^(−u/τ) sin(ωu + φ) du = Im(e^(iφ) (e^(λu₁) − e^(λu₀))/λ), λ = −1/τ + iω.
        let (lr, li) = (
            -1.0 / s.ring_decay_s,
            core::f64::consts::TAU * s.ring_frequency_hz,
        );
        let e = |u: f64| {
            let m = libm::exp(lr * u);
            (m * libm::cos(li * u + phase), m * libm::sin(li * u + phase))
        };
        let (u0, u1) = (a - t0, b - t0);
        let (r0, i0) = match self.ring_end {
            Some((bits, r, i)) if bits == u0.to_bits() => (r, i),
            _ => e(u0),
        };
        let (r1, i1) = e(u1);
        self.ring_end = Some((u1.to_bits(), r1, i1));
        let (nr, ni) = (r1 - r0, i1 - i0);
        let den = lr * lr + li * li;
        // Im((nr + i ni)/(lr + i li)) = (ni lr − nr li)/den
        amp * (ni * lr - nr * li) / den / (b - a)
    }

    fn ring_active(&self, t_s: f64) -> bool {
        self.ring.is_some_and(|(t0, _, _)| {
            t_s < t0 + RING_WINDOW_DECAYS * self.model.sensor.ring_decay_s
        })
    }

    /// The random and slowly varying terms of row `n`: (bias, temperature offset, temperature).
    #[inline]
    fn slow_terms(&mut self, t_mid: f64) -> (f64, f64, f64) {
        let [bias_random, temperature_c] = self.slow.value(t_mid);
        let s = &self.model.sensor;
        let dt_c = temperature_c - self.model.temperature.reference_c;
        let bias = self.bias_dph
            + s.drift_dph_per_h * (t_mid - self.start_s) / 3600.0
            + bias_random
            + s.bias_dph_per_c * dt_c;
        (bias, dt_c, temperature_c)
    }

    /// The fast terms common to every row: white noise, ripple and ringing, °/h.
    #[inline]
    fn fast_terms(&mut self, a: f64, b: f64) -> f64 {
        let mut v = self.ripple_average(a - self.start_s, b - self.start_s);
        if self.arw_sigma_dph > 0.0 {
            v += self.arw_sigma_dph * self.zig.sample(&mut self.arw_rng);
        }
        if self.ring_active(a) {
            v += self.ring_average(a, b);
        }
        v
    }

    /// Emits `count` rows with the table standing still; accumulates the dwell's truth.
    fn stationary<S: Sink>(
        &mut self,
        sink: &mut S,
        label: Option<&str>,
        count: u64,
        mut acc: Option<&mut DwellTruth>,
    ) -> Result<(), SimError> {
        if count == 0 {
            return Ok(());
        }
        let dt = 1.0 / self.rate_hz;
        let t_mid_dwell = (self.n as f64 + 0.5 * count as f64) / self.rate_hz;
        let st = self.static_at(self.actual, t_mid_dwell);
        let middle_row = self.n + count / 2;
        // The indexer reading is the same on every row: wrapped once here, not per row.
        let reading = Pose {
            theta_deg: wrap_360_deg(self.nominal.theta_deg),
            elevation_deg: self.nominal.elevation_deg,
        };
        let (mut sum_expected, mut sum_bias, mut sum_t) = (0.0, 0.0, 0.0);
        for _ in 0..count {
            let a = self.n as f64 * dt;
            let t = a + 0.5 * dt;
            let (bias, dt_c, temperature_c) = self.slow_terms(t);
            let k = self.scale(st.dz, dt_c);
            let expected = self.scaled(k, st.omega_dph) + bias + st.g_dph;
            let value = expected + self.fast_terms(a, a + dt);
            if let Some(acc) = acc.as_deref_mut() {
                sum_expected += expected;
                sum_bias += bias + st.g_dph;
                sum_t += temperature_c;
                if self.n == middle_row {
                    acc.true_bias_dph = bias + st.g_dph;
                    acc.scale = k;
                }
            }
            let tilt = if self.tilt_sensor.is_some() {
                self.tilt_reading(self.actual, t)
            } else {
                None
            };
            self.emit(sink, t, value, label, reading, temperature_c, tilt)?;
        }
        if let Some(acc) = acc {
            let n = count as f64;
            if self.tilt_sensor.is_some() {
                self.level_truth(acc, t_mid_dwell);
            }
            acc.true_rate_dph = st.omega_dph;
            acc.expected_value_dph = sum_expected / n;
            acc.mean_bias_dph = sum_bias / n;
            acc.temperature_c = sum_t / n;
        }
        Ok(())
    }

    /// Moves the table to `nominal` (really to `actual`); a re-homing move adds a full turn.
    fn move_to<S: Sink>(
        &mut self,
        sink: &mut S,
        nominal: Pose,
        actual: Pose,
        rehome: bool,
    ) -> Result<(), SimError> {
        let t = &self.model.table;
        let mv = Move::between(
            (self.nominal.theta_deg, self.nominal.elevation_deg),
            (nominal.theta_deg, nominal.elevation_deg),
        );
        let mut d_theta = mv.d_theta_deg;
        let d_elev = mv.d_elevation_deg;
        let range = self.cyclogram.move_s();
        let duration_s = if rehome {
            d_theta += 360.0;
            timeline::rehome_move_s(range, t.rehome_s)
        } else {
            let jitter = t.move_jitter_s * normal(&mut self.table_rng);
            (mv.nominal_s(range) + jitter).clamp(range.min, range.max)
        };
        let count = timeline::move_rows(duration_s, self.rate_hz);
        // As `drive` counts it: rows times the row's length.
        let total_s = count as f64 * (1.0 / self.rate_hz);
        let from_nominal = self.nominal;
        let from_actual = self.actual;
        let profile = Trapezoid {
            from_nominal,
            from_actual,
            d_theta,
            d_elev,
            d_theta_actual: d_theta + (actual.theta_deg - nominal.theta_deg)
                - (from_actual.theta_deg - from_nominal.theta_deg),
            d_elev_actual: actual.elevation_deg - from_actual.elevation_deg,
            accel_fraction: t.accel_fraction,
            total_s,
        };
        self.drive(sink, &profile, count)?;
        self.nominal = Pose {
            theta_deg: wrap_360_deg(nominal.theta_deg),
            elevation_deg: nominal.elevation_deg,
        };
        self.actual = actual;
        Ok(())
    }

    /// Emits the `count` rows of a move along `profile` (integrated at `internal_rate_hz`), then
    /// starts the mount's ringing.
    fn drive<S: Sink, P: Profile>(
        &mut self,
        sink: &mut S,
        profile: &P,
        count: u64,
    ) -> Result<(), SimError> {
        let dt = 1.0 / self.rate_hz;
        let total_s = count as f64 * dt;
        let t_start = self.n as f64 * dt;
        let integrate = sink.reads_move_rates();
        let r = self.level_frame(t_start + 0.5 * total_s);
        let m = self.substeps;
        let h = dt / f64::from(m);
        for _ in 0..count {
            let a = self.n as f64 * dt;
            let t_mid = a + 0.5 * dt;
            let (bias, dt_c, temperature_c) = self.slow_terms(t_mid);
            let mut sum = 0.0;
            if integrate {
                for j in 0..m {
                    let tau = (a + (f64::from(j) + 0.5) * h - t_start) / total_s;
                    let (pose, theta_rate, elev_rate) = profile.actual(tau);
                    sum += self.moving_value(pose, theta_rate, elev_rate, &r, dt_c);
                }
            }
            let value = sum / f64::from(m) + bias + self.fast_terms(a, a + dt);
            let tau = (t_mid - t_start) / total_s;
            let mut reading = profile.reading(tau);
            reading.theta_deg = wrap_360_deg(reading.theta_deg);
            let tilt = if self.tilt_sensor.is_some() {
                self.tilt_reading(profile.actual(tau).0, t_mid)
            } else {
                None
            };
            self.emit(sink, t_mid, value, None, reading, temperature_c, tilt)?;
        }
        let s = &self.model.sensor;
        let phase = core::f64::consts::TAU * self.ring_rng.random::<f64>();
        self.ring_end = None;
        self.ring = (s.ring_amplitude_dph > 0.0).then_some((
            t_start + total_s,
            s.ring_amplitude_dph,
            phase,
        ));
        Ok(())
    }

    /// The sensor's output without bias and fast terms with the table at the real `pose`,
    /// turning at `theta_rate_dph` (clockwise) and `elev_rate_dph`, °/h.
    #[inline]
    fn moving_value(
        &self,
        pose: Pose,
        theta_rate_dph: f64,
        elev_rate_dph: f64,
        r: &[[f64; 3]; 3],
        dt_c: f64,
    ) -> f64 {
        let frame = AxisFrame::at(pose);
        let (d, level) = self.effective_axis(&frame, r);
        // Table rotation in the table frame: a clockwise turn points down (−z); a rise in
        // elevation turns about the horizontal cross axis p.
        let w = [
            elev_rate_dph * frame.p[0],
            elev_rate_dph * frame.p[1],
            -theta_rate_dph,
        ];
        let omega = dot(&level, &self.earth_dph) + dot(&d, &w);
        let dz = level[2];
        let k = self.scale(dz, dt_c);
        self.scaled(k, omega) + self.gravity_dph(dz)
    }

    /// The true level-frame axis and tilt of a dwell at `t_s`, for the truth of a model with a
    /// tilt sensor.
    fn level_truth(&self, acc: &mut DwellTruth, t_s: f64) {
        let r = self.level_frame(t_s);
        let (_, level) = self.effective_axis(&AxisFrame::at(self.actual), &r);
        let azimuth_rad = deg_to_rad(self.model.site.azimuth_deg);
        let (sa, ca) = (libm::sin(azimuth_rad), libm::cos(azimuth_rad));
        // x_L at azimuth A, y_L at A + 90°: north = x cos A − y sin A, east = x sin A + y cos A.
        acc.level_axis_neu = Some([
            level[0] * ca - level[1] * sa,
            level[0] * sa + level[1] * ca,
            level[2],
        ]);
        acc.level_axis = Some(level);
        let t = &self.model.table;
        let days = t_s / 86_400.0;
        acc.tilt_deg = Some([
            t.tilt_x_deg + t.tilt_creep_x_deg_per_day * days,
            t.tilt_y_deg + t.tilt_creep_y_deg_per_day * days,
        ]);
    }

    /// The tilt sensor's reading with the table at its real pose `pose` at time `t_s`.
    fn tilt_reading(
        &mut self,
        pose: Pose,
        t_s: f64,
    ) -> Option<gyrocompass_pipeline::source::TiltReading> {
        self.tilt_sensor.as_ref()?;
        let r = self.level_frame(t_s);
        let frame = AxisFrame::at(pose);
        let (_, level) = self.effective_axis(&frame, &r);
        let cross_z = frame.p[0] * r[0][2] + frame.p[1] * r[1][2] + frame.p[2] * r[2][2];
        let table_z = [r[0][2], r[1][2]];
        self.tilt_sensor
            .as_mut()
            .map(|s| s.read(level[2], cross_z, table_z))
    }

    /// Quantizes and hands out one row; `reading` is the indexer reading, θ already wrapped into
    /// [0, 360) by the caller (wrapping is idempotent, so that is the same value as wrapping
    /// here, once per stretch instead of once per row).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn emit<S: Sink>(
        &mut self,
        sink: &mut S,
        time_s: f64,
        value_dph: f64,
        label: Option<&str>,
        reading: Pose,
        temperature_c: f64,
        tilt: Option<gyrocompass_pipeline::source::TiltReading>,
    ) -> Result<(), SimError> {
        let o = &self.model.output;
        let (rate_dph, counts) = if o.counts_per_dph > 0.0 {
            let c = exact_round(value_dph * o.counts_per_dph);
            (c / o.counts_per_dph, Some(c as i64))
        } else {
            (self.quantizer.apply(value_dph), None)
        };
        self.n += 1;
        // A carousel's θ, moving or not, is its encoder's count in [0, 360) at the log's decimals.
        let theta_deg = match &self.encoder {
            Some(e) => e.read(reading.theta_deg),
            None => reading.theta_deg,
        };
        sink.row(&Row {
            time_s,
            rate_dph,
            counts,
            label,
            table_azimuth_deg: theta_deg,
            table_elevation_deg: reading.elevation_deg,
            temperature_c,
            power_on: self.index + 1,
            tilt,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_encoder_counts_and_wraps() {
        let e = Encoder::new(4);
        assert_eq!(e.read(44.9), 0.0);
        assert_eq!(e.read(45.1), 90.0);
        assert_eq!(e.read(359.0), 0.0);
        assert_eq!(e.read(-1.0), 0.0);
        assert_eq!(e.read(-100.0), 270.0);
        assert_eq!(e.read(721.0 + 90.0), 90.0);
        let exact = Encoder::new(0);
        assert_eq!(exact.read(359.999_999_9), 0.0);
        assert_eq!(exact.read(-0.5), 359.5);
        assert_eq!(exact.read(3615.25), 15.25);
        let fine = Encoder::new(1 << 20);
        let q = 360.0 / f64::from(1u32 << 20);
        assert_eq!(
            fine.read(10.0 * q + 0.4 * q),
            (10.0 * q * 1e6).round() / 1e6
        );
    }

    #[test]
    fn the_ringing_and_the_ripple_reuse_the_previous_rows_end_bit_for_bit() {
        let mut model = crate::preset::cvg43_paper();
        let cyclogram = Cyclogram::paper();
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.0,
            azimuth_deg: 20.0,
        });
        let systematic = vec![(0.0, 0.0); cyclogram.labels().len()];
        let mut po = PowerOn::new(&model, &cyclogram, 3, 0, 0, [1.0; 3], &site, &systematic);
        for (t0, dt) in [(100.0, 1.0), (100.0, 1e-3), (7.3, 0.1)] {
            po.ring = Some((t0, 30.0, 1.1));
            po.ring_end = None;
            for k in 0..200 {
                let a = t0 + (f64::from(k) - 3.0) * dt;
                let b = t0 + (f64::from(k) - 2.0) * dt;
                let reused = po.ring_average(a, b);
                let end = po.ring_end;
                po.ring_end = None;
                let fresh = po.ring_average(a, b);
                assert_eq!(reused.to_bits(), fresh.to_bits(), "{t0} {dt} {k}");
                assert_eq!(po.ring_end, end);
            }
        }
        for shape in [RippleShape::Square, RippleShape::Sine] {
            model.sensor.ripple_shape = shape;
            for rate_hz in [1.0, 1000.0, 7.0] {
                model.output.rate_hz = rate_hz;
                let mut po =
                    PowerOn::new(&model, &cyclogram, 3, 0, 0, [1.0; 3], &site, &systematic);
                let dt = 1.0 / rate_hz;
                for n in 0..3000 {
                    let (a, b) = (f64::from(n) * dt, f64::from(n) * dt + dt);
                    let reused = po.ripple_average(a, b);
                    let end = po.ripple_end;
                    po.ripple_end = None;
                    let fresh = po.ripple_average(a, b);
                    assert_eq!(reused.to_bits(), fresh.to_bits(), "{rate_hz} {n}");
                    assert_eq!(po.ripple_end, end);
                }
            }
        }
    }

    #[test]
    fn harmonics_and_small_angles_are_the_library_functions() {
        for x in [0.3, -1.7, 2.9, 6.0] {
            let (c, s) = (libm::cos(x), libm::sin(x));
            for n in [1, 2, 5, 8, 64] {
                let (cn, sn) = harmonic(c, s, n);
                let nx = f64::from(n) * x;
                assert!((cn - libm::cos(nx)).abs() < 1e-13, "{n} {x}");
                assert!((sn - libm::sin(nx)).abs() < 1e-13, "{n} {x}");
            }
        }
        for d in [0.05, -0.031, 1e-4, 0.0] {
            let (s, c) = small_sin_cos(d);
            assert!((s - libm::sin(d)).abs() <= 2.0 * f64::EPSILON * d.abs());
            assert!((c - libm::cos(d)).abs() <= 2.0 * f64::EPSILON);
        }
        // sinc: the average of cos over [−x, x] is sin x / x.
        assert!((sinc(0.3) - libm::sin(0.3) / 0.3).abs() < 1e-16);
        assert!((sinc(5e-5) - libm::sin(5e-5) / 5e-5).abs() <= 2.0 * f64::EPSILON);
        let gl: f64 = GAUSS_LEGENDRE_3
            .iter()
            .map(|(x, w)| w * libm::cos(0.1 * x))
            .sum();
        assert!((gl / 2.0 - libm::sin(0.1) / 0.1).abs() < 1e-12);
    }
}
