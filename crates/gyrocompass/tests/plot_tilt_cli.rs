//! The measured-tilt figure through the real binary: `simulate --tilt-sensor` writes a log with
//! tilt columns, `process --plot` writes `tilt-elevation.svg` (well-formed SVG with the panels,
//! units and legend of the sensor), and `report` embeds it under "Measured tilt"; a log without
//! tilt columns gets neither.

mod common;

use std::path::Path;

use scraper::{Html, Selector};

fn sel(s: &str) -> Selector {
    Selector::parse(s).expect("selector")
}

/// Simulates the cvg43-paper campaign (2 power-ons × 12 cycles) with a tilt sensor into `dir`.
fn simulate(dir: &Path, sensor: &str) {
    common::run_text(&[
        "simulate",
        "--preset",
        "cvg43-paper",
        "--seed",
        "3",
        "--tilt-sensor",
        sensor,
        "-o",
        dir.to_str().expect("utf-8"),
    ]);
}

fn logs(dir: &Path) -> [String; 2] {
    ["power-on-1.csv", "power-on-2.csv"].map(|f| dir.join(f).to_str().expect("utf-8").to_string())
}

/// Checks that `text` is well-formed XML as far as an SVG needs: every tag closes in order,
/// every attribute is quoted, and one `<svg>` element holds everything.
fn assert_well_formed(text: &str) {
    let body = text.trim();
    assert!(body.starts_with("<svg") && body.ends_with("</svg>"));
    let mut open: Vec<&str> = Vec::new();
    let mut rest = body;
    let mut roots = 0;
    while let Some(lt) = rest.find('<') {
        assert!(!rest[..lt].contains('>'), "stray > before {}", &rest[lt..]);
        let gt = rest[lt..].find('>').expect("tag closes") + lt;
        let tag = &rest[lt + 1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(open.pop(), Some(name.trim()), "mismatched </{name}>");
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().expect("tag name");
        assert!(!tag.contains('<'), "< inside <{tag}>");
        // name="value" pairs: an even number of quotes and every = followed by one.
        assert_eq!(
            tag.matches('"').count() % 2,
            0,
            "unbalanced quotes in <{tag}>"
        );
        for (k, _) in tag.match_indices('=') {
            assert_eq!(&tag[k + 1..k + 2], "\"", "unquoted attribute in <{tag}>");
        }
        if open.is_empty() {
            roots += 1;
        }
        if !self_closing {
            open.push(name);
        }
    }
    assert!(open.is_empty(), "unclosed {open:?}");
    assert_eq!(roots, 1, "one root element");
}

#[test]
fn process_plot_and_report_draw_the_measured_tilt() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let accel = tmp.path().join("accel");
    let incl = tmp.path().join("incl");
    simulate(&accel, "accelerometer");
    simulate(&incl, "inclinometer");

    for (dir, sensor, legend) in [
        (&accel, "accelerometers", "open: cycle"),
        (&incl, "inclinometer", "filled: inclinometer, per dwell"),
    ] {
        let plots = dir.join("plots");
        let [a, b] = logs(dir);
        common::run_text(&[
            "process",
            &a,
            &b,
            "--latitude",
            "50.429",
            "--plot",
            plots.to_str().expect("utf-8"),
            "--plot-format",
            "svg",
        ]);
        let svg = std::fs::read_to_string(plots.join("tilt-elevation.svg")).expect("tilt plot");
        assert_well_formed(&svg);
        assert!(svg.contains("viewBox"));
        for s in [
            format!("Measured sensing-axis elevation per dwell ({sensor})"),
            // The table of cvg43-paper is tilted by ≈ 0.2°, 0.3° and creeps: degrees.
            "elevation − nominal (°)".to_string(),
            // The horizontal axes' level azimuth moves by τ_x τ_y, a few arcseconds.
            "θ level − θ nominal (arcsec)".to_string(),
            "U1 (θ = 0°)".to_string(),
            "U6 (down)".to_string(),
            legend.to_string(),
        ] {
            assert!(svg.contains(&s), "{sensor}: missing {s}");
        }
        // 24 cycles on the x axis.
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| Some(t.split_once('>')?.1.split("</text>").next()?.trim()))
            .collect();
        assert!(texts.contains(&"24"), "{sensor}: no cycle 24 tick");
        assert!(!texts.contains(&"25"), "{sensor}: a cycle 25 tick");

        let out = dir.join("report.html");
        common::run_text(&[
            "report",
            &a,
            &b,
            "--latitude",
            "50.429",
            "--plot-cycles",
            "1",
            "-o",
            out.to_str().expect("utf-8"),
        ]);
        let text = std::fs::read_to_string(&out).expect("report");
        let doc = Html::parse_document(&text);
        assert!(doc.errors.is_empty(), "{:?}", doc.errors);
        let figure = doc
            .select(&sel("figure#plot-tilt-elevation"))
            .next()
            .expect("the tilt figure in the report");
        assert_eq!(figure.select(&sel("svg")).count(), 1);
        let caption: String = figure
            .select(&sel("figcaption"))
            .flat_map(|c| c.text())
            .collect();
        assert!(
            caption.contains(&format!("as the {sensor} measured it")),
            "{caption}"
        );
        let headings: Vec<String> = doc
            .select(&sel("section#plots h3"))
            .map(|h| h.text().collect())
            .collect();
        assert_eq!(
            headings,
            [
                "Campaign",
                "Measured tilt",
                "Cycles as time series",
                "Dwells in detail"
            ]
        );
    }
}

#[test]
fn a_log_without_tilt_columns_gets_no_tilt_figure() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let plots = tmp.path().join("plots");
    let out = tmp.path().join("report.html");
    let example = "examples/paper-campaign.csv";
    common::run_text(&[
        "process",
        example,
        "--plot",
        plots.to_str().expect("utf-8"),
        "--plot-format",
        "svg",
    ]);
    let names: Vec<String> = std::fs::read_dir(&plots)
        .expect("plots")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with("tilt")), "{names:?}");
    common::run_text(&["report", example, "-o", out.to_str().expect("utf-8")]);
    let text = std::fs::read_to_string(&out).expect("report");
    assert!(!text.contains("Measured tilt") && !text.contains("plot-tilt"));
}
