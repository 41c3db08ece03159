//! Shared helpers for the end-to-end tests in `tests/tests/`.

use std::path::PathBuf;

/// The directory of committed fixtures (`tests/fixtures`).
pub fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}
