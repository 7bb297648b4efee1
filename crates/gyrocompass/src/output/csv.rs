//! CSV rendering of `process` results: one row per cycle.

use std::io::Write;

use gyrocompass_pipeline::pipeline::ProcessReport;

/// Column names of the per-cycle CSV.
pub const CYCLE_COLUMNS: [&str; 22] = [
    "series",
    "index",
    "start_s",
    "end_s",
    "complete",
    "azimuth_deg",
    "azimuth_sigma_deg",
    "latitude_deg",
    "latitude_corrected_deg",
    "latitude_sigma_deg",
    "bias_h_dph",
    "bias_v_dph",
    "scale_h",
    "scale_v",
    "k_ratio",
    "lsq_azimuth_deg",
    "lsq_azimuth_sigma_deg",
    "lsq_latitude_deg",
    "lsq_latitude_sigma_deg",
    "lsq_scale",
    "lsq_bias_dph",
    "lsq_residual_rms_dph",
];

/// Columns added after [`CYCLE_COLUMNS`] for a carousel log (its cycles are groups of turns);
/// an indexing log's CSV does not have them.
pub const CAROUSEL_COLUMNS: [&str; 10] = [
    "headline_azimuth_deg",
    "headline_azimuth_sigma_deg",
    "headline_latitude_deg",
    "carousel_revolutions",
    "carousel_mean_rate_dps",
    "carousel_samples",
    "carousel_amplitude_dph",
    "carousel_iq_azimuth_deg",
    "carousel_residual_sigma_dph",
    "carousel_sigma_source",
];

fn cell(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or(String::new(), |v| format!("{v}"))
}

/// Writes one row per cycle (empty cells for absent values).
pub fn write_cycles(report: &ProcessReport, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let carousel = report.cycles.iter().any(|c| c.carousel.is_some());
    let mut header: Vec<&str> = CYCLE_COLUMNS.to_vec();
    if carousel {
        header.extend(CAROUSEL_COLUMNS);
    }
    w.write_record(&header)?;
    for c in &report.cycles {
        let l = c.lsq.as_ref();
        let mut row = vec![
            c.series.to_string(),
            c.index.to_string(),
            format!("{}", c.start_s),
            format!("{}", c.end_s),
            c.complete.to_string(),
            cell(c.azimuth_deg),
            cell(c.azimuth_sigma_deg),
            cell(c.latitude_deg),
            cell(c.latitude_corrected_deg),
            cell(c.latitude_sigma_deg),
            cell(c.bias_h_dph),
            cell(c.bias_v_dph),
            cell(c.scale_h),
            cell(c.scale_v),
            cell(c.k_ratio),
            cell(l.map(|l| l.azimuth_deg)),
            cell(l.and_then(|l| l.azimuth_sigma_deg)),
            cell(l.and_then(|l| l.latitude_deg)),
            cell(l.and_then(|l| l.latitude_sigma_deg)),
            cell(l.and_then(|l| l.scale)),
            cell(l.map(|l| l.bias_dph)),
            cell(l.map(|l| l.residual_rms_dph)),
        ];
        if carousel {
            let k = c.carousel.as_ref();
            let h = &c.headline;
            row.extend([
                cell(h.azimuth_deg),
                cell(h.azimuth_sigma_deg),
                cell(h.latitude_corrected_deg.or(h.latitude_deg)),
                k.map_or(String::new(), |k| k.revolutions.to_string()),
                cell(k.map(|k| k.mean_rate_dps)),
                k.map_or(String::new(), |k| k.samples.to_string()),
                cell(k.and_then(|k| k.amplitude_dph)),
                cell(k.and_then(|k| k.iq_azimuth_deg)),
                cell(k.and_then(|k| k.residual_sigma_dph)),
                k.map_or(String::new(), |k| k.sigma_source.name().to_string()),
            ]);
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
