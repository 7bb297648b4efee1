//! The paths on the command line: inputs that must exist and be files (`-` is standard input),
//! outputs that must not overwrite an input, and inputs that can be read only once (standard
//! input, a FIFO) copied to a scratch file when a command reads its logs twice (plots, the
//! report's provenance).

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::exit::usage;

/// How standard input is named in messages and reports.
pub const STDIN_NAME: &str = "<stdin>";

/// Whether a path given on the command line means standard input.
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Checks that an input path names something to read: a missing path or a directory is bad
/// usage, named once. `-` (standard input) always passes; other errors are left to the reader.
pub fn check_input(path: &Path) -> anyhow::Result<()> {
    if is_stdin(path) {
        return Ok(());
    }
    match std::fs::metadata(path) {
        Err(e) if e.kind() == ErrorKind::NotFound => {
            Err(usage(format!("{}: no such file", path.display())))
        }
        Ok(m) if m.is_dir() => Err(usage(format!(
            "{}: is a directory, not a file",
            path.display()
        ))),
        _ => Ok(()),
    }
}

/// Whether two paths name the same existing file (the same device and inode on Unix).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// Checks an output file named by `flag`: not a directory, and not one of `inputs` (which it
/// would overwrite before, or while, they are read).
pub fn check_output_file(path: &Path, flag: &str, inputs: &[&Path]) -> anyhow::Result<()> {
    if path.is_dir() {
        return Err(usage(format!(
            "{}: is a directory ({flag} names a file)",
            path.display()
        )));
    }
    if let Some(input) = inputs.iter().find(|i| same_file(path, i)) {
        return Err(usage(format!(
            "{}: is the input {}: refusing to overwrite it (give {flag} another file)",
            path.display(),
            input.display()
        )));
    }
    Ok(())
}

/// Checks an output directory named by `flag`: it may not exist yet, but must not be a file.
pub fn check_output_dir(path: &Path, flag: &str) -> anyhow::Result<()> {
    if path.exists() && !path.is_dir() {
        return Err(usage(format!(
            "{}: exists and is not a directory ({flag} names a directory)",
            path.display()
        )));
    }
    Ok(())
}

/// Input logs as given and as read: `paths[i]` is a regular file to open (a scratch copy of
/// standard input or of a FIFO when the logs are read more than once), `names[i]` how the user
/// named it.
#[derive(Debug)]
pub struct Inputs {
    /// Files to open, in order.
    pub paths: Vec<PathBuf>,
    /// The names for messages and reports, in order.
    pub names: Vec<String>,
    /// Holds the scratch copies until the command ends.
    _scratch: Option<tempfile::TempDir>,
}

impl Inputs {
    /// Checks the inputs and, when `reread` is set, copies those that can be read only once to
    /// a scratch directory, each read exactly once. Standard input may be given once.
    pub fn prepare(given: &[PathBuf], reread: bool) -> anyhow::Result<Self> {
        if given.iter().filter(|p| is_stdin(p)).count() > 1 {
            return Err(usage("standard input (-) can be read only once"));
        }
        let mut scratch: Option<tempfile::TempDir> = None;
        let mut paths = Vec::with_capacity(given.len());
        let mut names = Vec::with_capacity(given.len());
        for (i, path) in given.iter().enumerate() {
            check_input(path)?;
            let once = is_stdin(path) || std::fs::metadata(path).is_ok_and(|m| !m.is_file());
            let name = if is_stdin(path) {
                STDIN_NAME.to_string()
            } else {
                path.display().to_string()
            };
            if reread && once {
                if scratch.is_none() {
                    scratch = Some(tempfile::tempdir().context("a scratch directory")?);
                }
                let dir = scratch.as_ref().map(|d| d.path().to_path_buf());
                let copy = dir.unwrap_or_default().join(format!("input-{i}"));
                let mut out =
                    std::fs::File::create(&copy).with_context(|| format!("{}", copy.display()))?;
                if is_stdin(path) {
                    std::io::copy(&mut std::io::stdin().lock(), &mut out)
                } else {
                    std::fs::File::open(path).and_then(|mut f| std::io::copy(&mut f, &mut out))
                }
                .with_context(|| name.clone())?;
                paths.push(copy);
            } else {
                paths.push(path.clone());
            }
            names.push(name);
        }
        Ok(Self {
            paths,
            names,
            _scratch: scratch,
        })
    }

    /// Whether every input is read from the path the user gave (no standard input, no copy).
    pub fn as_given(&self) -> bool {
        self._scratch.is_none() && self.names.iter().all(|n| n != STDIN_NAME)
    }

    /// Opens input `i` for reading (standard input when it was `-` and not copied).
    pub fn open(&self, i: usize) -> anyhow::Result<Box<dyn std::io::Read + Send>> {
        let path = &self.paths[i];
        if is_stdin(path) {
            return Ok(Box::new(std::io::stdin()));
        }
        let file = std::fs::File::open(path).with_context(|| self.names[i].clone())?;
        Ok(Box::new(file))
    }
}
