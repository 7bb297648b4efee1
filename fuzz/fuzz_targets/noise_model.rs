//! Fuzz target `noise_model`: see `crates/gyrocompass/tests/bad_corpus/entry.rs`.
#![no_main]

#[path = "../../crates/gyrocompass/tests/bad_corpus/entry.rs"]
mod entry;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entry::noise_model(data));
