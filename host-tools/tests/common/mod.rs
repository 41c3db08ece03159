//! Helpers the CLI test files share.
// Each test file uses some of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `host-tools` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_host-tools");

/// The repository root (models, assets and fixtures are found from here).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every entry under `dir`, relative, sorted.
pub fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p.strip_prefix(dir).unwrap().to_path_buf());
        }
    }
    out.sort();
    out
}

/// A fresh scratch directory with a copy of the bundled float checkpoint and the fixture clip.
pub fn scratch_with_checkpoint(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stgt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ckpt = dir.join("ckpt");
    std::fs::create_dir_all(&ckpt).unwrap();
    for f in ["config.json", "meta.json", "model.safetensors"] {
        std::fs::copy(root().join("models/default").join(f), ckpt.join(f)).unwrap();
    }
    std::fs::copy(
        root().join("tests/fixtures/lexicon/gsg/fs-sts1f3a2eb6d75b93ce23466508bd83b573.pose"),
        dir.join("clip.pose"),
    )
    .unwrap();
    dir
}

/// Runs `args` in `dir`; asserts a non-zero exit, an unchanged directory and an error whose first
/// line contains every one of `want`; our own errors (not clap's) must be exactly one line.
pub fn fails(dir: &Path, args: &[&str], want: &[&str]) {
    let before = listing(dir);
    let hashes: Vec<Vec<u8>> = before
        .iter()
        .filter(|p| dir.join(p).is_file())
        .map(|p| std::fs::read(dir.join(p)).unwrap())
        .collect();
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {stderr}");
    let first = stderr.lines().next().unwrap_or("");
    assert!(first.starts_with("error: "), "{args:?}: {stderr}");
    for w in want {
        assert!(first.contains(w), "{args:?}: {first:?} lacks {w:?}");
    }
    let clap = stderr.contains("For more information, try '--help'.");
    assert!(
        clap || stderr.lines().count() == 1,
        "{args:?}: not one line: {stderr}"
    );
    assert!(!stderr.contains("backtrace"), "{args:?}: {stderr}");
    assert_eq!(
        listing(dir),
        before,
        "{args:?} left files behind or removed some"
    );
    let after: Vec<Vec<u8>> = before
        .iter()
        .filter(|p| dir.join(p).is_file())
        .map(|p| std::fs::read(dir.join(p)).unwrap())
        .collect();
    assert!(after == hashes, "{args:?} changed an input");
}

/// Builds the fixture lexicon's smoke corpus (`tests/fixtures/smoke-words.txt`) into `dir/out`.
pub fn smoke_corpus_in(dir: &Path, out: &str) {
    let o = Command::new(BIN)
        .args(["data", "build", "--lexicon"])
        .arg(root().join("tests/fixtures/lexicon"))
        .arg("--words")
        .arg(root().join("tests/fixtures/smoke-words.txt"))
        .args(["--out", out])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "data build: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}
