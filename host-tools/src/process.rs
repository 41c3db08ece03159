//! Settings of the process itself that candle's CPU speed depends on, applied by re-executing
//! the binary (candle reads `RAYON_NUM_THREADS` at every matmul, and glibc reads `GLIBC_TUNABLES`
//! once at start; setting either in a running process would need `unsafe` `set_var`).

use anyhow::{Context, Result};

/// glibc's malloc kept from returning and re-faulting candle's large buffers every step: mmap only
/// above 32 MiB, never trim below 16 GiB, grow the heap 256 MiB at a time. Speed only; measured in
/// docs/PERFORMANCE.md, "Training defaults".
pub const MALLOC_TUNABLES: &str = "glibc.malloc.mmap_threshold=33554432:\
glibc.malloc.trim_threshold=17179869184:glibc.malloc.top_pad=268435456";

/// Re-runs this command with each of `vars` set that the environment does not set yet, and exits
/// with the child's status; returns at once if every one is set already, which is how the child
/// continues. A variable the user set wins.
pub fn rerun_with_defaults(vars: &[(&str, &str)], what: &str) -> Result<()> {
    let missing: Vec<(&str, &str)> = vars
        .iter()
        .copied()
        .filter(|(name, _)| std::env::var_os(name).is_none())
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    rerun(&missing, what).map(|never| match never {})
}

/// Re-runs this command with `vars` set and exits with the child's status (128 + the signal's
/// number if a signal ended it, as a shell reports it).
pub fn rerun(vars: &[(&str, &str)], what: &str) -> Result<std::convert::Infallible> {
    let exe = std::env::current_exe().context("locating the host-tools binary")?;
    let status = std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .envs(vars.iter().copied())
        .status()
        .with_context(|| format!("re-running {what} with {vars:?}"))?;
    #[cfg(unix)]
    if let Some(signal) = std::os::unix::process::ExitStatusExt::signal(&status) {
        std::process::exit(128 + signal);
    }
    std::process::exit(status.code().unwrap_or(1));
}
