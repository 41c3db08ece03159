//! The firmware's device path on a Cortex-M7, counted: the embedded default model decodes the
//! firmware's word and the embedded avatar is drawn at every level of detail, exactly as
//! `firmware-sim` does (the shared `../src/sign.rs` and `../src/avatar.rs`), with SysTick read
//! around the decoder's start, each decoded frame and each drawn frame.
//!
//! Under QEMU with `-icount shift=0` every executed instruction advances virtual time by 1 ns,
//! and SysTick counts that virtual time at the board's clock, so ticks are instructions times a
//! constant. The constant is measured first on a loop of known length (docs/DESIGN.md §11), so
//! every count printed is in instructions. The last line, `stgt-m7 counts: key=value ...`, is what
//! `firmware-sim --qemu` reads.
#![no_std]
#![no_main]

mod cm;
mod counts;

/// Shared with the std simulator, so both draw the same frame (this image calls `draw_lod` only).
#[allow(dead_code)]
#[path = "../../src/avatar.rs"]
mod avatar;
/// Stack painting, shared with the other builds.
#[path = "../../src/paint.rs"]
mod paint;
/// `static` working memory handed out once, shared with the freestanding build.
#[path = "../../src/reserved.rs"]
mod reserved;
/// Shared with the std simulator, so both decode the same word (this image calls `sign_in` only).
#[allow(dead_code)]
#[path = "../../src/sign.rs"]
mod sign;

/// The model file, in flash.
static MODEL: &[u8] = include!("../../embedded_model.rs");

/// The decoder's working memory (`sign::Storage`, all zero: `.bss`).
static SIGN_STORAGE: reserved::Reserved<sign::Storage> =
    reserved::Reserved::new(sign::Storage::new());

/// Called by `cm::reset`; the return value is the exit status.
fn main() -> i32 {
    counts::report(MODEL, SIGN_STORAGE.take().map(sign::Storage::parts))
}
