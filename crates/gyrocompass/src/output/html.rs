//! The self-contained HTML report: one file, inline CSS and SVG, no script and no external
//! reference. Every text that comes from the input (file names, labels, messages, options) is
//! escaped.

use std::fmt::Write as _;
use std::io::Read;
use std::path::Path;

use anyhow::Context;
use gyrocompass_pipeline::pipeline::ProcessReport;
use sha2::{Digest, Sha256};

use super::plots::{NamedPlot, PlotGroup};
use super::table::{dash_notes, summary_columns, summary_rows};
use super::{opt, utc_now_rfc3339};

/// Where a report came from.
#[derive(Debug, Clone)]
pub struct Provenance {
    /// Input files: (path as given, size in bytes, SHA-256 in hex).
    pub files: Vec<(String, u64, String)>,
    /// Version of gyrocompass.
    pub version: String,
    /// Generation time, RFC 3339 UTC.
    pub generated: String,
    /// The command line.
    pub command_line: String,
}

impl Provenance {
    /// Hashes the input files and records the version, time and command line.
    ///
    /// # Errors
    /// A file that cannot be read.
    pub fn collect(paths: &[impl AsRef<Path>]) -> anyhow::Result<Self> {
        let files = paths
            .iter()
            .map(|p| {
                let p = p.as_ref();
                let (bytes, hash) = sha256_file(p).with_context(|| format!("{}", p.display()))?;
                Ok((p.display().to_string(), bytes, hash))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            files,
            version: env!("CARGO_PKG_VERSION").to_string(),
            generated: utc_now_rfc3339(),
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
        })
    }
}

/// Size and SHA-256 (lower-case hex) of a file, read in blocks.
pub fn sha256_file(path: &Path) -> std::io::Result<(u64, String)> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut total = 0u64;
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        total += n as u64;
        hasher.update(&buf[..n]);
    }
    let digest = hasher.finalize();
    let mut hex = String::with_capacity(64);
    for b in digest {
        let _ = write!(hex, "{b:02x}");
    }
    Ok((total, hex))
}

/// Escapes text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The report's style sheet: readable on a laptop, printable (A4, no page break inside a plot
/// or a table row).
const CSS: &str = r#"
:root { --ink: #1d1d1f; --muted: #5f6368; --rule: #d0d4da; --head: #f3f5f8; --accent: #0072b2; --warn: #8a4b00; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #fff; font: 15px/1.45 system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; }
header, main { max-width: 1180px; margin: 0 auto; padding: 0 24px; }
header { padding-top: 20px; border-bottom: 2px solid var(--accent); }
h1 { font-size: 1.6em; margin: 0 0 4px; }
h2 { font-size: 1.25em; margin: 28px 0 10px; border-bottom: 1px solid var(--rule); padding-bottom: 4px; }
h3 { font-size: 1.05em; margin: 18px 0 8px; }
.sub { color: var(--muted); margin: 0 0 12px; }
nav { margin: 8px 0 12px; }
nav a { color: var(--accent); margin-right: 14px; text-decoration: none; }
table { border-collapse: collapse; margin: 8px 0 16px; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid var(--rule); padding: 3px 8px; }
th { background: var(--head); text-align: left; font-weight: 600; }
td.n { text-align: right; white-space: nowrap; }
.scroll { overflow-x: auto; }
figure.plot { margin: 12px 0 22px; }
figure.plot svg { display: block; width: 100%; max-width: 1100px; height: auto; border: 1px solid var(--rule); }
figure.campaign svg { max-width: 900px; }
figure.small svg { max-width: 700px; }
figcaption { color: var(--muted); font-size: 0.92em; margin-top: 4px; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(460px, 1fr)); gap: 0 18px; }
.warn { color: var(--warn); }
.note { color: var(--muted); font-size: 0.9em; margin: 2px 0; }
table.cycles { font-size: 0.86em; }
table.cycles th, table.cycles td { padding: 2px 4px; }
table.cycles th { white-space: normal; vertical-align: bottom; }
code, pre { font-family: "DejaVu Sans Mono", ui-monospace, monospace; font-size: 0.88em; }
pre { background: var(--head); padding: 8px 10px; overflow-x: auto; white-space: pre-wrap; word-break: break-all; }
.hash { word-break: break-all; }
footer { color: var(--muted); font-size: 0.85em; margin: 30px 0; }
@media print {
  @page { size: A4; margin: 14mm; }
  body { font-size: 10pt; }
  header, main { max-width: none; padding: 0; }
  nav { display: none; }
  h2, h3 { break-after: avoid; }
  figure.plot, tr { break-inside: avoid; }
  figure.plot svg, figure.campaign svg, figure.small svg { max-width: 100%; border: none; }
  .grid { grid-template-columns: 1fr 1fr; gap: 0 6mm; }
  .scroll { overflow: visible; }
}
"#;

/// Renders the report.
///
/// # Errors
/// Only if the options cannot be serialised (they always can).
pub fn render(r: &ProcessReport, plots: &[NamedPlot], prov: &Provenance) -> anyhow::Result<String> {
    let mut h = String::new();
    let files: Vec<&str> = prov.files.iter().map(|f| f.0.as_str()).collect();
    let title = format!("gyrocompass report — {}", files.join(", "));
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<header>\n\
         <h1>gyrocompass report</h1>\n<p class=\"sub\">{} · {} cycles in {} series · estimator \
         <code>{}</code> · generated {}</p>\n<nav><a href=\"#summary\">Summary</a>\
         <a href=\"#cycles\">Cycles</a><a href=\"#plots\">Plots</a>\
         <a href=\"#warnings\">Warnings</a><a href=\"#provenance\">Provenance</a></nav>\n\
         </header>\n<main>\n",
        escape(&title),
        escape(&files.join(", ")),
        r.cycles.len(),
        r.series.len(),
        escape(r.estimator),
        escape(&prov.generated),
    );
    summary(&mut h, r);
    cycles(&mut h, r);
    plot_sections(&mut h, plots);
    warnings(&mut h, r);
    provenance(&mut h, r, prov)?;
    let _ = write!(
        h,
        "<footer>gyrocompass {} — azimuth by eq. 2, latitude by eq. 3 and eq. 12, bias and \
         scale by eq. 10 of Zamorskyi, Holovach, Strokach (2022).</footer>\n</main>\n</body>\n</html>\n",
        escape(&prov.version)
    );
    Ok(h)
}

fn summary(h: &mut String, r: &ProcessReport) {
    let columns = summary_columns(r);
    let _ = write!(
        h,
        "<section id=\"summary\">\n<h2>Campaign summary</h2>\n<p>{} cycles, {} complete; \
         headline estimator <code>{}</code>. Laid out like the paper's results (eqs. 5–15).</p>\n\
         <div class=\"scroll\"><table class=\"summary\">\n<thead><tr><th>quantity</th>",
        r.summary.cycles,
        r.summary.complete_cycles,
        escape(r.estimator)
    );
    for (name, s) in &columns {
        let source = s
            .source
            .as_deref()
            .map_or(String::new(), |src| format!(" title=\"{}\"", escape(src)));
        let _ = write!(h, "<th{source}>{}</th>", escape(name));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for (label, cell) in summary_rows() {
        let _ = write!(h, "<tr><th>{}</th>", escape(label));
        for (_, s) in &columns {
            let _ = write!(h, "<td class=\"n\">{}</td>", escape(&cell(s)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table></div>\n");
    if r.series.len() > 1 {
        h.push_str("<p>Series: ");
        let names: Vec<String> = r
            .series
            .iter()
            .map(|s| {
                format!(
                    "{} = <code>{}</code>",
                    s.series.unwrap_or(0),
                    escape(s.source.as_deref().unwrap_or("?"))
                )
            })
            .collect();
        h.push_str(&names.join("; "));
        h.push_str("</p>\n");
    }
    h.push_str("</section>\n");
}

fn cycles(h: &mut String, r: &ProcessReport) {
    h.push_str(
        "<section id=\"cycles\">\n<h2>Cycles</h2>\n<div class=\"scroll\"><table class=\"cycles\">\n\
         <thead><tr><th>series</th><th>cycle</th><th>complete</th><th>start (s)</th>\
         <th>A (°)</th><th>σ_A (°)</th><th>φ eq.3 (°)</th><th>φ eq.12 (°)</th><th>σ_φ (°)</th>\
         <th>U0_h (°/h)</th><th>U0_v (°/h)</th><th>k_h</th><th>k_v</th><th>k_h/k_v</th>\
         <th>LSQ A (°)</th><th>LSQ residual rms (°/h)</th></tr></thead>\n<tbody>\n",
    );
    for c in &r.cycles {
        let hd = &c.headline;
        let l = c.lsq.as_ref();
        let cells = [
            opt(hd.azimuth_deg, 3),
            opt(hd.azimuth_sigma_deg, 3),
            opt(hd.latitude_deg, 3),
            opt(hd.latitude_corrected_deg, 3),
            opt(hd.latitude_sigma_deg, 3),
            opt(c.bias_h_dph, 2),
            opt(c.bias_v_dph, 2),
            opt(c.scale_h, 3),
            opt(c.scale_v, 3),
            opt(c.k_ratio, 3),
            opt(l.map(|l| l.azimuth_deg), 3),
            opt(l.map(|l| l.residual_rms_dph), 3),
        ];
        let _ = write!(
            h,
            "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td class=\"n\">{:.1}</td>",
            c.series,
            c.index,
            if c.complete {
                "yes".to_string()
            } else {
                format!("no (missing {})", escape(&c.missing.join(" ")))
            },
            c.start_s
        );
        for cell in cells {
            let _ = write!(h, "<td class=\"n\">{}</td>", escape(&cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table></div>\n");
    for note in dash_notes(r) {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(note));
    }
    h.push_str("</section>\n");
}

fn plot_sections(h: &mut String, plots: &[NamedPlot]) {
    h.push_str("<section id=\"plots\">\n<h2>Plots</h2>\n");
    let groups = [
        (PlotGroup::Campaign, "Campaign", false),
        (PlotGroup::Tilt, "Measured tilt", false),
        (PlotGroup::Cycle, "Cycles as time series", false),
        (PlotGroup::Dwell, "Dwells in detail", true),
    ];
    for (group, heading, grid) in groups {
        let members: Vec<&NamedPlot> = plots.iter().filter(|p| p.group == group).collect();
        if members.is_empty() {
            continue;
        }
        let _ = writeln!(h, "<h3>{heading}</h3>");
        if grid {
            h.push_str("<div class=\"grid\">\n");
        }
        for p in members {
            // A figure that cannot be drawn (nothing finite in it) is said in its place: the
            // rest of the report is still worth having.
            let svg = match gyrocompass_plot::svg(&p.plot) {
                Ok(svg) => svg,
                Err(e) => format!(
                    "<p class=\"warn\">not drawn: {}</p>\n",
                    escape(&e.to_string())
                ),
            };
            // Campaign charts at their design width (900 px), so their text reads 1:1.
            let class = match group {
                PlotGroup::Cycle => "plot",
                PlotGroup::Campaign | PlotGroup::Tilt => "plot campaign",
                PlotGroup::Dwell => "plot small",
            };
            let _ = write!(
                h,
                "<figure class=\"{class}\" id=\"plot-{stem}\" data-plot=\"{stem}\">\n{svg}\
                 <figcaption>{}</figcaption>\n</figure>\n",
                escape(&p.caption),
                stem = escape(&p.stem),
            );
        }
        if grid {
            h.push_str("</div>\n");
        }
    }
    h.push_str("</section>\n");
}

fn warnings(h: &mut String, r: &ProcessReport) {
    h.push_str("<section id=\"warnings\">\n<h2>Warnings and skipped rows</h2>\n");
    let mut items: Vec<String> = r.warnings.iter().map(|w| escape(w)).collect();
    for c in &r.cycles {
        for w in &c.warnings {
            items.push(format!(
                "series {} cycle {}: {}",
                c.series,
                c.index,
                escape(&w.to_string())
            ));
        }
    }
    if items.is_empty() {
        h.push_str("<p>No warnings.</p>\n");
    } else {
        h.push_str("<ul class=\"warn\">\n");
        for i in items {
            let _ = writeln!(h, "<li>{i}</li>");
        }
        h.push_str("</ul>\n");
    }
    let i = &r.input;
    let _ = writeln!(
        h,
        "<p>{} rows read, {} skipped (lenient mode: {}), {} dwell(s) rejected.</p>",
        i.rows_read,
        i.rows_skipped,
        if i.options.lenient { "on" } else { "off" },
        i.dwells_rejected_count
    );
    if !i.skipped.reasons.is_empty() {
        h.push_str("<table><thead><tr><th>skip reason</th><th>rows</th></tr></thead><tbody>\n");
        for (reason, n) in &i.skipped.reasons {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{n}</td></tr>",
                escape(reason)
            );
        }
        h.push_str("</tbody></table>\n");
    }
    if !i.skipped.first.is_empty() {
        h.push_str("<p>First skipped rows:</p>\n<ul>\n");
        for m in &i.skipped.first {
            let _ = writeln!(h, "<li><code>{}</code></li>", escape(m));
        }
        h.push_str("</ul>\n");
    }
    if !i.dwells_rejected.is_empty() {
        if i.dwells_rejected_count > i.dwells_rejected.len() {
            let _ = writeln!(
                h,
                "<p>Rejected dwells (the first {} of {}):</p>\n<ul>",
                i.dwells_rejected.len(),
                i.dwells_rejected_count
            );
        } else {
            h.push_str("<p>Rejected dwells:</p>\n<ul>\n");
        }
        for m in &i.dwells_rejected {
            let _ = writeln!(h, "<li><code>{}</code></li>", escape(m));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("</section>\n");
}

fn provenance(h: &mut String, r: &ProcessReport, prov: &Provenance) -> anyhow::Result<()> {
    h.push_str(
        "<section id=\"provenance\">\n<h2>Provenance</h2>\n<div class=\"scroll\"><table>\n\
         <thead><tr><th>input file</th><th>bytes</th><th>SHA-256</th><th>rows</th>\
         <th>in dwells</th><th>outside dwells</th><th>settle cut</th><th>skipped</th>\
         <th>segmentation</th><th>sample interval (s)</th><th>series</th></tr></thead>\n<tbody>\n",
    );
    for (k, (path, bytes, hash)) in prov.files.iter().enumerate() {
        let f = r.input.files.get(k);
        let n = |v: Option<u64>| v.map_or("–".to_string(), |v| v.to_string());
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td class=\"n\">{bytes}</td><td class=\"hash\"><code>{hash}</code></td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            escape(path),
            n(f.map(|f| f.rows)),
            n(f.map(|f| f.rows_in_dwells)),
            n(f.map(|f| f.rows_outside_dwells)),
            n(f.map(|f| f.rows_settle_cut)),
            n(f.map(|f| f.rows_skipped)),
            escape(f.map_or("–", |f| f.segmentation.name())),
            opt(f.and_then(|f| f.sample_interval_s), 4),
            escape(
                &f.map(|f| {
                    f.series
                        .iter()
                        .map(|s| s.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default()
            ),
        );
    }
    h.push_str("</tbody></table></div>\n");
    let options = serde_json::to_string_pretty(&r.input.options)?;
    let _ = write!(
        h,
        "<table><tbody>\n<tr><th>gyrocompass version</th><td><code>{}</code></td></tr>\n\
         <tr><th>generated (UTC)</th><td>{}</td></tr>\n\
         <tr><th>command line</th><td><code>{}</code></td></tr>\n\
         <tr><th>sample rate</th><td>{} Hz</td></tr>\n\
         <tr><th>segmentation</th><td>{}</td></tr>\n</tbody></table>\n\
         <h3>Options as used</h3>\n<pre>{}</pre>\n</section>\n",
        escape(&prov.version),
        escape(&prov.generated),
        escape(&prov.command_line),
        opt(r.input.sample_rate_hz, 3),
        escape(&r.input.segmentation),
        escape(&options),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_and_quotes() {
        assert_eq!(
            escape(r#"<a href="x">&'</a>"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
        );
        assert_eq!(escape("U1′ °/h"), "U1′ °/h");
    }

    #[test]
    fn sha256_of_a_known_string() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("abc.txt");
        std::fs::write(&p, b"abc").expect("write");
        let (n, hash) = sha256_file(&p).expect("hash");
        assert_eq!(n, 3);
        // FIPS 180-2 appendix B.1.
        assert_eq!(
            hash,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
