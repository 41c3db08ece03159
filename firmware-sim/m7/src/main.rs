//! The firmware's device path on a Cortex-M7, counted: the embedded default model decodes the
//! firmware's word and the embedded avatar is drawn at every level of detail, exactly as
//! `firmware-sim` does (the shared `../src/sign.rs` and `../src/avatar.rs`), with SysTick read
//! around the decoder's start, each decoded frame and each drawn frame.
//!
//! Under QEMU with `-icount shift=0` every executed instruction advances virtual time by 1 ns,
//! and SysTick counts that virtual time at the board's clock, so ticks are instructions times a
//! constant. The constant is measured first on a loop of known length (DESIGN §11), so every
//! count printed is in instructions. The last line, `stgt-m7 counts: key=value ...`, is what
//! `firmware-sim --qemu` reads.
#![no_std]
#![no_main]

mod cm;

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

use core::fmt::{self, Write};

use cm::Semihost;
use stgt_weights::ModelView;
use stgt_weights::avatar::{AvatarView, MAX_LODS};

/// The model file, in flash.
static MODEL: &[u8] = include!("../../embedded_model.rs");

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION: u32 = 1_000_000;
/// Bytes painted below the stack pointer: RAM above `.bss` is the stack, far more than this.
const PAINT: usize = 512 << 10;

static SIGN_STORAGE: reserved::Reserved<sign::Storage> =
    reserved::Reserved::new(sign::Storage::new());
static AVATAR_STORAGE: reserved::Reserved<avatar::Storage> =
    reserved::Reserved::new(avatar::Storage::new());

/// Why the run failed.
#[derive(Debug)]
enum Failure {
    Model(stgt_weights::Error),
    Avatar(stgt_weights::Error),
    Core(stgt_core::Error),
    Taken,
    /// An interval reached the counter's period, so its count would be ambiguous.
    TooLong,
    Write,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Model(e) => write!(f, "embedded model rejected: {e}"),
            Failure::Avatar(e) => write!(f, "embedded avatar rejected: {e}"),
            Failure::Core(e) => write!(f, "device path failed: {e}"),
            Failure::Taken => f.write_str("static storage taken twice"),
            Failure::TooLong => f.write_str("an interval exceeded the SysTick period"),
            Failure::Write => f.write_str("semihosting output failed"),
        }
    }
}

impl From<fmt::Error> for Failure {
    fn from(_: fmt::Error) -> Self {
        Failure::Write
    }
}

/// Ticks to instructions, from the calibration: `ticks · 2N / T_cal`.
#[derive(Debug, Clone, Copy)]
struct Scale {
    instructions: u64,
    ticks: u64,
}

impl Scale {
    fn of(self, ticks: u32) -> u64 {
        u64::from(ticks) * self.instructions / self.ticks.max(1)
    }
}

/// A measured stack size.
struct Bytes(Option<usize>);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => f.write_str("over"),
        }
    }
}

/// Called by `cm::reset`; the return value is the exit status.
fn main() -> i32 {
    match run(&mut Semihost) {
        Ok(()) => 0,
        Err(e) => {
            let _ = writeln!(Semihost, "stgt-m7: {e}");
            1
        }
    }
}

/// Ticks `f` takes, checked against the counter's period.
fn timed<R>(f: impl FnOnce() -> R) -> Result<(R, u32), Failure> {
    let t0 = cm::systick();
    let r = f();
    let dt = cm::elapsed(t0, cm::systick());
    if dt >= cm::PERIOD / 2 {
        return Err(Failure::TooLong);
    }
    Ok((r, dt))
}

fn run(out: &mut impl Write) -> Result<(), Failure> {
    cm::systick_start();
    let ((), cal) = timed(|| cm::known_loop(CALIBRATION))?;
    let scale = Scale {
        instructions: 2 * u64::from(CALIBRATION),
        ticks: u64::from(cal),
    };
    writeln!(
        out,
        "stgt-m7: calibration: {} instructions in {cal} SysTick ticks",
        scale.instructions
    )?;

    let (parsed, parse_stack) = paint::peak_stack(PAINT, || timed(|| ModelView::parse(MODEL)));
    let (view, parse) = parsed?;
    let view = view.map_err(Failure::Model)?;

    // Decode: one tick reading after the start and after every frame.
    let storage = SIGN_STORAGE.take().ok_or(Failure::Taken)?;
    let (f32s, i8s) = storage.parts();
    let mut marks = [0u32; sign::MAX_FRAMES + 1];
    let (signed, decode_stack) = paint::peak_stack(PAINT, || {
        let mut last = cm::systick();
        sign::sign_in(&view, sign::WORD, f32s, i8s, &mut |k| {
            let now = cm::systick();
            if let Some(m) = marks.get_mut(k) {
                *m = cm::elapsed(last, now);
            }
            last = now;
        })
    });
    let signed = signed.map_err(Failure::Core)?;
    if marks.iter().any(|&m| m >= cm::PERIOD / 2) {
        return Err(Failure::TooLong);
    }
    let frames = marks.get(1..=signed.frames).unwrap_or(&[]);
    let start = scale.of(marks.first().copied().unwrap_or(0));
    let total: u64 = frames.iter().map(|&t| scale.of(t)).sum();
    let max = frames.iter().map(|&t| scale.of(t)).max().unwrap_or(0);
    let mean = total / (frames.len().max(1) as u64);
    writeln!(
        out,
        "stgt-m7: decoded {} with the int8 decoder: {signed}",
        sign::WORD
    )?;
    writeln!(
        out,
        "stgt-m7: instructions: model parse {}, decoder start {start}, per frame mean {mean} max {max}, \
         {} frames {total}; peak stack: model parse {} bytes, decode {} bytes",
        scale.of(parse),
        signed.frames,
        Bytes(parse_stack),
        Bytes(decode_stack),
    )?;

    // Draw every level of detail of the embedded pose.
    let av = AvatarView::parse(avatar::AVATAR).map_err(Failure::Avatar)?;
    let storage = AVATAR_STORAGE.take().ok_or(Failure::Taken)?;
    let mut draws = [0u64; MAX_LODS];
    let mut draw_stack = None;
    for (lod, d) in draws.iter_mut().enumerate().take(av.lod_count()) {
        let mut state = stgt_core::ik::IkState::new();
        let mut buffers = storage.buffers();
        let (drawn, stack) = paint::peak_stack(PAINT, || {
            timed(|| avatar::draw_lod(&av, &avatar::FRAME, lod, &mut state, &mut buffers))
        });
        let (f, dt) = drawn?;
        let f = f.map_err(Failure::Core)?;
        *d = scale.of(dt);
        draw_stack = draw_stack.max(stack);
        writeln!(
            out,
            "stgt-m7: drew LOD {lod}: {} vertices, {} triangles, {} pixels written: {} instructions; \
             draw peak stack {} bytes",
            f.vertices,
            f.triangles,
            f.stats.pixels,
            *d,
            Bytes(stack),
        )?;
    }
    write!(
        out,
        "stgt-m7 counts: frames={} start={start} frame_mean={mean} frame_max={max} \
         parse_stack={} decode_stack={} draw_stack={}",
        signed.frames,
        Bytes(parse_stack),
        Bytes(decode_stack),
        Bytes(draw_stack),
    )?;
    for (lod, d) in draws.iter().enumerate().take(av.lod_count()) {
        write!(out, " draw{lod}={d}")?;
    }
    writeln!(out)?;
    Ok(())
}
