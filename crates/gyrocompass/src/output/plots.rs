//! The plots of a processing run, built from its report and (for the time-series and dwell
//! plots) a second read of the logs over the line ranges of the few cycles plotted: the pipeline
//! itself never holds a whole log.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::Args;
use gyrocompass_core::geometry::is_vertical_deg;
use gyrocompass_core::math::wrap_180_deg;
use gyrocompass_core::tilt::STANDARD_GRAVITY_MPS2;
use gyrocompass_io::log::LogReader;
use gyrocompass_pipeline::campaign::CampaignStats;
use gyrocompass_pipeline::cycle::CycleReport;
use gyrocompass_pipeline::dwell::DwellReport;
use gyrocompass_pipeline::pipeline::{ProcessOptions, ProcessReport};
use gyrocompass_pipeline::source::TiltColumns;
use gyrocompass_pipeline::tilt::CycleTilt;
use gyrocompass_plot::{
    AngleBins, CampaignChart, CampaignPoint, CampaignSet, CarouselPlot, CycleSeries, DwellDetail,
    DwellSpan, Plot, Reference, SeriesBand, Sinusoid, TiltChart, TiltDwell,
};

/// Options of the plots of a run.
#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// Cycles drawn as time series and dwell details (the first of each series first, then in
    /// order); their samples are re-read from the logs.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub plot_cycles: usize,
}

/// What a plot shows, for grouping in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum PlotGroup {
    /// Per-cycle quantities over the campaign.
    Campaign,
    /// The tilt sensor's measured sensing-axis directions (logs with tilt columns only).
    Tilt,
    /// A cycle as a time series.
    Cycle,
    /// One dwell in detail.
    Dwell,
}

/// A plot with a file stem and a caption.
#[derive(Debug, Clone)]
pub struct NamedPlot {
    /// File name without extension (ASCII, no separators), e.g. `cycle-s1-c1`.
    pub stem: String,
    /// Human caption.
    pub caption: String,
    /// Group in the report.
    pub group: PlotGroup,
    /// The figure.
    pub plot: Plot,
}

/// Every plot of a run: the campaign charts, the measured tilt when the log has tilt columns,
/// then a time series and the dwell details of each of the first `plot_cycles` cycles.
///
/// # Errors
/// A log that cannot be re-read (moved or changed since it was processed).
pub fn run_plots(
    report: &ProcessReport,
    logs: &[PathBuf],
    options: &ProcessOptions,
    args: &PlotArgs,
) -> anyhow::Result<Vec<NamedPlot>> {
    let mut plots = campaign_plots(report, options);
    plots.extend(tilt_plot(report, options));
    let chosen = choose_cycles(report, args.plot_cycles);
    plots.extend(carousel_plots(report, logs, options, &chosen)?);
    let samples = reread_cycles(report, logs, options, &chosen)?;
    for (ci, samples) in chosen.iter().zip(samples) {
        let c = &report.cycles[*ci];
        let name = format!("series {}, cycle {}", c.series, c.index);
        let stem = format!("s{}-c{}", c.series, c.index);
        let series = cycle_series(c, &samples, options.dwell.preaverage_s);
        let labels = series.display_labels();
        let mut details = Vec::new();
        for (d, label) in c.dwells.iter().zip(&labels) {
            // Times from the dwell's first sample, as the paper's Figs. 4-5.
            let inside: Vec<(f64, f64)> = samples
                .iter()
                .filter(|(t, _)| *t >= d.start_s && *t <= d.end_s)
                .map(|&(t, v)| (t - d.start_s, v))
                .collect();
            details.push(NamedPlot {
                stem: format!("dwell-{stem}-{:02}-{}", d.step, ascii(&d.label)),
                caption: format!("{label}, {name}: raw and pre-averaged"),
                group: PlotGroup::Dwell,
                plot: Plot::Dwell(DwellDetail {
                    title: format!("{label} — {name}"),
                    samples: inside,
                    preaverage_s: options.dwell.preaverage_s,
                    time_label: "time from dwell start (s)".to_string(),
                    value_dph: d.value_dph,
                    raw_std_dph: d.raw_std_dph,
                    reduced_std_dph: d.reduced_std_dph,
                }),
            });
        }
        plots.push(NamedPlot {
            stem: format!("cycle-{stem}"),
            caption: format!("{name}: rate against time, dwells shaded, values as levels"),
            group: PlotGroup::Cycle,
            plot: Plot::Cycle(series),
        });
        plots.extend(details);
    }
    Ok(plots)
}

/// A label reduced to ASCII letters, digits and `-` for file names.
fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

/// The cycles to draw: the first of each series, then the others in order, at most `n`.
fn choose_cycles(report: &ProcessReport, n: usize) -> Vec<usize> {
    let mut first: Vec<usize> = Vec::new();
    let mut rest: Vec<usize> = Vec::new();
    let mut seen = Vec::new();
    for (i, c) in report.cycles.iter().enumerate() {
        if seen.contains(&c.series) {
            rest.push(i);
        } else {
            seen.push(c.series);
            first.push(i);
        }
    }
    let mut chosen: Vec<usize> = first.into_iter().chain(rest).take(n).collect();
    chosen.sort_unstable();
    chosen
}

/// The file (index into `logs`) that a cycle's series came from.
fn file_of(report: &ProcessReport, c: &CycleReport) -> Option<usize> {
    report
        .input
        .files
        .iter()
        .position(|f| f.series.contains(&c.series))
}

/// Re-reads the logs for the line ranges of the chosen cycles (moves included), stopping at
/// the last line needed in each file.
fn reread_cycles(
    report: &ProcessReport,
    logs: &[PathBuf],
    options: &ProcessOptions,
    chosen: &[usize],
) -> anyhow::Result<Vec<Vec<(f64, f64)>>> {
    let mut out = vec![Vec::new(); chosen.len()];
    let mut by_file: BTreeMap<usize, Vec<(usize, u64, u64)>> = BTreeMap::new();
    for (k, &ci) in chosen.iter().enumerate() {
        let c = &report.cycles[ci];
        let (Some(file), Some(lo), Some(hi)) = (
            file_of(report, c),
            c.dwells.iter().map(|d| d.lines[0]).min(),
            c.dwells.iter().map(|d| d.lines[1]).max(),
        ) else {
            continue;
        };
        by_file.entry(file).or_default().push((k, lo, hi));
    }
    for (file, ranges) in by_file {
        let Some(path) = logs.get(file) else { continue };
        let last = ranges.iter().map(|r| r.2).max().unwrap_or(0);
        let mut reader = LogReader::open(path, &options.cyclogram.log_labels(), &options.log)?;
        while let Some(s) = reader.next_sample()? {
            if s.line > last {
                break;
            }
            for &(k, lo, hi) in &ranges {
                if (lo..=hi).contains(&s.line) {
                    out[k].push((s.time_s, s.rate_dph));
                }
            }
        }
    }
    Ok(out)
}

/// Angle bins of a carousel figure: 5° each, 72 around the turn.
const CAROUSEL_BINS: usize = 72;

/// For a carousel log, each chosen group's rate against the table angle, binned, with the
/// fitted sinusoid (offset = the group's bias, I/Q of its demodulation) and its maximum at
/// θ = −A. The turning rows are re-read from the group's start to its end: θ from the angle
/// column unwrapped, or from the declared rate from the group's first row (a whole turn after
/// the block's start, so the phase is the rotation's `start_deg`).
fn carousel_plots(
    report: &ProcessReport,
    logs: &[PathBuf],
    options: &ProcessOptions,
    chosen: &[usize],
) -> anyhow::Result<Vec<NamedPlot>> {
    let (Some(rotation), Some(rot)) = (
        options.cyclogram.rotation(),
        options.cyclogram.rotation_index(),
    ) else {
        return Ok(Vec::new());
    };
    let mut plots = Vec::new();
    for &ci in chosen {
        let c = &report.cycles[ci];
        let (Some(k), Some(file)) = (c.carousel.as_ref(), file_of(report, c)) else {
            continue;
        };
        let (Some(i), Some(q), Some(path)) = (k.iq_i_dph, k.iq_q_dph, logs.get(file)) else {
            continue;
        };
        let mut bins = AngleBins::new(CAROUSEL_BINS)?;
        let mut reader = LogReader::open(path, &options.cyclogram.log_labels(), &options.log)?;
        while let Some(s) = reader.next_sample()? {
            if s.time_s > c.end_s {
                break;
            }
            let turning = s.position == Some(rot) || !reader.layout().has_position;
            if s.time_s < c.start_s || !turning {
                continue;
            }
            let theta = s
                .table_azimuth_deg
                .unwrap_or(rotation.start_deg + k.mean_rate_dps * (s.time_s - c.start_s));
            bins.push(theta, s.rate_dph);
        }
        let fit = Sinusoid::from_iq(k.bias_dph.unwrap_or(0.0), i, q);
        let name = format!("series {}, group {}", c.series, c.index);
        plots.push(NamedPlot {
            stem: format!("carousel-s{}-c{}", c.series, c.index),
            caption: format!(
                "{name}: rate against table angle over {} turns, 5° bins, with the fitted sinusoid",
                k.revolutions
            ),
            group: PlotGroup::Cycle,
            plot: Plot::Carousel(CarouselPlot {
                title: format!("Rate against table angle — {name}"),
                bins: bins.bins(),
                bin_width_deg: 360.0 / CAROUSEL_BINS as f64,
                fit,
            }),
        });
    }
    Ok(plots)
}

/// A cycle's time series figure, times from the cycle's first sample (as the paper's Fig. 3).
fn cycle_series(c: &CycleReport, samples: &[(f64, f64)], preaverage_s: f64) -> CycleSeries {
    let t0 = samples.first().map_or(c.start_s, |s| s.0.min(c.start_s));
    CycleSeries {
        title: format!(
            "Series {}, cycle {} (starts at t = {} s)",
            c.series, c.index, t0
        ),
        samples: samples.iter().map(|&(t, v)| (t - t0, v)).collect(),
        time_label: "time from cycle start (s)".to_string(),
        dwells: c
            .dwells
            .iter()
            .map(|d| DwellSpan {
                label: d.label.clone(),
                start_s: d.start_s - t0,
                end_s: d.end_s - t0,
                value_dph: d.value_dph,
                repeat: d.repeat,
                vertical: is_vertical_deg(d.elevation_deg),
            })
            .collect(),
        preaverage_s,
    }
}

/// `v` moved by whole turns to within ±180° of `centre`.
fn unwrap_deg(v: f64, centre: f64) -> f64 {
    centre + (v - centre + 180.0).rem_euclid(360.0) - 180.0
}

/// Per-cycle values of one quantity, a σ per cycle, and the per-series statistics.
struct Quantity {
    name: &'static str,
    value: fn(&CycleReport) -> Option<f64>,
    sigma: fn(&CycleReport) -> Option<f64>,
    stats: fn(&CampaignStats) -> (Option<f64>, Option<f64>),
}

fn no_sigma(_: &CycleReport) -> Option<f64> {
    None
}

/// One chart of several quantities; `None` when none of them has a finite value.
fn chart(
    report: &ProcessReport,
    title: &str,
    y_label: &str,
    quantities: &[Quantity],
    centre: Option<f64>,
    references: Vec<Reference>,
) -> Option<CampaignChart> {
    let fix = |v: f64| centre.map_or(v, |m| unwrap_deg(v, m));
    let sets: Vec<CampaignSet> = quantities
        .iter()
        .map(|q| CampaignSet {
            name: q.name.to_string(),
            points: report
                .cycles
                .iter()
                .enumerate()
                .filter_map(|(i, c)| {
                    Some(CampaignPoint {
                        cycle: i + 1,
                        series: c.series,
                        value: fix((q.value)(c)?),
                        sigma: (q.sigma)(c),
                    })
                })
                .collect(),
            bands: report
                .series
                .iter()
                .filter_map(|s| {
                    let series = s.series?;
                    let (mean, std) = (q.stats)(s);
                    let orders = report
                        .cycles
                        .iter()
                        .enumerate()
                        .filter(|(_, c)| c.series == series)
                        .map(|(i, _)| i + 1);
                    let cycles = (orders.clone().min()?, orders.max()?);
                    Some(SeriesBand {
                        series,
                        cycles,
                        mean: fix(mean?),
                        std,
                    })
                })
                .collect(),
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    if sets.is_empty() {
        return None;
    }
    Some(CampaignChart {
        title: title.to_string(),
        y_label: y_label.to_string(),
        sets,
        references,
    })
}

/// The campaign charts: azimuth, latitude (eq. 3 and eq. 12), bias and scale (h vs v).
fn campaign_plots(report: &ProcessReport, options: &ProcessOptions) -> Vec<NamedPlot> {
    let mut out = Vec::new();
    let mut push = |stem: &str, caption: &str, chart: Option<CampaignChart>| {
        if let Some(chart) = chart {
            out.push(NamedPlot {
                stem: stem.to_string(),
                caption: caption.to_string(),
                group: PlotGroup::Campaign,
                plot: Plot::Campaign(chart),
            });
        }
    };
    let mean_a = report.summary.azimuth_mean_deg;
    push(
        "campaign-azimuth",
        "Azimuth per cycle (eq. 2) with 1σ, series means ± 1σ, campaign mean",
        chart(
            report,
            &format!("Azimuth per cycle ({} estimator)", report.estimator),
            "azimuth A (°)",
            &[Quantity {
                name: "A",
                value: |c| c.headline.azimuth_deg,
                sigma: |c| c.headline.azimuth_sigma_deg,
                stats: |s| (s.azimuth_mean_deg, s.azimuth_std_deg),
            }],
            mean_a,
            mean_a
                .map(|m| Reference {
                    label: format!("campaign mean {m:.3}°"),
                    value: m,
                })
                .into_iter()
                .collect(),
        ),
    );
    let corrected = report
        .cycles
        .iter()
        .any(|c| c.headline.latitude_corrected_deg.is_some());
    let mut lat = vec![Quantity {
        name: "φ eq. 3",
        value: |c| c.headline.latitude_deg,
        sigma: no_sigma,
        stats: |s| (s.latitude_mean_deg, s.latitude_std_deg),
    }];
    if corrected {
        lat.push(Quantity {
            name: "φ eq. 12",
            value: |c| c.headline.latitude_corrected_deg,
            sigma: |c| c.headline.latitude_sigma_deg,
            stats: |s| (s.latitude_corrected_mean_deg, s.latitude_corrected_std_deg),
        });
    } else {
        lat[0].sigma = |c| c.headline.latitude_sigma_deg;
    }
    push(
        "campaign-latitude",
        "Latitude per cycle: eq. 3 and, with a scale ratio, eq. 12",
        chart(
            report,
            "Latitude per cycle",
            "latitude φ (°)",
            &lat,
            None,
            options
                .estimate
                .latitude_deg
                .map(|l| Reference {
                    label: format!("known latitude {l}°"),
                    value: l,
                })
                .into_iter()
                .collect(),
        ),
    );
    push(
        "campaign-bias",
        "Bias per cycle (eq. 10), horizontal and vertical",
        chart(
            report,
            "Bias per cycle (eq. 10)",
            "bias U0 (°/h)",
            &[
                Quantity {
                    name: "U0_h",
                    value: |c| c.bias_h_dph,
                    sigma: |c| c.bias_h_sigma_dph,
                    stats: |s| (s.bias_h_mean_dph, s.bias_h_std_dph),
                },
                Quantity {
                    name: "U0_v",
                    value: |c| c.bias_v_dph,
                    sigma: |c| c.bias_v_sigma_dph,
                    stats: |s| (s.bias_v_mean_dph, s.bias_v_std_dph),
                },
            ],
            None,
            Vec::new(),
        ),
    );
    push(
        "campaign-scale",
        "Scale factor per cycle (eq. 10), horizontal and vertical",
        chart(
            report,
            "Scale factor per cycle (eq. 10)",
            "scale factor k (1)",
            &[
                Quantity {
                    name: "k_h",
                    value: |c| c.scale_h,
                    sigma: no_sigma,
                    stats: |s| (s.scale_h_mean, s.scale_h_std),
                },
                Quantity {
                    name: "k_v",
                    value: |c| c.scale_v,
                    sigma: no_sigma,
                    stats: |s| (s.scale_v_mean, s.scale_v_std),
                },
            ],
            None,
            Vec::new(),
        ),
    );
    out
}

/// The measured sensing-axis direction of every dwell of the cycles whose tilt was measured,
/// over the campaign (`None` without tilt columns, or when no cycle's tilt could be used).
fn tilt_plot(report: &ProcessReport, options: &ProcessOptions) -> Option<NamedPlot> {
    let measured: Vec<(usize, &CycleReport, &CycleTilt)> = report
        .cycles
        .iter()
        .enumerate()
        .filter_map(|(i, c)| Some((i + 1, c, c.tilt.as_ref()?)))
        .collect();
    // Files of one campaign may carry different sensors: the texts then name neither.
    let first = measured.first()?.2.source;
    let source = measured
        .iter()
        .all(|m| m.2.source == first)
        .then_some(first);
    let mut dwells = Vec::new();
    for &(cycle, c, t) in &measured {
        dwells.extend(c.dwells.iter().filter_map(|d| tilt_dwell(cycle, d, t)));
    }
    if dwells.is_empty() {
        return None;
    }
    let cyclogram = &options.cyclogram;
    let positions = cyclogram
        .labels()
        .iter()
        .zip(cyclogram.positions())
        .map(|(label, p)| {
            if is_vertical_deg(p.elevation_deg) {
                let way = if p.elevation_deg > 0.0 { "up" } else { "down" };
                format!("{label} ({way})")
            } else {
                format!("{label} (θ = {}°)", p.theta_deg)
            }
        })
        .collect();
    let (sensor, measured_by, fitted_by, detail) = match source {
        Some(TiltColumns::Accel) => (
            "accelerometers",
            "along accelerometer",
            "cycle's tilt fit",
            ": filled, a horizontal dwell's along accelerometer less the cycle's fitted bias (its \
             indexing error in elevation included); open, the cycle's fitted tilt plane at the \
             dwell with its 1σ",
        ),
        Some(TiltColumns::Inclinometer) => (
            "inclinometer",
            "inclinometer",
            "",
            ", from each dwell's own inclinometer frame",
        ),
        None => (
            "tilt sensors",
            "tilt sensor",
            "cycle's tilt fit",
            ": filled, each dwell's own reading; open, the accelerometer cycles' fitted tilt \
             plane at the dwell with its 1σ",
        ),
    };
    Some(NamedPlot {
        stem: "tilt-elevation".to_string(),
        caption: format!(
            "Each dwell's sensing-axis elevation as the {sensor} measured it, less its nominal \
             (zero on a level table){detail}; below, the horizontal dwells' level azimuth offset"
        ),
        group: PlotGroup::Tilt,
        plot: Plot::Tilt(TiltChart {
            title: format!("Measured sensing-axis elevation per dwell ({sensor})"),
            measured_by: measured_by.to_string(),
            fitted_by: fitted_by.to_string(),
            positions,
            slots: cyclogram.steps().len(),
            dwells,
        }),
    })
}

/// One dwell's measured direction against its nominal one (`None` without readings).
///
/// With accelerometers a horizontal dwell's own elevation is its along reading less the cycle's
/// fitted bias (docs/method.md §7.1), and its `level_elevation_deg` is the cycle's fitted tilt
/// plane at the dwell, whose 1σ follows from the fit's: σ² = (σ_x cos θ)² + (σ_y sin θ)² for a
/// horizontal axis (elevation ≈ −τ_x cos θ − τ_y sin θ), (τ_x σ_x)² + (τ_y σ_y)² over |τ|² for
/// a vertical one (90° − |elevation| ≈ |τ|). With an inclinometer `level_elevation_deg` is the
/// dwell's own frame.
fn tilt_dwell(cycle: usize, d: &DwellReport, t: &CycleTilt) -> Option<TiltDwell> {
    let m = d.tilt.as_ref()?;
    let level = m.level_elevation_deg.map(|e| e - d.elevation_deg);
    let vertical = is_vertical_deg(d.elevation_deg);
    let (measured, fitted, sigma) = match t.source {
        TiltColumns::Accel => {
            let own = match (vertical, m.accel_along_mps2, t.accel_bias_along_mps2) {
                (false, Some(a), Some(b)) => {
                    Some(((a - b) / STANDARD_GRAVITY_MPS2).asin().to_degrees() - d.elevation_deg)
                }
                _ => None,
            };
            let sigma = match (t.tilt_x_sigma_deg, t.tilt_y_sigma_deg) {
                (Some(sx), Some(sy)) if vertical => {
                    let tau = t.tilt_x_deg.hypot(t.tilt_y_deg);
                    (tau > 0.0).then(|| (t.tilt_x_deg * sx).hypot(t.tilt_y_deg * sy) / tau)
                }
                (Some(sx), Some(sy)) => {
                    let th = d.theta_deg.to_radians();
                    Some((sx * th.cos()).hypot(sy * th.sin()))
                }
                _ => None,
            };
            (own, level, sigma)
        }
        TiltColumns::Inclinometer => (level, None, None),
    };
    let azimuth = (!vertical)
        .then(|| m.level_theta_deg.map(|l| wrap_180_deg(l - d.theta_deg)))
        .flatten();
    Some(TiltDwell {
        cycle,
        slot: d.step.saturating_sub(1),
        position: d.position,
        measured_offset_deg: measured,
        fitted_offset_deg: fitted,
        fitted_sigma_deg: sigma,
        azimuth_offset_deg: azimuth,
    })
}

/// Output formats of plot files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotFormat {
    /// SVG only.
    Svg,
    /// PNG only.
    Png,
    /// Both.
    Both,
}

/// Writes every plot to `dir` (created if needed) as `<stem>.svg` and/or `<stem>.png`; returns
/// the files written.
///
/// # Errors
/// A figure with nothing to draw, or a file that cannot be written.
pub fn write_plots(
    plots: &[NamedPlot],
    dir: &Path,
    format: PlotFormat,
) -> anyhow::Result<Vec<PathBuf>> {
    use anyhow::Context;
    std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    let mut written = Vec::new();
    for p in plots {
        if matches!(format, PlotFormat::Svg | PlotFormat::Both) {
            let path = dir.join(format!("{}.svg", p.stem));
            let svg = gyrocompass_plot::svg(&p.plot).with_context(|| p.stem.clone())?;
            std::fs::write(&path, svg).with_context(|| format!("{}", path.display()))?;
            written.push(path);
        }
        if matches!(format, PlotFormat::Png | PlotFormat::Both) {
            let path = dir.join(format!("{}.png", p.stem));
            let png = gyrocompass_plot::png(&p.plot).with_context(|| p.stem.clone())?;
            std::fs::write(&path, png).with_context(|| format!("{}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuths_unwrap_around_the_mean() {
        assert!((unwrap_deg(359.0, 1.0) - -1.0).abs() < 1e-12);
        assert!((unwrap_deg(2.0, 359.0) - 362.0).abs() < 1e-12);
        assert!((unwrap_deg(19.0, 18.0) - 19.0).abs() < 1e-12);
    }

    /// A two-cycle paper-cyclogram log at 1 Hz with accelerometer columns, written from a table
    /// tilted by (τ_x, τ_y) = (0.2°, −0.3°); the U1 repeats' along readings carry indexing
    /// errors +δ and −δ (U1′, U1″... U1 +δ, U1′ −δ, U1″ 0), which cancel in the cycle's fit, so
    /// the fit is exact and each dwell's own reading shows its δ.
    fn accel_log(dir: &Path) -> PathBuf {
        use std::fmt::Write as _;
        let g = STANDARD_GRAVITY_MPS2;
        let (tx, ty) = (0.2_f64.to_radians(), (-0.3_f64).to_radians());
        let (x, y) = (-tx.sin(), -ty.sin());
        let (bias_along, bias_cross) = (0.004, -0.007);
        let omega = gyrocompass_core::earth::earth_rate_dph();
        let (a, phi) = (30_f64.to_radians(), 50_f64.to_radians());
        // (label, θ°, elevation°, δ)
        let steps = [
            ("U1", 0.0, 0.0, DELTA),
            ("U2", 90.0, 0.0, 0.0),
            ("U3", 180.0, 0.0, 0.0),
            ("U4", 270.0, 0.0, 0.0),
            ("U1", 0.0, 0.0, -DELTA),
            ("U5", 0.0, 90.0, 0.0),
            ("U6", 0.0, -90.0, 0.0),
            ("U1", 0.0, 0.0, 0.0),
        ];
        let mut text = String::from("time_s,rate_dph,position,accel_along_mps2,accel_cross_mps2\n");
        let mut t = 0.0;
        for _cycle in 0..2 {
            for &(label, theta, el, delta) in &steps {
                let (th, e) = (f64::to_radians(theta), f64::to_radians(el));
                let rate =
                    2.0 + omega * (phi.cos() * e.cos() * (a + th).cos() + phi.sin() * e.sin());
                let (along, cross) = if el == 0.0 {
                    let dz = x * th.cos() + y * th.sin() + f64::to_radians(delta);
                    (
                        bias_along + g * dz,
                        bias_cross + g * (-x * th.sin() + y * th.cos()),
                    )
                } else {
                    (bias_along + g * e.sin(), bias_cross)
                };
                for _ in 0..120 {
                    let _ = writeln!(text, "{t},{rate},{label},{along},{cross}");
                    t += 1.0;
                }
                for _ in 0..10 {
                    let _ = writeln!(text, "{t},0,,0,0");
                    t += 1.0;
                }
            }
        }
        let path = dir.join("tilt.csv");
        std::fs::write(&path, text).expect("write the log");
        path
    }

    /// The indexing error in elevation of U1 and U1′, degrees.
    const DELTA: f64 = 0.01;

    fn options(extra: &[&str]) -> ProcessOptions {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            pipeline: crate::cmd::pipeline_args::PipelineArgs,
        }
        let mut args = vec!["test", "unused.csv"];
        args.extend_from_slice(extra);
        <Cli as clap::Parser>::try_parse_from(args)
            .expect("arguments")
            .pipeline
            .to_options()
            .expect("options")
    }

    #[test]
    fn the_tilt_plot_shows_each_dwell_as_measured_and_as_fitted() {
        let dir = tempfile::tempdir().expect("tempdir");
        let log = accel_log(dir.path());
        let options = options(&["--latitude", "50"]);
        let report = gyrocompass_io::process::process_paths(&[log], &options).expect("processed");
        let plot = tilt_plot(&report, &options).expect("a tilt plot");
        assert_eq!(
            (plot.stem.as_str(), plot.group),
            ("tilt-elevation", PlotGroup::Tilt)
        );
        let Plot::Tilt(chart) = plot.plot else {
            panic!("not a tilt chart")
        };
        assert_eq!(chart.slots, 8);
        assert_eq!(chart.positions[0], "U1 (θ = 0°)");
        assert_eq!(chart.positions[4], "U5 (up)");
        assert_eq!(chart.dwells.len(), 16);
        let (tx, ty) = (0.2_f64, -0.3_f64);
        for (i, d) in chart.dwells.iter().enumerate() {
            assert_eq!((d.cycle, d.slot), (1 + i / 8, i % 8), "dwell {i}");
            let theta = [0.0, 90.0, 180.0, 270.0, 0.0, 0.0, 0.0, 0.0][d.slot];
            let th = f64::to_radians(theta);
            let plane = -(tx * th.cos() + ty * th.sin());
            let fitted = d.fitted_offset_deg.expect("fitted");
            if d.slot == 5 || d.slot == 6 {
                // A vertical axis leans by |τ| from the vertical, towards level.
                let lean = tx.hypot(ty);
                let sign = if d.slot == 5 { -1.0 } else { 1.0 };
                assert!((fitted - sign * lean).abs() < 1e-4, "{i}: {fitted}");
                assert_eq!(d.measured_offset_deg, None);
                assert_eq!(d.azimuth_offset_deg, None);
                assert!(d.fitted_sigma_deg.is_some_and(|s| s > 0.0));
                continue;
            }
            // The fitted plane to second order in τ; each dwell's own reading with its δ.
            assert!((fitted - plane).abs() < 2e-5, "{i}: {fitted} vs {plane}");
            let delta = [DELTA, 0.0, 0.0, 0.0, -DELTA, 0.0, 0.0, 0.0][d.slot];
            let expected = (-(tx.to_radians().sin()) * th.cos()
                - (ty.to_radians().sin()) * th.sin()
                + f64::to_radians(delta))
            .asin()
            .to_degrees();
            let measured = d.measured_offset_deg.expect("measured");
            assert!(
                (measured - expected).abs() < 1e-9,
                "{i}: {measured} vs {expected}"
            );
            assert!((measured - fitted - delta).abs() < 2e-5, "{i}");
            // The level frame's x is in the vertical plane of the table's x, so U1 and U3 keep
            // their table angle; U2 and U4 move by the second-order τ_x τ_y (≈ 4″).
            let az = d.azimuth_offset_deg.expect("azimuth");
            if theta % 180.0 == 0.0 {
                assert!(az.abs() < 1e-12, "{i}: {az}");
            } else {
                assert!(az.abs() > 1e-4 && az.abs() < 2e-3, "{i}: {az}");
            }
        }
        // The residuals are the ±δ: the σ of the plane at θ = 0 is the fit's σ of τ_x.
        let c = report.cycles[0].tilt.as_ref().expect("tilt");
        let sx = c.tilt_x_sigma_deg.expect("σ_x");
        assert!(sx > 0.0);
        assert!((chart.dwells[0].fitted_sigma_deg.unwrap() - sx).abs() < 1e-15);
        let sy = c.tilt_y_sigma_deg.expect("σ_y");
        assert!((chart.dwells[1].fitted_sigma_deg.unwrap() - sy).abs() < 1e-12);
        gyrocompass_plot::svg(&chart).expect("drawn");
    }

    #[test]
    fn a_log_without_tilt_columns_has_no_tilt_plot() {
        let log = repo_example();
        let options = options(&[]);
        let report = gyrocompass_io::process::process_paths(&[log], &options).expect("processed");
        assert!(tilt_plot(&report, &options).is_none());
        assert!(campaign_plots(&report, &options)
            .iter()
            .all(|p| p.group == PlotGroup::Campaign));
    }

    fn repo_example() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/paper-campaign.csv")
    }

    #[test]
    fn labels_become_file_safe() {
        assert_eq!(ascii("U1′/x"), "U1--x");
    }
}
