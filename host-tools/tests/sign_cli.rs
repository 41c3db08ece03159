//! `host-tools sign` as a user runs it: a long text's memory stays that of a short one (frames
//! are streamed to the GIF, never held), and unknown letters are one line, a non-zero exit and no
//! file.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_host-tools");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stgt-sign-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `sign --json` on `text` at 320×240 and 5 fps; returns (frames, peak RSS in KiB).
fn sign(dir: &Path, text: &str) -> (u64, u64) {
    let out = Command::new(BIN)
        .current_dir(root())
        .args(["sign", "--json", "--fps", "5", "--text", text, "--out"])
        .arg(dir.join("out.gif"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["frames"].as_u64().unwrap();
    (frames, v["peak_rss_kib"].as_u64().unwrap_or(0))
}

#[test]
fn a_long_text_takes_the_memory_of_a_short_one() {
    let dir = scratch("memory");
    let (short_frames, short_kib) = sign(&dir, "Berlin");
    let long = "Gleis drei Berlin Hauptbahnhof Abfahrt München Köln Düsseldorf ".repeat(6);
    let (long_frames, long_kib) = sign(&dir, &long);
    eprintln!(
        "sign: {short_frames} frames peak {short_kib} KiB; {long_frames} frames peak {long_kib} KiB"
    );
    if short_kib == 0 {
        return; // No /proc/self/status here: nothing to measure.
    }
    // Holding the long text's images would take frames × 230,400 bytes (over 250 MiB); streaming
    // leaves only its joints (600 bytes a frame, a few copies) above the short text's peak.
    let images_kib = long_frames * 320 * 240 * 3 / 1024;
    assert!(images_kib > 256 * 1024, "{images_kib}");
    assert!(
        long_kib < short_kib + 64 * 1024,
        "long {long_kib} KiB vs short {short_kib} KiB"
    );
}

#[test]
fn unknown_letters_are_one_line_and_no_file() {
    let dir = scratch("unknown");
    let gif = dir.join("gleis.gif");
    let out = Command::new(BIN)
        .current_dir(root())
        .args(["sign", "--text", "Gleis 3 Berlin", "--out"])
        .arg(&gif)
        .arg("--pose")
        .arg(dir.join("gleis.pose"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(r#"cannot sign "3""#) && err.contains("A B C"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}
