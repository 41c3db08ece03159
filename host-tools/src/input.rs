//! Reading the files a command is given, bounded: only regular files (a FIFO would block for ever,
//! `/dev/zero` would be read until memory runs out), and small formats capped at a size no real
//! file of theirs reaches.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// Largest `config.json` read: a real one is under 2 KB.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest `meta.json` read: 65,535 glosses of 64 bytes each, quoted, fit in 8 MiB.
pub const MAX_META_BYTES: u64 = 16 << 20;

/// A bundled file (`models/default.stgt`, `assets/avatar.stga`), given relative to the repository
/// root, wherever the command runs: here if it is here, else under `$STGT_HOME` if that is set,
/// else in the nearest folder above the running executable that holds it (`cargo build` puts
/// the binary in the checkout's `target/release/`).
pub fn bundled(relative: &Path) -> Result<PathBuf> {
    if relative.exists() {
        return Ok(relative.to_path_buf());
    }
    if let Some(home) = std::env::var_os("STGT_HOME") {
        let path = Path::new(&home).join(relative);
        anyhow::ensure!(
            path.exists(),
            "{} is not in STGT_HOME={}",
            relative.display(),
            Path::new(&home).display()
        );
        return Ok(path);
    }
    let exe = std::env::current_exe().ok();
    let above = exe.iter().flat_map(|e| e.ancestors().skip(1));
    if let Some(found) = above.map(|d| d.join(relative)).find(|p| p.exists()) {
        return Ok(found);
    }
    anyhow::bail!(
        "{} is neither here nor above the host-tools executable: run from the repository root, \
         set STGT_HOME to it, or name the file",
        relative.display()
    )
}

/// Fails unless `path` is (or links to) a regular file; `what` names it in the error.
pub fn regular(path: &Path, what: &str) -> Result<std::fs::Metadata> {
    let meta =
        std::fs::metadata(path).with_context(|| format!("reading {what} {}", path.display()))?;
    anyhow::ensure!(
        meta.is_file(),
        "{what} {} is not a regular file (a folder, FIFO or device cannot be read as one)",
        path.display()
    );
    Ok(meta)
}

/// The text of the regular file `path`, refused above `max` bytes (checked before reading and
/// while reading, so a file that grows meanwhile is caught too).
pub fn text(path: &Path, max: u64, what: &str) -> Result<String> {
    let len = regular(path, what)?.len();
    let too_big = || format!("{what} {} is larger than {max} bytes", path.display());
    anyhow::ensure!(len <= max, "{}", too_big());
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max + 1).read_to_string(&mut text))
        .with_context(|| format!("reading {what} {}", path.display()))?;
    anyhow::ensure!(text.len() as u64 <= max, "{}", too_big());
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_and_oversized_text_are_refused() {
        let dir = std::env::temp_dir().join(format!("stgt-input-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("fifo");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        // Would block for ever if opened.
        let e = text(&fifo, 100, "config").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let e = text(&dir, 100, "config").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        // A link to a character device (the test's own link, to the system's zero device).
        std::os::unix::fs::symlink("/dev/zero", dir.join("zero")).unwrap();
        let e = text(&dir.join("zero"), 100, "config")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        std::fs::write(dir.join("big.json"), vec![b' '; 101]).unwrap();
        let e = text(&dir.join("big.json"), 100, "config")
            .unwrap_err()
            .to_string();
        assert!(e.contains("larger than 100 bytes"), "{e}");
        std::fs::write(dir.join("ok.json"), b"{}").unwrap();
        assert_eq!(text(&dir.join("ok.json"), 100, "config").unwrap(), "{}");
    }
}
