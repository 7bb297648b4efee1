//! Where the shared reference data lives (the real RLG record of the validation tests).
//!
//! The repository vendors the reference data in `testdata/` (same layout as the workplace's
//! `../shared/`: `testdata/data/psins-lasergyro/lasergyro.imu`), so a fresh clone needs nothing
//! else. `GYROCOMPASS_SHARED` may point at another copy with that layout; it is looked at first.
//! A missing file is an error that says where it was looked for, so a test on it fails loudly
//! instead of passing without data.

use std::path::{Path, PathBuf};

/// The environment variable naming a directory laid out like `../shared`.
pub const SHARED_ENV: &str = "GYROCOMPASS_SHARED";

/// The PSINS ring-laser-gyro record, relative to the shared directory.
pub const LASERGYRO_IMU: &str = "data/psins-lasergyro/lasergyro.imu";

/// Finds `relative` under `$GYROCOMPASS_SHARED`, else under `<repo_root>/testdata`, else under
/// `<repo_root>/../shared`.
pub fn shared_data_path(repo_root: &Path, relative: &str) -> Result<PathBuf, String> {
    let mut tried = Vec::new();
    if let Some(dir) = std::env::var_os(SHARED_ENV) {
        let p = PathBuf::from(dir).join(relative);
        if p.is_file() {
            return Ok(p);
        }
        tried.push(format!("{} (from {SHARED_ENV})", p.display()));
    }
    for dir in ["testdata", "../shared"] {
        let p = repo_root.join(dir).join(relative);
        if p.is_file() {
            return Ok(p);
        }
        tried.push(p.display().to_string());
    }
    Err(format!(
        "reference file not found at {}: the repository's testdata/ holds it (is the clone \
         complete?), or set {SHARED_ENV} to a directory holding {relative}",
        tried.join(" nor at ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_file_says_where_it_looked() {
        let e = shared_data_path(Path::new("/nonexistent/repo"), "data/none.imu").unwrap_err();
        assert!(
            e.contains("/nonexistent/repo/testdata/data/none.imu"),
            "{e}"
        );
        assert!(e.contains(SHARED_ENV));
    }

    #[test]
    fn the_vendored_copy_is_found_without_any_variable() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let p = shared_data_path(&root, LASERGYRO_IMU).unwrap();
        assert!(p.is_file(), "{}", p.display());
    }
}
