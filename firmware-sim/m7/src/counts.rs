//! The measurement both Cortex-M7 images run (`main.rs` with the default model in RAM,
//! `bin/joint.rs` with the joint-token STGT and its larger decoder buffers in PSRAM): SysTick
//! read around the model parse, the decoder's start, each decoded frame and each drawn frame,
//! converted to instructions by the calibration loop, printed through semihosting.

use core::fmt::{self, Write};

use crate::cm::{self, Semihost};
use crate::{avatar, paint, reserved, sign};
use stgt_weights::ModelView;
use stgt_weights::avatar::{AvatarView, MAX_LODS};

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION: u32 = 1_000_000;
/// Bytes painted below the stack pointer: RAM above `.bss` is the stack, far more than this.
const PAINT: usize = 512 << 10;

static AVATAR_STORAGE: reserved::Reserved<avatar::Storage> =
    reserved::Reserved::new(avatar::Storage::new());

/// Why the run failed.
#[derive(Debug)]
pub enum Failure {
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

/// Runs [`run`] on the semihosting console; the exit status.
pub fn report(model: &[u8], decoder: Option<(&mut [f32], &mut [i8])>) -> i32 {
    let Some((f32s, i8s)) = decoder else {
        let _ = writeln!(Semihost, "stgt-m7: {}", Failure::Taken);
        return 1;
    };
    match run(&mut Semihost, model, f32s, i8s) {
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

/// Counts parsing `model`, decoding the firmware's word in the decoder buffers and drawing every
/// level of detail, and prints them.
fn run(
    out: &mut impl Write,
    model: &[u8],
    f32s: &mut [f32],
    i8s: &mut [i8],
) -> Result<(), Failure> {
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

    let (parsed, parse_stack) = paint::peak_stack(PAINT, || timed(|| ModelView::parse(model)));
    let (view, parse) = parsed?;
    let view = view.map_err(Failure::Model)?;

    // Decode: one tick reading after the start and after every frame.
    let mut marks = [0u32; sign::MAX_FRAMES + 1];
    let (signed, decode_stack) = paint::peak_stack(PAINT, || {
        let mut last = cm::systick();
        sign::sign_in(&view, None, sign::WORD, f32s, i8s, &mut |k| {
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
        "stgt-m7 counts: model_bytes={} frames={} start={start} frame_mean={mean} frame_max={max} \
         parse_stack={} decode_stack={} draw_stack={}",
        model.len(),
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
