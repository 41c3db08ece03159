//! `verify.rs` without the signature check, so that the two images' code sizes differ by the
//! verifier alone (see `../verify.rs`).
#![no_std]
#![no_main]

#[path = "../cm.rs"]
mod cm;
#[path = "../verify.rs"]
mod verify;

/// Called by `cm::reset`; the return value is the exit status.
fn main() -> i32 {
    verify::run::<false>()
}
