//! The file drivers of the session: one [`LogReader`] per file, each a source of the
//! [`Session`].

use std::path::PathBuf;

use gyrocompass_pipeline::pipeline::{ProcessOptions, ProcessReport};
use gyrocompass_pipeline::session::Session;
use gyrocompass_pipeline::source::{LogLayout, Sample, SampleRun, SampleSource, SkipLog};

use crate::log::LogReader;
use crate::InputError;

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

    fn next_run(&mut self, run: &mut SampleRun) -> Result<bool, InputError> {
        LogReader::next_run(self, run)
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
    process_paths_with(paths, Session::new(options))
}

/// Reads log files through a session prepared by the caller (e.g. with another headline
/// estimator); a file is opened only when the previous one is done.
///
/// # Errors
/// As [`process_paths`].
pub fn process_paths_with(
    paths: &[PathBuf],
    mut session: Session<'_>,
) -> Result<ProcessReport, InputError> {
    let options = session.options();
    for path in paths {
        let mut reader = LogReader::open(path, &options.cyclogram.log_labels(), &options.log)?;
        session.read_source(&mut reader, &mut |_| {})?;
    }
    session.finish()
}

/// Processes already-opened readers (e.g. in-memory logs), in order.
///
/// # Errors
/// As [`process_paths`].
pub fn process_readers(
    readers: Vec<LogReader>,
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    process_readers_with(readers, Session::new(options))
}

/// Processes already-opened readers through a session prepared by the caller.
///
/// # Errors
/// As [`process_paths`].
pub fn process_readers_with(
    readers: Vec<LogReader>,
    mut session: Session<'_>,
) -> Result<ProcessReport, InputError> {
    for mut reader in readers {
        session.read_source(&mut reader, &mut |_| {})?;
    }
    session.finish()
}
