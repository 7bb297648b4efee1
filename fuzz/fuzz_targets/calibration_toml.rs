//! Fuzz target `calibration_toml`: see `crates/gyrocompass/tests/bad_corpus/entry.rs`.
#![no_main]

#[path = "../../crates/gyrocompass/tests/bad_corpus/entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::calibration_toml(data));
