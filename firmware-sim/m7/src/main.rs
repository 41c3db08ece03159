//! The firmware's device path on a Cortex-M7, counted: the embedded default model decodes the
//! firmware's word and the embedded avatar is drawn at every level of detail, exactly as
//! `firmware-sim` does (the shared `stgt_firmware::sign` and `stgt_firmware::avatar`), with SysTick
//! read around the decoder's start, each decoded frame and each drawn frame.
//!
//! Under QEMU with `-icount shift=0` every executed instruction advances virtual time by 1 ns,
//! and SysTick counts that virtual time at the board's clock, so ticks are instructions times a
//! constant. The constant is measured first on a loop of known length (docs/DESIGN.md §11), so
//! every count printed is in instructions. The last line, `stgt-m7 counts: key=value ...`, is what
//! `firmware-sim --qemu` reads.
#![no_std]
#![no_main]

use stgt_firmware::{reserved, sign};
use stgt_m7::counts;

stgt_m7::entry!(main);

/// The model file, in flash.
static MODEL: &[u8] = include!("../../embedded_model.rs");

/// The decoder's working memory (`sign::Storage`, all zero: `.bss`).
static SIGN_STORAGE: reserved::Reserved<sign::Storage> =
    reserved::Reserved::new(sign::Storage::new());

/// Called by the reset handler `stgt_m7::entry!` writes; the return value is the exit status.
fn main() -> i32 {
    counts::report(MODEL, SIGN_STORAGE.take().map(sign::Storage::parts))
}
