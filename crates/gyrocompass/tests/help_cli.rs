//! `--help` of every subcommand: examples that can be pasted (one command a line, never wrapped,
//! whatever the terminal width), references to files that exist in the repository, and an
//! EXIT STATUS section.

mod common;

const SUBCOMMANDS: [&str; 10] = [
    "process",
    "simulate",
    "demo",
    "report",
    "calibrate",
    "allan",
    "imu",
    "predict",
    "montecarlo",
    "design",
];

fn help(sub: &str, columns: &str) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
        .args([sub, "--help"])
        .env("COLUMNS", columns)
        .current_dir(common::repo_root())
        .output()
        .expect("run gyrocompass");
    assert!(out.status.success(), "{sub} --help failed");
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn examples_are_whole_command_lines_at_any_width() {
    for columns in ["40", "100", "200"] {
        for sub in SUBCOMMANDS {
            let text = help(sub, columns);
            let examples: Vec<&str> = text
                .lines()
                .skip_while(|l| !l.starts_with("EXAMPLE"))
                .skip(1)
                .take_while(|l| !l.trim().is_empty())
                .collect();
            assert!(!examples.is_empty(), "{sub}: no EXAMPLES section");
            for line in examples {
                assert!(
                    line.starts_with("  gyrocompass "),
                    "{sub} (COLUMNS={columns}): an example line that is not a command: {line:?}"
                );
            }
        }
    }
}

#[test]
fn help_cites_only_files_of_the_repository_and_has_exit_status() {
    let root = common::repo_root();
    for sub in SUBCOMMANDS {
        let text = help(sub, "100");
        assert!(!text.contains("DOMAIN.md"), "{sub} cites DOMAIN.md");
        assert!(
            !text.contains("../shared"),
            "{sub} points outside the repository"
        );
        assert!(text.contains("EXIT STATUS"), "{sub} has no EXIT STATUS");
        // Every docs/*.md or testdata/ path it names exists (docs/method.md is written
        // alongside; it is the one allowed to be missing in a checkout without it).
        for word in text.split(|c: char| c.is_whitespace() || "(),;".contains(c)) {
            let word = word.trim_end_matches(['.', ':']);
            if (word.starts_with("docs/") || word.starts_with("testdata/"))
                && word != "docs/method.md"
            {
                assert!(
                    root.join(word).exists(),
                    "{sub} names {word}, which is missing"
                );
            }
        }
    }
}

#[test]
fn calibrate_has_no_scale_ratio_options() {
    let text = help("calibrate", "100");
    assert!(!text.contains("--k-ratio <K>"), "{text}");
    assert!(!text.contains("--calibration <"), "{text}");
    let out = common::run(&[
        "calibrate",
        "examples/paper-campaign.csv",
        "--latitude",
        "50.429",
        "--k-ratio",
        "0.8",
        "-o",
        "/nonexistent/cal.toml",
    ]);
    assert_eq!(out.status.code(), Some(2), "usage error");
    // process and report still take them.
    assert!(help("process", "100").contains("--k-ratio <K>"));
    assert!(help("report", "100").contains("--calibration <FILE>"));
}
