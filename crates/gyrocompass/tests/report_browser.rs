//! The HTML report as a person sees it: headless Chromium opens the report of the example
//! campaign, takes a screenshot (which must not be blank) and logs no page error.
//!
//! Skipped with a message when no `chromium` is on PATH, unless `GYROCOMPASS_REQUIRE_CHROMIUM=1`
//! (CI sets it; `.ci/run` installs Debian's chromium). `GYROCOMPASS_SCREENSHOT_OUT=FILE` keeps
//! the screenshot (README's `docs/report-screenshot.png` is made this way).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Chromium gets this long per run before it is killed (a cold start takes a few seconds).
const BROWSER_TIMEOUT: Duration = Duration::from_secs(180);

/// Window of the screenshot: a laptop-width page, tall enough for the summary and tables.
const WINDOW: (u32, u32) = (1280, 2000);

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| ["chromium", "chromium-browser"].map(|n| dir.join(n)))
        .find(|p| p.is_file())
}

/// Runs headless Chromium on a file with extra arguments; returns (stdout, stderr).
fn headless(browser: &Path, profile: &Path, page: &Path, extra: &[String]) -> (String, String) {
    let url = format!("file://{}", page.display());
    // Output goes to files, not pipes: a large DOM dump would fill a pipe nobody reads yet.
    std::fs::create_dir_all(profile).expect("profile dir");
    let (out_path, err_path) = (profile.join("stdout.txt"), profile.join("stderr.txt"));
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(&url)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).expect("stdout file"))
        .stderr(std::fs::File::create(&err_path).expect("stderr file"))
        .spawn()
        .expect("start chromium");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait chromium") {
            break status;
        }
        if start.elapsed() > BROWSER_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within {BROWSER_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let read =
        |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    let (stdout, stderr) = (read(&out_path), read(&err_path));
    assert!(status.success(), "chromium failed ({status}): {stderr}");
    (stdout, stderr)
}

/// Lines of Chromium's log that report a problem of the page (console messages, uncaught
/// exceptions, failed loads), as opposed to the browser's own noise (D-Bus, GPU).
fn page_errors(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| {
            l.contains(":CONSOLE")
                || l.contains("Uncaught")
                || l.contains("net::ERR_")
                || l.contains("Failed to load resource")
        })
        .collect()
}

#[test]
fn the_report_renders_in_headless_chromium_without_page_errors() {
    let Some(browser) = chromium() else {
        let required = std::env::var("GYROCOMPASS_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "GYROCOMPASS_REQUIRE_CHROMIUM=1 but no chromium on PATH (apt-get install chromium)"
        );
        eprintln!(
            "SKIPPED report_browser: no chromium on PATH (apt-get install chromium to run it)"
        );
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let report = dir.path().join("report.html");
    let o = common::run(&[
        "report",
        "examples/paper-campaign.csv",
        "--latitude",
        "50.429",
        "--k-ratio",
        "0.797",
        "-o",
        report.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // The error check must see errors: a page with a script error is caught.
    let bad = dir.path().join("bad.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><p>x</p><script>undefinedFn();</script>",
    )
    .expect("bad");
    let (_, err) = headless(
        &browser,
        &dir.path().join("p0"),
        &bad,
        &["--dump-dom".into()],
    );
    assert!(
        !page_errors(&err).is_empty(),
        "the page-error check sees nothing:\n{err}"
    );

    // The DOM as Chromium built it: every section and plot is there, and nothing was logged.
    let (dom, err) = headless(
        &browser,
        &dir.path().join("p1"),
        &report,
        &["--dump-dom".into()],
    );
    assert!(
        page_errors(&err).is_empty(),
        "page errors: {:?}",
        page_errors(&err)
    );
    assert!(dom.contains("Campaign summary") && dom.contains("id=\"provenance\""));
    assert_eq!(
        dom.matches("<figure class=\"plot").count(),
        22,
        "plots in the DOM"
    );

    // The cycle table fits a 1280 px window: its scroll box does not scroll sideways. A copy of
    // the report gets a measuring script (the report itself has none) that writes the widths
    // into the DOM Chromium dumps after layout.
    let measured = dir.path().join("measured.html");
    let html = std::fs::read_to_string(&report).expect("report");
    let script = "<script>var e = document.querySelector('table.cycles').parentElement; \
                  document.body.setAttribute('data-widths', e.scrollWidth + ' ' + e.clientWidth);\
                  </script></body>";
    std::fs::write(&measured, html.replace("</body>", script)).expect("measured copy");
    let (dom, _) = headless(
        &browser,
        &dir.path().join("p3"),
        &measured,
        &[
            format!("--window-size={},{}", WINDOW.0, WINDOW.1),
            "--dump-dom".into(),
        ],
    );
    let widths: Vec<u32> = dom
        .split("data-widths=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .map(|w| w.split(' ').filter_map(|v| v.parse().ok()).collect())
        .unwrap_or_default();
    eprintln!(
        "cycle table at {} px: scrollWidth, clientWidth = {widths:?}",
        WINDOW.0
    );
    assert_eq!(widths.len(), 2, "no widths in the DOM");
    assert!(
        widths[0] <= widths[1],
        "the cycle table scrolls sideways at {} px: {widths:?}",
        WINDOW.0
    );

    let shot = dir.path().join("screenshot.png");
    let (_, err) = headless(
        &browser,
        &dir.path().join("p2"),
        &report,
        &[
            format!("--screenshot={}", shot.display()),
            format!("--window-size={},{}", WINDOW.0, WINDOW.1),
            "--hide-scrollbars".into(),
        ],
    );
    assert!(
        page_errors(&err).is_empty(),
        "page errors: {:?}",
        page_errors(&err)
    );

    let file = std::fs::File::open(&shot).expect("screenshot written");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("screenshot is a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    assert_eq!((info.width, info.height), WINDOW);
    let channels = info.color_type.samples();
    let luma: Vec<f64> = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|p| {
            let g = |i: usize| f64::from(p[i.min(p.len() - 1)]);
            0.299 * g(0) + 0.587 * g(1) + 0.114 * g(2)
        })
        .collect();
    let n = luma.len() as f64;
    let mean = luma.iter().sum::<f64>() / n;
    let std = (luma.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n).sqrt();
    let inked = luma.iter().filter(|&&l| l < 200.0).count() as f64 / n;
    eprintln!("screenshot: mean luma {mean:.1}, std {std:.1}, inked fraction {inked:.4}");
    // A blank (all-white or all-one-colour) page has std 0; text, tables and plots give tens.
    assert!(std > 15.0, "screenshot looks blank: luma std {std:.2}");
    assert!(inked > 0.01, "screenshot has almost no ink: {inked:.4}");

    if let Some(out) = std::env::var_os("GYROCOMPASS_SCREENSHOT_OUT") {
        std::fs::copy(&shot, &out).expect("keep the screenshot");
    }
}
