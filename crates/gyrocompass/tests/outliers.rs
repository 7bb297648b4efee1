//! A single absurd rate inside a dwell is flagged in its cycle's warnings, naming the dwell, the
//! line and the value; a whole cycle far from the campaign's robust centre is named in the
//! campaign's warnings; normal logs (the example, every simulator preset) have neither.

mod common;

fn outlier_warnings(v: &serde_json::Value) -> Vec<String> {
    v["cycles"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["warnings"].as_array().unwrap().iter())
        .filter_map(|w| w.as_str())
        .filter(|w| w.starts_with("outlier"))
        .map(str::to_string)
        .collect()
}

#[test]
fn one_absurd_rate_in_the_example_is_named_by_line_and_value() {
    let example =
        std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv")).unwrap();
    let line = 1000;
    let spiked: String = example
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                let mut f: Vec<&str> = l.split(',').collect();
                f[1] = "1e12";
                f.join(",") + "\n"
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spiked.csv");
    std::fs::write(&path, spiked).unwrap();
    let v = common::run_json(&["process", path.to_str().unwrap(), "--format", "json"]);
    let w = outlier_warnings(&v);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("outlier in dwell U1 (lines 924–1043): 1 sample(s) beyond 10 robust σ"),
        "{}",
        w[0]
    );
    assert!(
        w[0].contains("the worst: line 1000, 1000000000000 °/h"),
        "{}",
        w[0]
    );
    let clean = common::run_json(&["process", "examples/paper-campaign.csv", "--format", "json"]);
    assert!(outlier_warnings(&clean).is_empty());
}

#[test]
fn no_preset_s_simulated_log_has_an_outlier() {
    for preset in ["cvg43-paper", "ideal", "tactical-cvg", "mems", "fog-nav"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().to_str().unwrap();
        common::run_text(&[
            "simulate",
            "--preset",
            preset,
            "--seed",
            "3",
            "--single-file",
            "-o",
            d,
        ]);
        let log = format!("{d}/campaign.csv");
        let v = common::run_json(&["process", &log, "--format", "json"]);
        assert!(outlier_warnings(&v).is_empty(), "{preset}");
        let w = cycle_outlier_warnings(&v);
        assert!(w.is_empty(), "{preset}: {w:?}");
    }
}

fn cycle_outlier_warnings(v: &serde_json::Value) -> Vec<String> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.starts_with("cycle outlier"))
        .map(str::to_string)
        .collect()
}

/// The example log with series 2 cycle 2 turned by a few degrees: its U2 rows raised and its U4
/// rows lowered by `shift_dph` (the sine part of the horizontal signal grows, the cosine part,
/// the mean of the horizontal positions and the vertical ones stay).
fn example_with_a_turned_cycle(shift_dph: f64) -> String {
    let example =
        std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv")).unwrap();
    let (mut run, mut cycle, mut previous) = (String::new(), 0, String::new());
    let mut out = String::new();
    for l in example.lines() {
        let f: Vec<&str> = l.split(',').collect();
        if l.starts_with('#') || f[0] == "time_s" {
            out += l;
            out.push('\n');
            continue;
        }
        let (label, r) = (f[2], f[4]);
        if r != run {
            (run, cycle) = (r.to_string(), 0);
        }
        if label == "U2" && previous != "U2" {
            cycle += 1;
        }
        if !label.is_empty() {
            previous = label.to_string();
        }
        let sign = match label {
            "U2" => 1.0,
            "U4" => -1.0,
            _ => 0.0,
        };
        if run == "p2" && cycle == 2 && sign != 0.0 {
            let rate: f64 = f[1].parse().unwrap();
            let mut g = f.clone();
            let shifted = format!("{:.4}", rate + sign * shift_dph);
            g[1] = &shifted;
            out += &g.join(",");
        } else {
            out += l;
        }
        out.push('\n');
    }
    out
}

#[test]
fn a_cycle_turned_by_a_few_degrees_is_named_in_the_campaign_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("turned.csv");
    // 1 °/h on g_h ≈ 9.8 °/h turns the azimuth by ≈ atan(1/9.8)·cos A ≈ 6° (to 13.1°), some 12
    // robust σ of the example's cycles.
    std::fs::write(&path, example_with_a_turned_cycle(1.0)).unwrap();
    let p = path.to_str().unwrap();
    let v = common::run_json(&["process", p, "--latitude", "50.429", "--format", "json"]);
    let w = cycle_outlier_warnings(&v);
    // The azimuth first; k_h of the same cycle is off too (the horizontal amplitude shrank).
    assert!(!w.is_empty());
    assert!(
        w[0].starts_with("cycle outlier: series 2 cycle 2: azimuth 13.1008° is "),
        "{}",
        w[0]
    );
    assert!(
        w.iter()
            .all(|w| w.starts_with("cycle outlier: series 2 cycle 2: ")),
        "{w:?}"
    );
    let sigmas: f64 = w[0]
        .split(" is ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(sigmas > 10.0, "{}", w[0]);
    assert!(w[0].contains("over 6 cycles"), "{}", w[0]);
    // The cycle stays in the statistics, which keep their meaning.
    assert_eq!(v["summary"]["cycles"], 6);
    let turned = v["cycles"][4]["azimuth_deg"].as_f64().unwrap();
    assert!((turned - 13.1).abs() < 0.1, "{turned}");
    // The table and the HTML report say it too.
    let table = common::run_text(&["process", p, "--latitude", "50.429"]);
    assert!(
        table.contains("warning: cycle outlier: series 2 cycle 2: azimuth"),
        "{table}"
    );
    let html = dir.path().join("r.html");
    common::run_text(&[
        "report",
        p,
        "--latitude",
        "50.429",
        "-o",
        html.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(html).unwrap();
    assert!(
        html.contains("<li>cycle outlier: series 2 cycle 2: azimuth"),
        "no warning in the report"
    );

    let clean = common::run_json(&[
        "process",
        "examples/paper-campaign.csv",
        "--latitude",
        "50.429",
        "--format",
        "json",
    ]);
    assert!(cycle_outlier_warnings(&clean).is_empty());
}
