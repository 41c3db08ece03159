//! Shared helpers for the end-to-end tests in `tests/tests/`.

use std::path::PathBuf;

/// The directory of committed fixtures (`tests/fixtures`).
pub fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// A conformance input of `../shared/pose-compat/` beside the repository (or `$POSE_COMPAT_DIR`):
/// files written by pose-format's own tools, which must not be copied into the repository. `None`,
/// with a loud SKIPPED line on both streams, when the folder is absent.
pub fn pose_compat(name: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("POSE_COMPAT_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/pose-compat"),
        PathBuf::from,
    );
    let p = dir.join(name);
    if p.exists() {
        Some(p)
    } else {
        let msg = format!(
            "SKIPPED: {} not found (pose-format conformance inputs absent)",
            p.display()
        );
        println!("{msg}");
        eprintln!("{msg}");
        None
    }
}
