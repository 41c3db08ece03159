//! The project's one golden mechanism, shared by every test that keeps goldens (`stgt-core`'s and
//! `stgt-tests`' alike): a test hashes its fixed-seed output with [`Fnv1a`], writes one line per
//! case, and [`check`] compares the lines with a committed file in `tests/goldens/`.
//!
//! To re-bless after an intended numeric change, run the test with `STGT_BLESS=1` (release, then
//! check that the debug build passes too), and say in the commit why the goldens moved.

use std::path::PathBuf;

/// 64-bit FNV-1a, fed with bytes or with the little-endian bits of f32 values.
pub use stgt_core::hash::Fnv1a64 as Fnv1a;

/// The hash of the bits of `values`.
#[allow(dead_code)] // not every test that includes this module needs it
pub fn hash_f32s(values: impl IntoIterator<Item = f32>) -> u64 {
    let mut h = Fnv1a::default();
    h.f32s(values);
    h.finish()
}

/// Asserts that `actual` equals the committed golden file `tests/goldens/<file>` (rewriting the
/// file first when `STGT_BLESS=1`).
pub fn check(file: &str, actual: &str) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/goldens")
        .join(file);
    if std::env::var("STGT_BLESS").as_deref() == Ok("1") {
        std::fs::write(&path, actual).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert_eq!(
        actual,
        committed,
        "goldens differ from {} (STGT_BLESS=1 rewrites it after an intended change)",
        path.display()
    );
}
