//! Link arguments for a binary without libc (docs/DESIGN.md §11).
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

fn main() {
    for arg in ["-nostartfiles", "-static", "-no-pie"] {
        println!("cargo:rustc-link-arg-bins={arg}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
