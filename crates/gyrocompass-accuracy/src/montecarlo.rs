//! Monte Carlo of whole cycles: every run is one cycle of full time series from the
//! simulator (`gyrocompass_sim::simulate` into a [`Sink`]), fed into the same
//! [`Session`] as `process`'s logs (segmented by their labels, dwells reduced as `process` reduces them), and
//! solved by every estimator.
//!
//! Run i uses the seed [`run_seed`]`(seed, i)`, so each run's streams are its own and the result
//! is the same for any number of threads; rayon spreads the runs over the cores.

use gyrocompass_core::estimate::Observation;
use gyrocompass_pipeline::dwell::{DwellOptions, DwellReport};
use gyrocompass_pipeline::pipeline::ProcessOptions;
use gyrocompass_pipeline::session::{Event, PositionKind, Session, SourceEnd, SourceInfo};
use gyrocompass_pipeline::source::{LogLayout, Sample};
use gyrocompass_pipeline::{Cyclogram, InputError};
use gyrocompass_sim::{Model, Row, SimError, Sink};
use rayon::prelude::*;
use serde::Serialize;

use crate::estimators::{self, Estimator};
use crate::gls::Gls;
use crate::predict::Prediction;
use crate::process_gls::GlsEstimator;
use crate::AccuracyError;
use gyrocompass_pipeline::estimator::CycleEstimator;

/// What to simulate and how to solve it.
#[derive(Debug, Clone)]
pub struct Config {
    /// The simulator model (its campaign is replaced by one power-on of one cycle per run).
    pub model: Model,
    /// The cyclogram.
    pub cyclogram: Cyclogram,
    /// Number of runs (cycles).
    pub runs: u64,
    /// Base seed.
    pub seed: u64,
    /// Estimators to run.
    pub estimators: Vec<Estimator>,
    /// The dwell reduction, as in `process`.
    pub dwell: DwellOptions,
    /// The GLS estimator of the schedule (needed for `gls` on an indexing cyclogram).
    pub gls: Option<Gls>,
    /// The GLS of a carousel's `gls` (needed for it): its noise model and bins; each run's
    /// group is solved by it through the session, as `process --estimator gls --noise` does.
    pub carousel_gls: Option<GlsEstimator>,
    /// With a model that has a tilt sensor: the estimators' tilt correction takes the site's
    /// latitude as known (as `process --latitude` does) instead of the vertical dwells' rate.
    pub known_latitude: bool,
}

/// The seed of run `index`: SplitMix64 of the base seed and the index, so that neighbouring
/// runs have unrelated streams.
pub fn run_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The source name of a simulated cycle in messages.
const SIMULATED: &str = "<simulated>";

/// The options of the session that reduces a simulated cycle: labels, the given dwell
/// reduction, no series gap, not lenient.
pub fn session_options(cyclogram: &Cyclogram, dwell: &DwellOptions) -> ProcessOptions {
    ProcessOptions::labelled(cyclogram.clone(), *dwell)
}

/// Feeds the simulator's rows into a session as the samples of one labelled source, and keeps
/// the reduced dwells as observations.
struct SessionSink<'a> {
    session: Session<'a>,
    cyclogram: &'a Cyclogram,
    events: Vec<Event>,
    observations: Vec<Observation>,
    /// The reduced dwells themselves, kept when the model has a tilt sensor.
    dwells: Option<Vec<DwellReport>>,
    error: Option<InputError>,
    line: u64,
    /// Address and length of the last label seen, and its position.
    last_label: Option<((usize, usize), usize)>,
}

impl SessionSink<'_> {
    /// Keeps the observations of the dwells reduced so far; stops the simulation on an error.
    fn take(&mut self, result: Result<(), InputError>) -> Result<(), SimError> {
        for event in self.events.drain(..) {
            if let Event::DwellReduced(d) = event {
                self.observations.push(Observation {
                    axis: self.cyclogram.positions()[d.position].axis(),
                    time_s: d.mid_time_s(),
                    value_dph: d.value_dph,
                    sigma_dph: None,
                });
                if let Some(dwells) = self.dwells.as_mut() {
                    dwells.push(d);
                }
            }
        }
        result.map_err(|e| {
            let reason = e.to_string();
            self.error = Some(e);
            SimError::ModelInvalid {
                path: SIMULATED.into(),
                field: "dwells".into(),
                reason,
            }
        })
    }
}

impl Sink for SessionSink<'_> {
    fn begin_power_on(&mut self, _power_on: u32) -> Result<(), SimError> {
        let info = SourceInfo {
            name: SIMULATED.into(),
            layout: LogLayout::labelled(),
            position: PositionKind::Sequence,
        };
        let r = self.session.begin_source(info, &mut self.events);
        self.take(r)
    }

    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        self.line += 1;
        // The simulator hands out the cyclogram's own label strings: the same address means
        // the same label, which saves a lookup per row.
        let position = row.label.map(|label| {
            let key = (label.as_ptr() as usize, label.len());
            match self.last_label {
                Some((k, p)) if k == key => p,
                _ => {
                    let p = self.cyclogram.position_of(label).unwrap_or(0);
                    self.last_label = Some((key, p));
                    p
                }
            }
        });
        let sample = Sample {
            line: self.line,
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            position,
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: None,
            temperature_c: None,
            tilt: row.tilt,
        };
        let r = self.session.push(&sample, &mut self.events);
        if self.events.is_empty() && r.is_ok() {
            return Ok(());
        }
        self.take(r)
    }

    fn end_power_on(&mut self) -> Result<(), SimError> {
        let r = self
            .session
            .end_source(SourceEnd::default(), &mut self.events);
        self.take(r)
    }

    /// An indexing cycle's session reads the labelled rows' rates only (a carousel's reads its
    /// turning rows too).
    fn reads_move_rates(&self) -> bool {
        self.cyclogram.is_carousel()
    }
}

/// Simulates and reduces one cycle; returns its observations in cyclogram order.
///
/// # Errors
/// [`AccuracyError::Sim`] or [`AccuracyError::Input`] from the simulator or the reduction.
pub fn simulate_cycle(
    model: &Model,
    cyclogram: &Cyclogram,
    seed: u64,
    dwell: &DwellOptions,
) -> Result<Vec<Observation>, AccuracyError> {
    simulate_cycle_with(model, &session_options(cyclogram, dwell), seed)
}

/// [`simulate_cycle`] with the session's options made once ([`session_options`]).
///
/// # Errors
/// As [`simulate_cycle`].
pub fn simulate_cycle_with(
    model: &Model,
    options: &ProcessOptions,
    seed: u64,
) -> Result<Vec<Observation>, AccuracyError> {
    simulate_dwells(model, options, seed).map(|(obs, _)| obs)
}

/// [`simulate_cycle_with`] that also returns the reduced dwells when the model has a tilt
/// sensor (their tilt means level the observations, [`levelled`]).
///
/// # Errors
/// As [`simulate_cycle`].
pub fn simulate_dwells(
    model: &Model,
    options: &ProcessOptions,
    seed: u64,
) -> Result<(Vec<Observation>, Option<Vec<DwellReport>>), AccuracyError> {
    let mut sink = SessionSink {
        session: Session::new(options).dwells_only(),
        cyclogram: &options.cyclogram,
        events: Vec::new(),
        observations: Vec::with_capacity(options.cyclogram.steps().len()),
        dwells: model
            .tilt_sensor
            .is_some()
            .then(|| Vec::with_capacity(options.cyclogram.steps().len())),
        error: None,
        line: 0,
        last_label: None,
    };
    match gyrocompass_sim::simulate(model, &options.cyclogram, seed, &mut sink) {
        Ok(_) => Ok((sink.observations, sink.dwells)),
        Err(e) => Err(match sink.error.take() {
            Some(input) => input.into(),
            None => e.into(),
        }),
    }
}

/// The observations of a simulated cycle levelled with its tilt sensor's dwell means, as
/// `process` levels a log's (`gyrocompass_pipeline::tilt::measure`); the latitude is the known
/// one when given, else the vertical dwells' rate with κ = 1.
///
/// # Errors
/// [`AccuracyError::Degenerate`] when the tilt does not level the cycle.
pub fn levelled(
    obs: &[Observation],
    dwells: &[DwellReport],
    cyclogram: &Cyclogram,
    latitude_deg: Option<f64>,
) -> Result<Vec<Observation>, AccuracyError> {
    match gyrocompass_pipeline::tilt::measure(dwells, obs, cyclogram, latitude_deg, 1.0) {
        None => Ok(obs.to_vec()),
        Some(Ok(t)) => Ok(t.levelled),
        Some(Err(e)) => Err(AccuracyError::Degenerate(format!("tilt: {e}"))),
    }
}

/// Errors of one run: azimuth and latitude, radians (`None` when the estimator failed).
type RunErrors = Vec<Option<(f64, Option<f64>)>>;

/// Statistics of one estimator's errors (`estimators[]` of the JSON), degrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimatorStats {
    /// Estimator name.
    pub name: &'static str,
    /// Runs in which the estimator gave a result.
    pub runs_ok: u64,
    /// Mean azimuth error.
    pub azimuth_error_mean_deg: f64,
    /// Standard deviation of the azimuth error.
    pub azimuth_error_std_deg: f64,
    /// Sampling 1σ of that standard deviation, σ/√(2(n − 1)).
    pub azimuth_error_std_sigma_deg: f64,
    /// RMS of the azimuth error (mean and scatter together).
    pub azimuth_error_rms_deg: f64,
    /// Median of |azimuth error|.
    pub azimuth_error_q50_deg: f64,
    /// 95 % quantile of |azimuth error|.
    pub azimuth_error_q95_deg: f64,
    /// Largest |azimuth error|.
    pub azimuth_error_max_deg: f64,
    /// Mean latitude error (eq. 3, against the model's latitude).
    pub latitude_error_mean_deg: Option<f64>,
    /// Standard deviation of the latitude error.
    pub latitude_error_std_deg: Option<f64>,
    /// Median of |latitude error|.
    pub latitude_error_q50_deg: Option<f64>,
    /// 95 % quantile of |latitude error|.
    pub latitude_error_q95_deg: Option<f64>,
    /// Largest |latitude error|.
    pub latitude_error_max_deg: Option<f64>,
    /// The analytic prediction of σ_A ([`McResult::join_prediction`]).
    pub predicted_azimuth_sigma_deg: Option<f64>,
    /// The analytic prediction of σ_φ ([`McResult::join_prediction`]).
    pub predicted_latitude_sigma_deg: Option<f64>,
}

/// The result of a Monte Carlo.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McResult {
    /// Runs simulated.
    pub runs: u64,
    /// Base seed.
    pub seed: u64,
    /// Per estimator.
    pub estimators: Vec<EstimatorStats>,
}

impl McResult {
    /// Sets each estimator's predicted σ_A and σ_φ from the analytic prediction of the same
    /// schedule, matched by name; an estimator the prediction does not hold keeps `None`.
    pub fn join_prediction(&mut self, prediction: &Prediction) {
        for e in &mut self.estimators {
            if let Some(p) = prediction.estimators.iter().find(|p| p.name == e.name) {
                e.predicted_azimuth_sigma_deg = p.azimuth_sigma_deg;
                e.predicted_latitude_sigma_deg = p.latitude_sigma_deg;
            }
        }
    }
}

/// Most runs of one Monte Carlo: the errors of every run are kept for the quantiles (about
/// 0.2 kB a run), and at a few thousand cycles per second a million runs take minutes.
pub const MAX_RUNS: u64 = 1_000_000;

/// The model of one run: one power-on of one cycle, after checking the number of runs.
fn one_cycle_model(config: &Config) -> Result<Model, AccuracyError> {
    if config.runs < 2 {
        return Err(AccuracyError::invalid("runs", "needs at least 2 runs"));
    }
    if config.runs > MAX_RUNS {
        return Err(AccuracyError::invalid(
            "runs",
            &format!("{} runs are more than the limit of {MAX_RUNS}", config.runs),
        ));
    }
    let mut model = config.model.clone();
    model.campaign.power_ons = 1;
    model.campaign.cycles_per_power_on = 1;
    model.campaign.cycles_per_run = 1;
    // Moves are integrated at the internal rate only for the rows of the move itself, which no
    // dwell uses and which draw no random numbers: one sub-step per row leaves every dwell row
    // bit for bit the same (tested) and makes a cycle several times cheaper. (A carousel's
    // spin-up is such a move too: its rows carry no label.)
    model.output.internal_rate_hz = model.output.rate_hz;
    model.validate("model")?;
    Ok(model)
}

/// Runs the Monte Carlo; `progress` is called once per finished run (from any thread). A
/// carousel cyclogram goes to [`run_carousel`].
///
/// # Errors
/// [`AccuracyError::Invalid`] for zero runs, the first simulation or reduction error otherwise.
pub fn run(config: &Config, progress: &(dyn Fn() + Sync)) -> Result<McResult, AccuracyError> {
    if config.cyclogram.is_carousel() {
        return run_carousel(config, progress);
    }
    let model = one_cycle_model(config)?;
    let roles = estimators::paper_dwells(&config.cyclogram);
    let options = session_options(&config.cyclogram, &config.dwell);
    let az_true = model.site.azimuth_deg.to_radians();
    let lat_true = model.site.latitude_deg.to_radians();
    let per_run: Vec<RunErrors> = (0..config.runs)
        .into_par_iter()
        .map(|i| {
            let (obs, dwells) = simulate_dwells(&model, &options, run_seed(config.seed, i))?;
            progress();
            if obs.len() != config.cyclogram.steps().len() {
                return Ok(vec![None; config.estimators.len()]);
            }
            // With a tilt sensor every estimator solves the levelled cycle (GLS rebuilt for
            // its level axes); without one the path is the nominal one, unchanged.
            let tilted = match &dwells {
                None => None,
                Some(d) => {
                    let lat = config.known_latitude.then_some(model.site.latitude_deg);
                    let lev = levelled(&obs, d, &config.cyclogram, lat)?;
                    let axes: Vec<_> = lev.iter().map(|o| o.axis).collect();
                    let gls = config.gls.as_ref().and_then(|g| g.for_axes(&axes).ok());
                    Some((lev, gls))
                }
            };
            Ok(config
                .estimators
                .iter()
                .map(|&k| {
                    match &tilted {
                        None => estimators::estimate(k, &obs, &roles, config.gls.as_ref()),
                        Some((lev, gls)) => {
                            estimators::estimate_levelled(k, lev, &roles, gls.as_ref())
                        }
                    }
                    .map(|a| {
                        (
                            estimators::azimuth_error_rad(a.azimuth_rad, az_true),
                            a.latitude_rad.map(|p| p - lat_true),
                        )
                    })
                })
                .collect())
        })
        .collect::<Result<_, AccuracyError>>()?;
    Ok(summarise(config, per_run))
}

/// Records a simulated carousel cycle's rows as the samples a log of them gives (labels among
/// the cyclogram's log labels, the rotation's `ROT` included; the encoder's θ and the elevation).
struct RowRecorder {
    labels: Vec<String>,
    samples: Vec<Sample>,
}

impl Sink for RowRecorder {
    fn begin_power_on(&mut self, _power_on: u32) -> Result<(), SimError> {
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        let position = row
            .label
            .and_then(|label| self.labels.iter().position(|l| l == label));
        self.samples.push(Sample {
            line: self.samples.len() as u64 + 1,
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            position,
            table_azimuth_deg: Some(row.table_azimuth_deg),
            table_elevation_deg: Some(row.table_elevation_deg),
            run: None,
            temperature_c: None,
            tilt: row.tilt,
        });
        Ok(())
    }

    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

/// The first group's headline azimuth and latitude of `samples` through a session with
/// `options` (and `estimator` as its headline when given), radians (`None` when the group could
/// not be solved).
fn carousel_headline(
    samples: &[Sample],
    options: &ProcessOptions,
    estimator: Option<&dyn CycleEstimator>,
) -> Result<Option<(f64, Option<f64>)>, AccuracyError> {
    let mut session = Session::new(options);
    if let Some(e) = estimator {
        session = session.with_estimator(e);
    }
    let mut events = Vec::new();
    let mut layout = LogLayout::labelled();
    layout.has_table_angles = true;
    session.begin_source(
        SourceInfo {
            name: SIMULATED.into(),
            layout,
            position: PositionKind::Sequence,
        },
        &mut events,
    )?;
    for sample in samples {
        session.push(sample, &mut events)?;
        events.clear();
    }
    let report = session.finish()?;
    Ok(report.cycles.first().and_then(|c| {
        c.headline
            .azimuth_deg
            .map(|a| (a.to_radians(), c.headline.latitude_deg.map(f64::to_radians)))
    }))
}

/// Monte Carlo of a carousel cyclogram: each run simulates one carousel cycle (spin-up, the
/// turns, the static steps), records its rows, and solves them once per estimator through the
/// same [`Session`] as `process` (docs/method.md §6.7): the `lsq-*` estimators, and `gls` with
/// [`Config::carousel_gls`] as `process --estimator gls --noise` does; the errors are against the
/// model's site, as for indexing. `paper` does not apply.
///
/// # Errors
/// [`AccuracyError::Invalid`] for a bad number of runs, `paper`, or `gls` without a noise
/// model; the first simulation or processing error otherwise.
pub fn run_carousel(
    config: &Config,
    progress: &(dyn Fn() + Sync),
) -> Result<McResult, AccuracyError> {
    let model = one_cycle_model(config)?;
    let gls = config.carousel_gls.as_ref();
    let options: Vec<(ProcessOptions, Option<&dyn CycleEstimator>)> = config
        .estimators
        .iter()
        .map(|&kind| {
            let mut o = session_options(&config.cyclogram, &config.dwell);
            o.estimate.estimator = kind;
            match kind {
                Estimator::Lsq(m) => {
                    o.estimate.bias_model = m;
                    Ok((o, None))
                }
                Estimator::Gls => match gls {
                    Some(g) => Ok((o, Some(g as &dyn CycleEstimator))),
                    None => Err(AccuracyError::invalid(
                        "estimators",
                        "gls of a carousel needs a noise model",
                    )),
                },
                Estimator::Paper => Err(AccuracyError::invalid(
                    "estimators",
                    "a carousel is solved by the least-squares estimators (lsq-*) and gls, not paper",
                )),
            }
        })
        .collect::<Result<_, _>>()?;
    let az_true = model.site.azimuth_deg.to_radians();
    let lat_true = model.site.latitude_deg.to_radians();
    let labels = config.cyclogram.log_labels();
    let per_run: Vec<RunErrors> = (0..config.runs)
        .into_par_iter()
        .map(|i| {
            let mut recorder = RowRecorder {
                labels: labels.clone(),
                samples: Vec::new(),
            };
            gyrocompass_sim::simulate(
                &model,
                &config.cyclogram,
                run_seed(config.seed, i),
                &mut recorder,
            )?;
            progress();
            options
                .iter()
                .map(|(o, e)| {
                    Ok(carousel_headline(&recorder.samples, o, *e)?.map(|(a, p)| {
                        (
                            estimators::azimuth_error_rad(a, az_true),
                            p.map(|p| p - lat_true),
                        )
                    }))
                })
                .collect::<Result<Vec<_>, AccuracyError>>()
        })
        .collect::<Result<_, AccuracyError>>()?;
    Ok(summarise(config, per_run))
}

/// The statistics of every estimator over the runs' errors.
fn summarise(config: &Config, per_run: Vec<RunErrors>) -> McResult {
    let estimators = config
        .estimators
        .iter()
        .enumerate()
        .map(|(e, &kind)| {
            let az: Vec<f64> = per_run
                .iter()
                .filter_map(|r| r[e].map(|x| x.0.to_degrees()))
                .collect();
            let lat: Vec<f64> = per_run
                .iter()
                .filter_map(|r| r[e].and_then(|x| x.1).map(f64::to_degrees))
                .collect();
            stats(kind.name(), &az, &lat)
        })
        .collect();
    McResult {
        runs: config.runs,
        seed: config.seed,
        estimators,
    }
}

/// Mean, sample standard deviation, RMS and quantiles of |x| (q50, q95 by the nearest rank,
/// max) of `x`; zeros and `None` for an empty sample.
pub struct Summary {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Root mean square.
    pub rms: f64,
    /// Median of |x|.
    pub q50: f64,
    /// 95 % quantile of |x|.
    pub q95: f64,
    /// Largest |x|.
    pub max: f64,
}

impl Summary {
    /// The summary of `x` (`None` with fewer than two values).
    pub fn of(x: &[f64]) -> Option<Self> {
        let n = x.len();
        if n < 2 {
            return None;
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        let mut abs: Vec<f64> = x.iter().map(|v| v.abs()).collect();
        abs.sort_unstable_by(f64::total_cmp);
        let q = |p: f64| abs[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Some(Self {
            mean,
            std: var.sqrt(),
            rms,
            q50: q(0.5),
            q95: q(0.95),
            max: abs[n - 1],
        })
    }
}

fn stats(name: &'static str, az: &[f64], lat: &[f64]) -> EstimatorStats {
    let a = Summary::of(az);
    let l = Summary::of(lat);
    let n = az.len() as f64;
    let get = |f: fn(&Summary) -> f64| a.as_ref().map_or(f64::NAN, f);
    EstimatorStats {
        name,
        runs_ok: az.len() as u64,
        azimuth_error_mean_deg: get(|s| s.mean),
        azimuth_error_std_deg: get(|s| s.std),
        azimuth_error_std_sigma_deg: get(|s| s.std) / (2.0 * (n - 1.0)).max(1.0).sqrt(),
        azimuth_error_rms_deg: get(|s| s.rms),
        azimuth_error_q50_deg: get(|s| s.q50),
        azimuth_error_q95_deg: get(|s| s.q95),
        azimuth_error_max_deg: get(|s| s.max),
        latitude_error_mean_deg: l.as_ref().map(|s| s.mean),
        latitude_error_std_deg: l.as_ref().map(|s| s.std),
        latitude_error_q50_deg: l.as_ref().map(|s| s.q50),
        latitude_error_q95_deg: l.as_ref().map(|s| s.q95),
        latitude_error_max_deg: l.as_ref().map(|s| s.max),
        predicted_azimuth_sigma_deg: None,
        predicted_latitude_sigma_deg: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predictions_join_by_estimator_name() {
        let stats = |name| stats(name, &[0.1, -0.1], &[]);
        let mut result = McResult {
            runs: 10,
            seed: 1,
            estimators: vec![stats("paper"), stats("gls")],
        };
        let predicted = |name, sigma| crate::predict::EstimatorPrediction {
            name,
            azimuth_sigma_deg: Some(sigma),
            azimuth_sigma_secphi_deg: None,
            latitude_sigma_deg: Some(2.0 * sigma),
            azimuth_sigma_over_crlb: None,
        };
        let prediction = Prediction {
            estimators: vec![predicted("lsq-linear", 0.3), predicted("paper", 0.5)],
            crlb: crate::predict::Bound {
                bias_model: "const-hv",
                azimuth_sigma_deg: 0.1,
                azimuth_sigma_secphi_deg: 0.1,
                latitude_sigma_deg: None,
            },
            dwell_sigma_dph: Vec::new(),
            measurement_s: 0.0,
            cycle_s: 0.0,
        };
        result.join_prediction(&prediction);
        let paper = &result.estimators[0];
        assert_eq!(paper.predicted_azimuth_sigma_deg, Some(0.5));
        assert_eq!(paper.predicted_latitude_sigma_deg, Some(1.0));
        assert_eq!(result.estimators[1].predicted_azimuth_sigma_deg, None);
    }

    #[test]
    fn quantiles_by_nearest_rank() {
        let x: Vec<f64> = (1..=20).map(|v| -(v as f64)).collect();
        let s = Summary::of(&x).unwrap();
        assert_eq!(s.q50, 10.0);
        assert_eq!(s.q95, 19.0);
        assert_eq!(s.max, 20.0);
        assert_eq!(s.mean, -10.5);
    }

    #[test]
    fn move_integration_rate_does_not_touch_the_dwells() {
        let mut m = gyrocompass_sim::preset::cvg43_paper();
        m.campaign.power_ons = 1;
        m.campaign.cycles_per_power_on = 1;
        let c = Cyclogram::paper();
        let d = DwellOptions::default();
        let fine = simulate_cycle(&m, &c, 5, &d).unwrap();
        m.output.internal_rate_hz = m.output.rate_hz;
        let coarse = simulate_cycle(&m, &c, 5, &d).unwrap();
        assert_eq!(fine.len(), 8);
        assert_eq!(fine, coarse);
    }

    #[test]
    fn run_seeds_differ() {
        assert_ne!(run_seed(1, 0), run_seed(1, 1));
        assert_ne!(run_seed(1, 0), run_seed(2, 0));
    }
}
