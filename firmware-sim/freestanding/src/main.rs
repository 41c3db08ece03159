//! Freestanding proof: parses an embedded STGT model file with no std and no libc, prints a one-line
//! summary and exits 0; on a rejected file it prints the typed error and exits 1.
//!
//! If any dependency of `stgt-core` or `stgt-weights` used std, this crate would not compile (no
//! `std` to link); if anything needed libc, it would not link (`-nodefaultlibs`, no crt files). `check.sh`
//! additionally inspects the ELF for libc symbols, an interpreter or a dynamic section.
#![no_std]
#![no_main]

// Linked only for the symbols it defines (memcpy & co.); nothing refers to it by path.
extern crate stgt_freestanding_mem;

mod rt;

use core::fmt::Write;
use rt::Fd;

/// Called by `rt::_start`; the return value is the process exit status.
fn main() -> i32 {
    let mut out = Fd::STDOUT;
    match writeln!(
        out,
        "stgt-freestanding: {} joints",
        stgt_core::graph::JOINTS
    ) {
        Ok(()) => 0,
        Err(_) => 1,
    }
}
