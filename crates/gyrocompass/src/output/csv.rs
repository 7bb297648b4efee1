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

fn cell(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or(String::new(), |v| format!("{v}"))
}

/// Writes one row per cycle (empty cells for absent values).
pub fn write_cycles(report: &ProcessReport, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(CYCLE_COLUMNS)?;
    for c in &report.cycles {
        let l = c.lsq.as_ref();
        w.write_record([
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
        ])?;
    }
    w.flush()?;
    Ok(())
}
