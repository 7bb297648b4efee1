//! Plausibility through the binary: a log in the wrong rate unit warns instead of staying silent,
//! the table says why a column is "–", and every cycle carries the 1σ of its biases.

mod common;

use std::path::Path;

/// The committed example log with every rate divided by 3600: °/s values under a `rate_dph`
/// header, the mistake the plausibility check is for.
fn degrees_per_second_log(dir: &Path) -> String {
    let text = std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv"))
        .expect("example log");
    let mut column = None;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with('#') || l.trim().is_empty() {
                return l.to_string();
            }
            let mut fields: Vec<String> = l.split(',').map(str::to_string).collect();
            match column {
                None => column = fields.iter().position(|f| f == "rate_dph"),
                Some(i) => {
                    let v: f64 = fields[i].parse().expect("rate");
                    fields[i] = format!("{:e}", v / 3600.0);
                }
            }
            fields.join(",")
        })
        .collect();
    let path = dir.join("dps.csv");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write log");
    path.to_str().expect("utf-8 path").to_string()
}

fn cycle_warnings(report: &serde_json::Value) -> Vec<String> {
    report["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .flat_map(|c| c["warnings"].as_array().expect("warnings").clone())
        .map(|w| w.as_str().expect("text").to_string())
        .collect()
}

#[test]
fn degrees_per_second_under_a_dph_header_warns_in_every_cycle() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = degrees_per_second_log(dir.path());
    for latitude in [Some("50.429"), None] {
        let mut args = vec!["process", log.as_str(), "--format", "json"];
        if let Some(l) = latitude {
            args.extend(["--latitude", l]);
        }
        let r = common::run_json(&args);
        let warnings = cycle_warnings(&r);
        assert_eq!(warnings.len(), 6, "one per cycle: {warnings:?}");
        for w in &warnings {
            assert!(
                w.starts_with("implausible Earth-rate signal: |g| = "),
                "{w}"
            );
            assert!(w.contains("check the rate unit of the log"), "{w}");
            assert_eq!(w.contains("k_h = 0.000"), latitude.is_some(), "{w}");
        }
    }
}

#[test]
fn the_example_log_has_no_plausibility_warning_and_bias_sigmas() {
    let r = common::run_json(&[
        "process",
        "examples/paper-campaign.csv",
        "--latitude",
        "50.429",
        "--format",
        "json",
    ]);
    assert!(cycle_warnings(&r).is_empty(), "{:?}", cycle_warnings(&r));
    for c in r["cycles"].as_array().expect("cycles") {
        let sd = c["dwell_sigma_dph"].as_f64().expect("dwell σ");
        // Eq. 10: U0_h is the mean of four dwells, U0_v of two.
        let h = c["bias_h_sigma_dph"].as_f64().expect("bias_h σ");
        let v = c["bias_v_sigma_dph"].as_f64().expect("bias_v σ");
        assert!((h - sd / 2.0).abs() < 1e-12 * sd, "{h} vs {sd}");
        assert!((v - sd / 2f64.sqrt()).abs() < 1e-12 * sd, "{v} vs {sd}");
    }
    // Without --latitude there is no bias, so no σ either.
    let r = common::run_json(&["process", "examples/paper-campaign.csv", "--format", "json"]);
    assert!(r["cycles"][0]["bias_h_sigma_dph"].is_null());
}

#[test]
fn the_table_says_why_columns_are_dashes() {
    let table = common::run_text;
    let bare = table(&["process", "examples/paper-campaign.csv"]);
    assert!(
        bare.contains("need the site latitude (--latitude DEG)"),
        "{bare}"
    );
    assert!(
        bare.contains("eq. 12 needs the scale ratio k_h/k_v (--k-ratio K"),
        "{bare}"
    );
    let full = table(&[
        "process",
        "examples/paper-campaign.csv",
        "--latitude",
        "50.429",
        "--k-ratio",
        "0.797",
    ]);
    assert!(!full.contains("(--latitude DEG)"), "{full}");
    assert!(!full.contains("(--k-ratio K"), "{full}");
}
