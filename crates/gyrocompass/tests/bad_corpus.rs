//! The fuzzers' regression corpus on stable: every file under `tests/bad_corpus/<target>/` goes
//! through the entry point of fuzz target `<target>` (`tests/bad_corpus/entry.rs`, the same
//! function `fuzz/fuzz_targets/<target>.rs` calls), which panics on what a fuzzer would report.
//! A crash found by `scripts/fuzz.sh` is kept here by copying its input into the directory.

#[path = "bad_corpus/entry.rs"]
mod entry;

use std::path::PathBuf;

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/bad_corpus")
}

#[test]
fn every_corpus_file_goes_through_its_target() {
    let mut total = 0;
    for (name, run) in entry::TARGETS {
        let dir = corpus_dir().join(name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{name}: no corpus files");
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| run(&data));
            assert!(outcome.is_ok(), "{name}: {} fails", file.display());
            total += 1;
        }
    }
    assert!(total >= entry::TARGETS.len());
}

#[test]
fn the_message_check_can_fail() {
    for bad in [
        "a\nb",
        "\u{1b}[31m",
        &"x".repeat(entry::MAX_MESSAGE_CHARS + 1),
    ] {
        assert!(std::panic::catch_unwind(|| entry::check_message(bad)).is_err());
    }
    entry::check_message("fuzz.csv:3:2: column rate_dph: \"x\" is not a number");
}

#[test]
fn every_fuzz_target_has_an_entry_and_a_corpus() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/fuzz_targets");
    let mut targets: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            p.file_stem().unwrap().to_string_lossy().into_owned()
        })
        .collect();
    targets.sort();
    let mut names: Vec<String> = entry::TARGETS.iter().map(|(n, _)| n.to_string()).collect();
    names.sort();
    assert_eq!(targets, names);
}
