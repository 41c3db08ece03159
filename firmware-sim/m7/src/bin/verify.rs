//! Counts `stgt_weights::signed::verify` on the sealed default model (see `stgt_m7::verify`).
#![no_std]
#![no_main]

use stgt_m7::verify;

stgt_m7::entry!(main);

/// Called by the reset handler `stgt_m7::entry!` writes; the return value is the exit status.
fn main() -> i32 {
    verify::run::<true>()
}
