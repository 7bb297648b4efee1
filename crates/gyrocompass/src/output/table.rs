//! Plain-text tables: the per-cycle table and the campaign summary laid out like the paper's
//! results (eqs. 5–15).

use std::io::Write;

use gyrocompass_pipeline::campaign::CampaignStats;
use gyrocompass_pipeline::pipeline::ProcessReport;

use super::{opt, pm};

/// Renders one statistic of a column of the summary.
pub type StatCell = fn(&CampaignStats) -> String;

/// The rows of the campaign summary, laid out like the paper's results (eqs. 5–15): a label
/// and how to render it from one column's statistics. Shared by the text table and the HTML
/// report.
pub fn summary_rows() -> [(&'static str, StatCell); 12] {
    [
        ("cycles", |s| s.cycles.to_string()),
        ("A ± σ_A (°)", |s| {
            pm(s.azimuth_mean_deg, s.azimuth_std_deg, 3)
        }),
        ("σ_A (° secφ)", |s| opt(s.azimuth_std_secphi_deg, 3)),
        ("φ eq.3 ± σ_φ (°)", |s| {
            pm(s.latitude_mean_deg, s.latitude_std_deg, 3)
        }),
        ("Δφ eq.3 (°)", |s| opt(s.latitude_error_deg, 3)),
        ("φ eq.12 ± σ_φ (°)", |s| {
            pm(
                s.latitude_corrected_mean_deg,
                s.latitude_corrected_std_deg,
                3,
            )
        }),
        ("Δφ eq.12 (°)", |s| {
            opt(s.latitude_corrected_error_deg, 3)
        }),
        ("U0_h (°/h)", |s| {
            pm(s.bias_h_mean_dph, s.bias_h_std_dph, 2)
        }),
        ("U0_v (°/h)", |s| {
            pm(s.bias_v_mean_dph, s.bias_v_std_dph, 2)
        }),
        ("k_h", |s| pm(s.scale_h_mean, s.scale_h_std, 3)),
        ("k_v", |s| pm(s.scale_v_mean, s.scale_v_std, 3)),
        ("k = k_h/k_v", |s| pm(s.k_ratio, s.k_ratio_std, 3)),
    ]
}

/// The columns of the campaign summary: all cycles, then each series when there are several.
pub fn summary_columns(r: &ProcessReport) -> Vec<(String, &CampaignStats)> {
    let mut columns: Vec<(String, &CampaignStats)> = vec![("all".to_string(), &r.summary)];
    if r.series.len() > 1 {
        for s in &r.series {
            columns.push((format!("series {}", s.series.unwrap_or(0)), s));
        }
    }
    columns
}

/// Whether the report is of a carousel log (its cycles are groups of turns).
fn is_carousel(r: &ProcessReport) -> bool {
    r.cycles.iter().any(|c| c.carousel.is_some())
}

/// The per-group table of a carousel log: the headline least squares (or GLS), its σ and where
/// it comes from, the turns, the table rate, |g_h|, the bias and the I/Q azimuth beside it.
fn write_carousel_cycles(r: &ProcessReport, out: &mut dyn Write) -> std::io::Result<()> {
    let weighted = r.cycles.iter().any(|c| {
        c.carousel.as_ref().is_some_and(|k| {
            k.sigma_source == gyrocompass_pipeline::carousel::CarouselSigmaSource::NoiseModel
        })
    });
    writeln!(
        out,
        "Carousel groups (headline estimator: {}; {})",
        r.estimator,
        if weighted {
            "GLS of bins of the turns and the dwells, σ from the noise model"
        } else {
            "σ from batch means over the turns when there are ≥ 3, else from the residuals"
        }
    )?;
    let row = |out: &mut dyn Write, cells: [&str; 13]| {
        let [a, b, c, d, e, f, g, h, i, j, k, l, m] = cells;
        writeln!(
            out,
            "{a:>6} {b:>5} {c:>4} {d:>12} {e:>9} {f:>5} {g:>9} {h:>8} {i:>5} {j:>8} {k:>9} {l:>10} {m:>12}"
        )
    };
    row(
        out,
        [
            "series",
            "group",
            "ok",
            "A (°)",
            "σA (°)",
            "σ by",
            "φ (°)",
            "σφ (°)",
            "turns",
            "°/s",
            "|g_h| °/h",
            "b (°/h)",
            "A I/Q (°)",
        ],
    )?;
    for c in &r.cycles {
        let h = &c.headline;
        let Some(k) = &c.carousel else {
            continue;
        };
        row(
            out,
            [
                &c.series.to_string(),
                &c.index.to_string(),
                if c.complete { "yes" } else { "no" },
                &opt(h.azimuth_deg, 3),
                &opt(h.azimuth_sigma_deg, 4),
                match k.sigma_source {
                    gyrocompass_pipeline::carousel::CarouselSigmaSource::BatchMeans => "batch",
                    gyrocompass_pipeline::carousel::CarouselSigmaSource::Residuals => "resid",
                    gyrocompass_pipeline::carousel::CarouselSigmaSource::NoiseModel => "noise",
                },
                &opt(h.latitude_corrected_deg.or(h.latitude_deg), 3),
                &opt(h.latitude_sigma_deg, 3),
                &k.revolutions.to_string(),
                &format!("{:.3}", k.mean_rate_dps),
                &opt(k.amplitude_dph, 3),
                &opt(k.bias_dph, 3),
                &opt(k.iq_azimuth_deg, 3),
            ],
        )?;
    }
    Ok(())
}

/// Writes the per-cycle table, the campaign summary and the input account.
pub fn write_process(r: &ProcessReport, out: &mut dyn Write) -> std::io::Result<()> {
    if is_carousel(r) {
        return write_carousel(r, out);
    }
    writeln!(out, "Cycles (headline estimator: {})", r.estimator)?;
    if let Some([x, y]) = r.channels.as_deref() {
        writeln!(
            out,
            "two gyros: A is the 1/σ²-weighted mean of {x} and {y} (its axis level, 90° clockwise), φ is {x}'s; each gyro's numbers are in the JSON's cycles[].channels"
        )?;
    }
    writeln!(
        out,
        "{:>6} {:>5} {:>4} {:>12} {:>8} {:>9} {:>9} {:>8} {:>9} {:>9} {:>7} {:>7}",
        "series",
        "cycle",
        "ok",
        "A (°)",
        "σA (°)",
        "φ eq3 (°)",
        "φ eq12",
        "σφ (°)",
        "U0h (°/h)",
        "U0v (°/h)",
        "k_h",
        "k_v"
    )?;
    for c in &r.cycles {
        let h = &c.headline;
        writeln!(
            out,
            "{:>6} {:>5} {:>4} {:>12} {:>8} {:>9} {:>9} {:>8} {:>9} {:>9} {:>7} {:>7}",
            c.series,
            c.index,
            if c.complete { "yes" } else { "no" },
            opt(h.azimuth_deg, 3),
            opt(h.azimuth_sigma_deg, 3),
            opt(h.latitude_deg, 3),
            opt(h.latitude_corrected_deg, 3),
            opt(h.latitude_sigma_deg, 3),
            opt(c.bias_h_dph, 2),
            opt(c.bias_v_dph, 2),
            opt(c.scale_h, 3),
            opt(c.scale_v, 3),
        )?;
    }
    for note in dash_notes(r) {
        writeln!(out, "{note}")?;
    }
    writeln!(out)?;
    write_summary_and_input(r, &summary_rows(), out)
}

/// A carousel log's report: the groups, the summary rows that apply (no eq. 10 or eq. 12: the
/// closed forms need an indexing table) and the input account.
fn write_carousel(r: &ProcessReport, out: &mut dyn Write) -> std::io::Result<()> {
    write_carousel_cycles(r, out)?;
    writeln!(out)?;
    let rows: Vec<(&'static str, StatCell)> = vec![
        ("cycles", |s| s.cycles.to_string()),
        ("A ± σ_A (°)", |s| {
            pm(s.azimuth_mean_deg, s.azimuth_std_deg, 3)
        }),
        ("σ_A (° secφ)", |s| opt(s.azimuth_std_secphi_deg, 3)),
        ("φ ± σ_φ (°)", |s| {
            pm(
                s.latitude_corrected_mean_deg.or(s.latitude_mean_deg),
                s.latitude_corrected_std_deg.or(s.latitude_std_deg),
                3,
            )
        }),
    ];
    write_summary_and_input(r, &rows, out)
}

/// The campaign summary with `rows`, then the input account and the warnings.
fn write_summary_and_input(
    r: &ProcessReport,
    rows: &[(&'static str, StatCell)],
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let columns = summary_columns(r);
    writeln!(
        out,
        "Campaign summary ({} cycles; estimator {})",
        r.summary.cycles, r.estimator
    )?;
    write!(out, "{:<20}", "")?;
    for (name, _) in &columns {
        write!(out, " {name:>18}")?;
    }
    writeln!(out)?;
    for (label, f) in rows {
        write!(out, "{label:<20}")?;
        for (_, s) in &columns {
            write!(out, " {:>18}", f(s))?;
        }
        writeln!(out)?;
    }
    writeln!(out)?;
    let i = &r.input;
    writeln!(
        out,
        "Input: {} file(s), {} rows, {} skipped, segmentation {}, sample rate {} Hz",
        i.files.len(),
        i.rows_read,
        i.rows_skipped,
        i.segmentation,
        opt(i.sample_rate_hz, 3)
    )?;
    let turning: u64 = i.files.iter().filter_map(|f| f.rows_turning).sum();
    if i.files.iter().any(|f| f.rows_turning.is_some()) {
        writeln!(out, "  {turning} turning row(s)")?;
    }
    for (reason, n) in &i.skipped.reasons {
        writeln!(out, "  skipped {n} row(s): {reason}")?;
    }
    for m in &i.skipped.first {
        writeln!(out, "    {m}")?;
    }
    for m in &i.dwells_rejected {
        writeln!(out, "  dwell rejected: {m}")?;
    }
    if i.dwells_rejected_count > i.dwells_rejected.len() {
        writeln!(
            out,
            "  … {} more dwell(s) rejected ({} in all)",
            i.dwells_rejected_count - i.dwells_rejected.len(),
            i.dwells_rejected_count
        )?;
    }
    for w in &r.warnings {
        writeln!(out, "warning: {w}")?;
    }
    for c in &r.cycles {
        for w in &c.warnings {
            writeln!(out, "warning: series {} cycle {}: {w}", c.series, c.index)?;
        }
    }
    Ok(())
}

/// Footnotes that say why whole columns are "–": the options they need were not given.
pub fn dash_notes(r: &ProcessReport) -> Vec<&'static str> {
    let o = &r.input.options;
    let mut notes = Vec::new();
    if o.latitude_deg.is_none() {
        notes.push(
            "– U0h, U0v, k_h, k_v and Δφ: eq. 10 and the latitude error need the site latitude \
             (--latitude DEG)",
        );
    }
    if o.k_ratio.is_none() {
        notes.push(
            "– φ eq12: eq. 12 needs the scale ratio k_h/k_v (--k-ratio K or --calibration FILE)",
        );
    }
    notes
}
