//! The corpus loaders on arbitrary files: `Dataset::load` (manifest.json naming `.pose` files) and the
//! Progressive Transformers `.skels/.gloss/.files` split loader. The input is split at the first
//! two `0xff 0x00` markers into a manifest, one `.pose` file (saved as `a.pose`, which the manifest
//! may name) and the PT remainder, whose lines are dealt round-robin to the three PT files.
//! Both loaders return data or an error, never panic, and never read outside the directory (the
//! manifest cannot name `/dev/zero`).
//! Memory: bounded by the pose reader's `MAX_VALUES` (`-rss_limit_mb=2048 -malloc_limit_mb=1024`).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use host_tools::dataset::Dataset;
use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("stgt-fuzz-dataset-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch directory");
        d
    })
}

fn split(data: &[u8]) -> (&[u8], &[u8]) {
    match data.windows(2).position(|w| w == [0xff, 0x00]) {
        Some(i) => (&data[..i], &data[i + 2..]),
        None => (data, &[]),
    }
}

fuzz_target!(|data: &[u8]| {
    let (manifest, rest) = split(data);
    let (pose, pt) = split(rest);
    let d = dir();
    std::fs::write(d.join("manifest.json"), manifest).expect("scratch writes");
    std::fs::write(d.join("a.pose"), pose).expect("scratch writes");
    if let Ok(ds) = Dataset::load(d) {
        check(&ds);
    }
    let text = String::from_utf8_lossy(pt);
    let mut files = [String::new(), String::new(), String::new()];
    for (i, line) in text.lines().enumerate() {
        files[i % 3].push_str(line);
        files[i % 3].push('\n');
    }
    for (ext, body) in ["skels", "gloss", "files"].iter().zip(&files) {
        std::fs::write(d.join(format!("train.{ext}")), body).expect("scratch writes");
    }
    if let Ok(samples) = host_tools::data::pt::load_split(&d.join("train")) {
        check(&Dataset {
            train: samples,
            ..Dataset::default()
        });
    }
});

fn check(ds: &Dataset) {
    for s in ds.train.iter().chain(&ds.dev).chain(&ds.test) {
        assert_eq!(s.frames.len(), s.confidence.len());
    }
}
