//! The file drivers of the pipeline: log readers feed `gyrocompass_pipeline::pipeline`.

use std::path::PathBuf;

use gyrocompass_pipeline::pipeline::{process_sources, ProcessOptions, ProcessReport};
use gyrocompass_pipeline::source::{LogLayout, Sample, SampleSource, SkipLog};

use crate::error::InputError;
use crate::log::LogReader;

impl SampleSource for LogReader {
    fn name(&self) -> &str {
        self.path()
    }

    fn layout(&self) -> &LogLayout {
        LogReader::layout(self)
    }

    fn next_sample(&mut self) -> Result<Option<Sample>, InputError> {
        LogReader::next_sample(self)
    }

    fn runs(&self) -> &[String] {
        LogReader::runs(self)
    }

    fn rows(&self) -> u64 {
        LogReader::rows(self)
    }

    fn skipped(&self) -> &SkipLog {
        LogReader::skipped(self)
    }
}

/// Processes log files; each file is one series (split further by `run` and `--series-gap`).
///
/// # Errors
/// The first [`InputError`] (not in lenient mode for row and dwell errors).
pub fn process_paths(
    paths: &[PathBuf],
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    let readers = paths
        .iter()
        .map(|path| LogReader::open(path, &options.cyclogram.labels, &options.log));
    process_sources(readers, options)
}

/// Processes already-opened readers (e.g. in-memory logs), in order.
pub fn process_readers(
    readers: Vec<LogReader>,
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    process_sources(readers.into_iter().map(Ok), options)
}
