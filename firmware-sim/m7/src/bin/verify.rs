//! Counts `stgt_weights::signed::verify` on the sealed default model (see `../verify.rs`).
#![no_std]
#![no_main]

#[path = "../cm.rs"]
mod cm;
#[path = "../verify.rs"]
mod verify;

/// Called by `cm::reset`; the return value is the exit status.
fn main() -> i32 {
    verify::run::<true>()
}
