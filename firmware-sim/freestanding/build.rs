//! Link arguments for a binary without libc (DESIGN §11), and the sample model that
//! `../embedded_model.rs` embeds (see there for how to embed the real one instead).
//!
//! `rustc-link-arg-bins` applies the arguments to this package's binary only: put into RUSTFLAGS they
//! would also reach every build script (this one included), which then has no `_start` and fails to link.
//! - `-nostartfiles`: no crt1.o/crti.o; `rt::_start` is the entry point.
//! - `-static`: no dynamic loader, no `.interp`.
//! - `-no-pie`: a static PIE must relocate itself before running (glibc's `_dl_relocate_static_pie`
//!   does that in crt code we no longer link), so it would crash on its first absolute address.
//!
//! rustc already passes `-nodefaultlibs`, so libc is never on the link line: a dependency that needed
//! it would fail to link rather than pull it in silently.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for arg in ["-nostartfiles", "-static", "-no-pie"] {
        println!("cargo:rustc-link-arg-bins={arg}");
    }
    // The build script runs on the host with std, so it may use the writer; the binary's own
    // stgt-weights stays featureless (build-dependency features are resolved separately).
    let out = PathBuf::from(std::env::var("OUT_DIR")?).join("sample-model.stgt");
    let bytes = stgt_weights::ModelFile::sample()
        .to_bytes()
        .map_err(|e| format!("stgt-weights rejected its own sample model: {e}"))?;
    std::fs::write(&out, bytes)?;
    println!("cargo:rerun-if-changed=build.rs");
    Ok(())
}
