//! A single absurd rate inside a dwell is flagged in its cycle's warnings, naming the dwell, the
//! line and the value; normal logs (the example, every simulator preset) have no such warning.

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
    }
}
