//! Cycles: placing dwells in passes of the cyclogram, and estimating each cycle.
//!
//! The [`CycleAssembler`] follows the cyclogram's sequence. A dwell at the expected position
//! extends the cycle; the first position of the sequence where another was expected closes the
//! current cycle as incomplete; any other position out of order is a cycle missing a position
//! (an error, or with `--lenient` a flagged incomplete cycle). A log may start or end mid-cycle:
//! those cycles are reported with `complete: false`.

use gyrocompass_core::estimate::least_squares::{self, BiasModel, LsqOptions, LsqSolution};
use gyrocompass_core::estimate::paper::{self, BiasScale, PaperRates, PaperSolution};
use gyrocompass_core::estimate::Observation;
use gyrocompass_core::units::{deg_to_rad, rad_to_deg};

use crate::cyclogram::Cyclogram;
use crate::dwell::DwellReport;
use crate::error::{InputError, InputErrorKind};
use crate::estimator::CycleEstimator;
pub use crate::estimator::Estimator;
use crate::pipeline::ProcessOptions;
use crate::plausibility::{self, MeasuredEarthRate};
use crate::warning::CycleWarning;

/// The dwells of one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleDwells {
    /// Series number, from 1.
    pub series: usize,
    /// Cycle number within the series, from 1.
    pub index: usize,
    /// The dwells in order.
    pub dwells: Vec<DwellReport>,
    /// Labels of the cyclogram steps that are missing.
    pub missing: Vec<String>,
}

impl CycleDwells {
    /// Whether every step of the cyclogram is present.
    pub fn complete(&self) -> bool {
        self.missing.is_empty()
    }
}

/// Places dwells into cycles.
#[derive(Debug)]
pub struct CycleAssembler {
    cyclogram: Cyclogram,
    lenient: bool,
    series: usize,
    next_index: usize,
    current: Vec<DwellReport>,
    /// Step index expected next, and the steps skipped so far in the current cycle.
    expected: usize,
    missing: Vec<String>,
    warnings: Vec<String>,
}

impl CycleAssembler {
    /// A new assembler for `cyclogram`; `lenient` turns out-of-order dwells into flagged cycles.
    pub fn new(cyclogram: &Cyclogram, lenient: bool) -> Self {
        Self {
            cyclogram: cyclogram.clone(),
            lenient,
            series: 0,
            next_index: 1,
            current: Vec::new(),
            expected: 0,
            missing: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Starts a new series (a new file, run or a gap); closes the current cycle.
    pub fn start_series(&mut self, out: &mut Vec<CycleDwells>) {
        self.close(out);
        self.series += 1;
        self.next_index = 1;
    }

    /// The current series number (from 1; 0 before the first).
    pub fn series(&self) -> usize {
        self.series
    }

    /// Warnings collected (lenient mode).
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// Adds a dwell; completed cycles go to `out`. `path` names the file in errors.
    pub fn push(
        &mut self,
        mut dwell: DwellReport,
        path: &str,
        out: &mut Vec<CycleDwells>,
    ) -> Result<(), InputError> {
        let steps = self.cyclogram.steps();
        if self.current.is_empty() {
            // A log may start mid-cycle: the first step with this position (repeats are taken
            // as the earliest occurrence).
            let Some(first) = steps.iter().position(|s| s.position == dwell.position) else {
                return Ok(());
            };
            self.missing = steps[..first].iter().map(|s| s.label.clone()).collect();
            self.expected = first;
        } else if steps[self.expected].position != dwell.position {
            if dwell.position == steps[0].position {
                self.close(out);
                return self.push(dwell, path, out);
            }
            let skipped_to = steps[self.expected..]
                .iter()
                .position(|s| s.position == dwell.position)
                .map(|k| self.expected + k);
            let err = InputError::at(
                path,
                dwell.lines[0],
                None,
                InputErrorKind::MissingPosition {
                    series: self.series,
                    cycle: self.next_index,
                    missing: steps[self.expected].label.clone(),
                    found: dwell.label.clone(),
                    order: steps
                        .iter()
                        .map(|s| s.label.as_str())
                        .collect::<Vec<_>>()
                        .join(" "),
                },
            );
            if !self.lenient {
                return Err(err);
            }
            self.warnings.push(err.to_string());
            match skipped_to {
                Some(j) => {
                    self.missing
                        .extend(steps[self.expected..j].iter().map(|s| s.label.clone()));
                    self.expected = j;
                }
                None => {
                    self.close(out);
                    return self.push(dwell, path, out);
                }
            }
        }
        dwell.step = self.expected + 1;
        dwell.repeat = steps[self.expected].repeat;
        self.current.push(dwell);
        self.expected += 1;
        if self.expected == steps.len() {
            self.close(out);
        }
        Ok(())
    }

    /// Ends the input: closes the current cycle.
    pub fn finish(&mut self, out: &mut Vec<CycleDwells>) {
        self.close(out);
    }

    fn close(&mut self, out: &mut Vec<CycleDwells>) {
        if self.current.is_empty() {
            return;
        }
        let steps = self.cyclogram.steps();
        self.missing.extend(
            steps[self.expected.min(steps.len())..]
                .iter()
                .map(|s| s.label.clone()),
        );
        out.push(CycleDwells {
            series: self.series.max(1),
            index: self.next_index,
            dwells: std::mem::take(&mut self.current),
            missing: std::mem::take(&mut self.missing),
        });
        self.next_index += 1;
        self.expected = 0;
    }
}

/// Options of the per-cycle estimation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Headline estimator.
    pub estimator: Estimator,
    /// Bias model of the `lsq` block.
    pub bias_model: BiasModel,
    /// Scale ratio κ = k_h/k_v for eq. 12 and the LSQ vertical rows.
    pub k_ratio: Option<f64>,
    /// Known latitude for eq. 10 and Δφ, degrees.
    pub latitude_deg: Option<f64>,
    /// Stated 1σ of every dwell value, °/h.
    pub dwell_sigma_dph: Option<f64>,
    /// Also report the latitude "as typeset" in the paper.
    pub typeset_latitude: bool,
}

/// The least-squares block of a cycle (`lsq` in the JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LsqReport {
    /// Bias model name.
    pub bias_model: &'static str,
    /// Azimuth, degrees in [0, 360).
    pub azimuth_deg: f64,
    /// 1σ of azimuth, degrees.
    pub azimuth_sigma_deg: Option<f64>,
    /// Latitude (with κ on the vertical rows when given), degrees.
    pub latitude_deg: Option<f64>,
    /// 1σ of latitude, degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// Horizontal scale factor k_h = |g|/Ω.
    pub scale: Option<f64>,
    /// Bias at mid-cycle (horizontal bias for const-hv), °/h.
    pub bias_dph: f64,
    /// Vertical bias (const-hv), °/h.
    pub bias_v_dph: Option<f64>,
    /// Drift, °/h per hour.
    pub drift_dph_per_h: Option<f64>,
    /// Quadratic drift term, °/h per hour².
    pub drift_quadratic_dph_per_h2: Option<f64>,
    /// RMS of the residuals, °/h.
    pub residual_rms_dph: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Whether σ comes from the stated dwell σ (`stated`) or the residuals (`residuals`).
    pub sigma_source: Option<LsqSigmaSource>,
    /// The horizontal signal is not clearly above its uncertainty.
    pub weak_horizontal: bool,
}

impl LsqReport {
    pub(crate) fn from_solution(s: &LsqSolution) -> Self {
        let (az, lat, source) = match (s.azimuth_sigma_stated_rad, s.azimuth_sigma_rad) {
            (Some(a), _) => (
                Some(a),
                s.latitude_sigma_stated_rad,
                Some(LsqSigmaSource::Stated),
            ),
            (None, Some(a)) => (
                Some(a),
                s.latitude_sigma_rad,
                Some(LsqSigmaSource::Residuals),
            ),
            (None, None) => (None, None, None),
        };
        Self {
            bias_model: s.bias_model.name(),
            azimuth_deg: rad_to_deg(s.azimuth_rad),
            azimuth_sigma_deg: az.map(rad_to_deg),
            latitude_deg: s.latitude_rad.map(rad_to_deg),
            latitude_sigma_deg: lat.map(rad_to_deg),
            scale: s.scale,
            bias_dph: s.bias_dph,
            bias_v_dph: s.bias_v_dph,
            drift_dph_per_h: s.drift_dph_per_h,
            drift_quadratic_dph_per_h2: s.drift_quadratic_dph_per_h2,
            residual_rms_dph: s.residual_rms_dph,
            dof: s.dof,
            sigma_source: source,
            weak_horizontal: s.weak_horizontal,
        }
    }
}

/// Where the σ of the `lsq` block comes from (`lsq.sigma_source` in the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LsqSigmaSource {
    /// The stated dwell σ (`--dwell-sigma`): `stated`.
    Stated,
    /// The residuals of the fit: `residuals`.
    Residuals,
    /// A carousel group's per-revolution azimuths, their scatter over √N: `batch-means`.
    BatchMeans,
}

/// Where the dwell σ behind the closed forms' σ comes from (`sigma_source` in the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SigmaSource {
    /// The stated dwell σ (`--dwell-sigma`): `stated`.
    Stated,
    /// The least-squares residuals: `lsq-residuals`.
    LsqResiduals,
    /// The RMS of the dwells' batch-means σ: `dwell-scatter`.
    DwellScatter,
}

/// The headline numbers of a cycle, from the chosen estimator.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Headline {
    /// Estimator name.
    pub estimator: &'static str,
    /// Azimuth, degrees.
    pub azimuth_deg: Option<f64>,
    /// 1σ of azimuth, degrees.
    pub azimuth_sigma_deg: Option<f64>,
    /// Latitude without scale-ratio correction (eq. 3; LSQ with κ = 1), degrees.
    pub latitude_deg: Option<f64>,
    /// Latitude with the scale ratio (eq. 12; LSQ with κ), degrees.
    pub latitude_corrected_deg: Option<f64>,
    /// 1σ of the latitude (corrected when a ratio is given), degrees.
    pub latitude_sigma_deg: Option<f64>,
}

impl Headline {
    /// The headline of a cycle `estimator` could not solve: every number absent.
    pub fn empty(estimator: &'static str) -> Self {
        Self {
            estimator,
            azimuth_deg: None,
            azimuth_sigma_deg: None,
            latitude_deg: None,
            latitude_corrected_deg: None,
            latitude_sigma_deg: None,
        }
    }
}

/// One estimated cycle (the `cycles[]` entries of the JSON output).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CycleReport {
    /// Series number, from 1.
    pub series: usize,
    /// Cycle number within the series, from 1.
    pub index: usize,
    /// Start of the first dwell, s.
    pub start_s: f64,
    /// End of the last dwell, s.
    pub end_s: f64,
    /// Whether every step of the cyclogram is present.
    pub complete: bool,
    /// Labels of missing steps.
    pub missing: Vec<String>,
    /// The dwells.
    pub dwells: Vec<DwellReport>,
    /// Azimuth by eq. 2, degrees in [0, 360).
    pub azimuth_deg: Option<f64>,
    /// 1σ of the eq. 2 azimuth, degrees.
    pub azimuth_sigma_deg: Option<f64>,
    /// Latitude by eq. 3, degrees.
    pub latitude_deg: Option<f64>,
    /// Latitude by eq. 12 (null without a scale ratio), degrees.
    pub latitude_corrected_deg: Option<f64>,
    /// 1σ of the latitude (eq. 12 when a ratio is given, else eq. 3), degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// Latitude as typeset in the paper (only with `--latitude-form typeset`), degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latitude_typeset_deg: Option<f64>,
    /// Where the dwell σ for the closed-form σ came from: `stated`, `lsq-residuals`, `dwell-scatter`.
    pub sigma_source: Option<SigmaSource>,
    /// The dwell σ used, °/h.
    pub dwell_sigma_dph: Option<f64>,
    /// U0_h by eq. 10 (needs --latitude), °/h.
    pub bias_h_dph: Option<f64>,
    /// 1σ of U0_h, °/h: the dwell σ (`dwell_sigma_dph`) through eq. 10's mean of four dwells,
    /// σ_d / 2.
    pub bias_h_sigma_dph: Option<f64>,
    /// U0_v by eq. 10, °/h.
    pub bias_v_dph: Option<f64>,
    /// 1σ of U0_v, °/h: σ_d / √2 (the mean of U5 and U6).
    pub bias_v_sigma_dph: Option<f64>,
    /// k_h by eq. 10.
    pub scale_h: Option<f64>,
    /// k_v by eq. 10.
    pub scale_v: Option<f64>,
    /// k_h/k_v of this cycle (eq. 11).
    pub k_ratio: Option<f64>,
    /// The least-squares solution with `--bias-model`.
    pub lsq: Option<LsqReport>,
    /// The measured tilt and how it was used (only with tilt columns; not in the JSON
    /// otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt: Option<crate::tilt::CycleTilt>,
    /// A carousel group's turns, demodulation and σ (only for a carousel log, docs/output.md;
    /// not in the JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carousel: Option<crate::carousel::CarouselReport>,
    /// The headline estimator's numbers.
    pub headline: Headline,
    /// Each rate column's headline in a two-column run (`--rate-column X,Y`; the headline above
    /// is then their combination; not in the JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<crate::channels::ChannelHeadline>>,
    /// Quality warnings (weak signal, estimator failures), written as their text.
    pub warnings: Vec<CycleWarning>,
}

/// Roles of the paper's closed forms: positions at θ = 0, 90, 180, 270° and up, down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PaperRoles {
    /// Position index per role U1…U6.
    pub positions: [Option<usize>; 6],
}

/// Tolerance for recognising the paper's positions in a cyclogram, degrees.
const ROLE_TOLERANCE_DEG: f64 = 1e-6;

impl PaperRoles {
    /// Finds the roles among a cyclogram's positions by geometry.
    pub fn of(cyclogram: &Cyclogram) -> Self {
        let mut positions = [None; 6];
        for (i, p) in cyclogram.positions().iter().enumerate() {
            let role = if (p.elevation_deg - 90.0).abs() < ROLE_TOLERANCE_DEG {
                Some(4)
            } else if (p.elevation_deg + 90.0).abs() < ROLE_TOLERANCE_DEG {
                Some(5)
            } else if p.elevation_deg.abs() < ROLE_TOLERANCE_DEG {
                let t = p.theta_deg.rem_euclid(360.0);
                [0.0, 90.0, 180.0, 270.0, 360.0]
                    .iter()
                    .position(|r| (t - r).abs() < ROLE_TOLERANCE_DEG)
                    .map(|k| k % 4)
            } else {
                None
            };
            if let Some(r) = role {
                positions[r].get_or_insert(i);
            }
        }
        Self { positions }
    }

    /// Whether the four horizontal roles exist (azimuth by eq. 2 possible).
    pub fn has_horizontal(&self) -> bool {
        self.positions[..4].iter().all(Option::is_some)
    }
}

/// The observations of a cycle's dwells, in order: the axis of each dwell's position, its mid
/// time, its value and the stated σ.
pub(crate) fn observations(
    dwells: &[DwellReport],
    cyclogram: &Cyclogram,
    sigma_dph: Option<f64>,
) -> Vec<Observation> {
    dwells
        .iter()
        .map(|d| Observation {
            axis: cyclogram.positions()[d.position].axis(),
            time_s: d.mid_time_s(),
            value_dph: d.value_dph,
            sigma_dph,
        })
        .collect()
}

/// Estimates one cycle: the closed forms, the `lsq` block, their σ and warnings, and the
/// headline of `estimator`.
pub fn estimate_cycle(
    cycle: CycleDwells,
    roles: &PaperRoles,
    process: &ProcessOptions,
    estimator: &dyn CycleEstimator,
) -> CycleReport {
    let cyclogram = &process.cyclogram;
    let options = &process.estimate;
    let mut warnings: Vec<CycleWarning> = cycle
        .dwells
        .iter()
        .filter_map(|d| d.outliers.clone().map(CycleWarning::Outliers))
        .collect();
    let mut obs = observations(&cycle.dwells, cyclogram, options.dwell_sigma_dph);
    let kappa = options.k_ratio.unwrap_or(1.0);
    let mut cycle = cycle;
    let tilt =
        match crate::tilt::measure(&cycle.dwells, &obs, cyclogram, options.latitude_deg, kappa) {
            None => None,
            Some(Ok(t)) => {
                obs.clone_from(&t.levelled);
                crate::tilt::annotate(&mut cycle.dwells, &t, cyclogram);
                Some(t)
            }
            Some(Err(e)) => {
                warnings.push(CycleWarning::Tilt(e));
                None
            }
        };
    let lsq_with = |model: BiasModel, k: f64| {
        least_squares::solve(
            &obs,
            &LsqOptions {
                bias_model: model,
                k_ratio: k,
            },
        )
    };
    let lsq = match lsq_with(options.bias_model, kappa) {
        Ok(s) => Some(s),
        Err(e) => {
            warnings.push(CycleWarning::Lsq {
                bias_model: options.bias_model,
                error: e,
            });
            None
        }
    };
    let lsq_report = lsq.as_ref().map(LsqReport::from_solution);
    if lsq_report.as_ref().is_some_and(|l| l.weak_horizontal) {
        warnings.push(CycleWarning::WeakHorizontal);
    }

    // The paper's closed forms on the first occurrence of each role.
    let value_of = |role: usize| {
        roles.positions[role].and_then(|p| {
            cycle
                .dwells
                .iter()
                .find(|d| d.position == p)
                .map(|d| d.value_dph)
        })
    };
    let role_dwells = roles
        .positions
        .map(|p| p.and_then(|p| cycle.dwells.iter().position(|d| d.position == p)));
    let levelled_rates = tilt
        .as_ref()
        .map(|_| gyrocompass_core::tilt::paper_rates(&obs, &role_dwells, kappa));
    let rates = match (value_of(0), value_of(1), value_of(2), value_of(3)) {
        _ if levelled_rates.is_some() => levelled_rates.flatten(),
        (Some(u1), Some(u2), Some(u3), Some(u4)) => Some(PaperRates {
            u1_dph: u1,
            u2_dph: u2,
            u3_dph: u3,
            u4_dph: u4,
            u5_dph: value_of(4),
            u6_dph: value_of(5),
        }),
        _ => None,
    };
    let paper_solution: Option<PaperSolution> =
        rates
            .as_ref()
            .and_then(|r| match paper::solve(r, options.k_ratio) {
                Ok(s) => Some(s),
                Err(e) => {
                    warnings.push(CycleWarning::Paper(e));
                    None
                }
            });
    let (sigma_source, dwell_sigma) =
        dwell_sigma(&cycle.dwells, lsq.as_ref(), options.dwell_sigma_dph);
    let sigmas = paper_solution
        .as_ref()
        .zip(dwell_sigma)
        .map(|(s, sd)| s.sigmas_rad(sd, options.k_ratio));
    let bias_scale: Option<BiasScale> = rates
        .as_ref()
        .zip(options.latitude_deg)
        .map(|(r, lat)| paper::bias_scale(r, deg_to_rad(lat)));

    let implausible = plausibility::warning(&measured_earth_rate(
        lsq.as_ref(),
        paper_solution.as_ref(),
        bias_scale.as_ref(),
    ))
    .map(CycleWarning::ImplausibleEarthRate);

    let start_s = cycle.dwells.first().map_or(0.0, |d| d.start_s);
    let end_s = cycle.dwells.last().map_or(0.0, |d| d.end_s);
    let complete = cycle.complete();
    let mut report = CycleReport {
        series: cycle.series,
        index: cycle.index,
        start_s,
        end_s,
        complete,
        missing: cycle.missing,
        dwells: cycle.dwells,
        azimuth_deg: paper_solution.map(|s| s.azimuth_deg()),
        azimuth_sigma_deg: sigmas.map(|s| rad_to_deg(s.0)),
        latitude_deg: paper_solution.and_then(|s| s.latitude_deg()),
        latitude_corrected_deg: paper_solution.and_then(|s| s.latitude_corrected_deg()),
        latitude_sigma_deg: sigmas.and_then(|s| s.1).map(rad_to_deg),
        latitude_typeset_deg: paper_solution
            .filter(|_| options.typeset_latitude)
            .and_then(|s| s.latitude_as_typeset_rad(kappa))
            .map(rad_to_deg),
        sigma_source: sigma_source.filter(|_| paper_solution.is_some()),
        dwell_sigma_dph: dwell_sigma.filter(|_| paper_solution.is_some()),
        bias_h_dph: bias_scale.map(|b| b.bias_h_dph),
        bias_h_sigma_dph: bias_scale.and(dwell_sigma).map(|sd| sd / 2.0),
        bias_v_dph: bias_scale.and_then(|b| b.bias_v_dph),
        bias_v_sigma_dph: bias_scale
            .and_then(|b| b.bias_v_dph)
            .and(dwell_sigma)
            .map(|sd| sd / std::f64::consts::SQRT_2),
        scale_h: bias_scale.and_then(|b| b.scale_h),
        scale_v: bias_scale.and_then(|b| b.scale_v),
        k_ratio: bias_scale.and_then(|b| b.k_ratio()),
        lsq: lsq_report,
        tilt,
        carousel: None,
        headline: Headline::empty(estimator.name()),
        channels: None,
        warnings,
    };
    match estimator.headline(&report, process) {
        Ok(h) => report.headline = h,
        Err(message) => report.warnings.push(CycleWarning::Estimator {
            name: estimator.name(),
            message,
        }),
    }
    report.warnings.extend(implausible);
    report
}

/// The Earth rate a cycle measured: the least-squares g when it solved (any cyclogram), else the
/// closed forms' signals h/2 and v/2; the scales of eq. 10 when the latitude is known.
fn measured_earth_rate(
    lsq: Option<&LsqSolution>,
    paper: Option<&PaperSolution>,
    bias_scale: Option<&BiasScale>,
) -> MeasuredEarthRate {
    let (horizontal_dph, vertical_dph) = match (lsq, paper) {
        (Some(l), _) => (
            Some(l.g_dph[0].hypot(l.g_dph[1])),
            l.has_vertical.then_some(l.g_dph[2]),
        ),
        (None, Some(p)) => (
            Some(p.horizontal_signal_dph / 2.0),
            p.vertical_signal_dph.map(|v| v / 2.0),
        ),
        (None, None) => (None, None),
    };
    MeasuredEarthRate {
        horizontal_dph,
        vertical_dph,
        scale_h: bias_scale.and_then(|b| b.scale_h),
        scale_v: bias_scale.and_then(|b| b.scale_v),
    }
}

/// The dwell σ for the closed forms' error propagation: stated, else the a-posteriori σ of the
/// least-squares fit when it has redundancy, else the RMS of the dwells' own standard errors.
fn dwell_sigma(
    dwells: &[DwellReport],
    lsq: Option<&LsqSolution>,
    stated: Option<f64>,
) -> (Option<SigmaSource>, Option<f64>) {
    if let Some(s) = stated {
        return (Some(SigmaSource::Stated), Some(s));
    }
    if let Some(s) = lsq.and_then(|l| l.residual_sigma).filter(|s| *s > 0.0) {
        return (Some(SigmaSource::LsqResiduals), Some(s));
    }
    let sig: Vec<f64> = dwells.iter().filter_map(|d| d.value_sigma_dph).collect();
    if sig.is_empty() {
        return (None, None);
    }
    let rms = (sig.iter().map(|s| s * s).sum::<f64>() / sig.len() as f64).sqrt();
    (Some(SigmaSource::DwellScatter), Some(rms))
}
