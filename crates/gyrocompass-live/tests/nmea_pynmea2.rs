//! The NMEA sentences parsed by an independent parser, Python's pynmea2 (HDT through its
//! sentence class; THS, which it has no class for, through its checksum and sentence pattern). The interpreter is
//! `$GYROCOMPASS_PYNMEA2_PYTHON`, else `/tmp/venv-nmea/bin/python3`, else `python3` on PATH; the
//! test skips (with a message) only when none of them can import pynmea2. CI sets it up with
//! `python3 -m venv /tmp/venv-nmea && /tmp/venv-nmea/bin/pip install pynmea2`.

use std::process::Command;

use gyrocompass_live::nmea::{hdt, ths};

fn interpreter() -> Option<String> {
    let candidates = [
        std::env::var("GYROCOMPASS_PYNMEA2_PYTHON").ok(),
        Some("/tmp/venv-nmea/bin/python3".to_string()),
        Some("python3".to_string()),
    ];
    candidates.into_iter().flatten().find(|py| {
        Command::new(py)
            .args(["-c", "import pynmea2"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn pynmea2_reads_our_sentences() {
    let Some(py) = interpreter() else {
        eprintln!("SKIPPED: no Python with pynmea2 (set GYROCOMPASS_PYNMEA2_PYTHON or make /tmp/venv-nmea)");
        return;
    };
    let sentences = [hdt(18.887), ths(274.04, true), ths(0.0, false), hdt(359.96)];
    let script = r#"
import sys, pynmea2
for line in sys.stdin.read().split("\r\n"):
    if not line:
        continue
    if line.startswith("$HETHS"):
        # pynmea2 has no THS class: check the checksum with its own function and its
        # sentence pattern, then read the fields.
        m = pynmea2.NMEASentence.sentence_re.match(line)
        body, hh = line[1:].split("*")
        assert "%02X" % pynmea2.NMEASentence.checksum(body) == hh, line
        assert m.group("checksum") == hh
        _, heading, mode = body.split(",")
        print("THS", heading, mode)
    else:
        m = pynmea2.parse(line, check=True)
        print("HDT", m.heading, m.hdg_true)
"#;
    let mut child = Command::new(&py)
        .args(["-c", script])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(sentences.concat().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "pynmea2: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines,
        vec!["HDT 18.9 T", "THS 274.0 A", "THS 0.0 V", "HDT 0.0 T"]
    );
}
