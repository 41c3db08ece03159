//! The same counts as `stgt-m7` for the joint-token STGT (`models/stgt.stgt`): 50 tokens per
//! frame and an int8 KV cache for its 160-frame window, 1.13 MB of decoder buffers, which live
//! in the AN500's 16 MiB PSRAM (`.psram`, zeroed at reset by `cm::init`) beside the board's 4 MiB
//! SRAM (an RT1170 holds them in its own 2 MiB: `firmware-sim --profile imxrt1170 --model
//! models/stgt.stgt`).
#![no_std]
#![no_main]

use stgt_firmware::reserved;
use stgt_m7::counts;

stgt_m7::entry!(main);

/// The joint-token model file, in flash.
static MODEL: &[u8] = include_bytes!("../../../../models/stgt.stgt");

/// f32 words of the decoder buffers: the joint-token plan for 24 glosses is 23,296.
const F32_WORDS: usize = 1 << 15;
/// int8 bytes: the plan is 1,036,992 (keys and values of 50 joints × 160 frames × 2 layers).
const I8_BYTES: usize = 1_040_000;

/// The decoder's working memory for this model.
struct Decoder {
    f32s: [f32; F32_WORDS],
    i8s: [i8; I8_BYTES],
}

// The section is NOLOAD and zeroed at reset, which is this static's all-zero initial value (the
// `Reserved` flag false, the buffers 0).
#[allow(unsafe_code)]
#[unsafe(link_section = ".psram")]
static DECODER: reserved::Reserved<Decoder> = reserved::Reserved::new(Decoder {
    f32s: [0.0; F32_WORDS],
    i8s: [0; I8_BYTES],
});

/// Called by the reset handler `stgt_m7::entry!` writes; the return value is the exit status.
fn main() -> i32 {
    counts::report(
        MODEL,
        DECODER.take().map(|d| (&mut d.f32s[..], &mut d.i8s[..])),
    )
}
