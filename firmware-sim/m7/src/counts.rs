//! The measurement both Cortex-M7 images run (`main.rs` with the default model in RAM,
//! `bin/joint.rs` with the joint-token STGT and its larger decoder buffers in PSRAM): SysTick
//! read around the model parse, the decoder's start, each decoded frame and each drawn frame,
//! converted to instructions by the calibration loop, printed through semihosting.

use core::fmt::{self, Write};

use crate::cm::{self, Semihost};
use stgt_firmware::{avatar, paint, reserved, sign};
use stgt_weights::ModelSlot;
use stgt_weights::avatar::{AvatarView, MAX_LODS};

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION: u32 = 1_000_000;
/// Bytes painted below the stack pointer: RAM above `.bss` is the stack, far more than this.
const PAINT: usize = 512 << 10;

static AVATAR_STORAGE: reserved::Reserved<avatar::Storage> =
    reserved::Reserved::new(avatar::Storage::new());
/// The decoder's bound blocks (`.bss`), so starting a decoder builds none of them on the stack.
static DECODER_STORAGE: reserved::Reserved<stgt_core::decode::DecoderStorage<'static>> =
    reserved::Reserved::new(stgt_core::decode::DecoderStorage::new());
/// The parsed model view, built in place (`.bss`), so the parse's stack holds none of it.
static MODEL_SLOT: reserved::Reserved<ModelSlot<'static>> =
    reserved::Reserved::new(ModelSlot::new());

/// Why the run failed.
#[derive(Debug)]
pub enum Failure {
    Model(stgt_weights::Error),
    Avatar(stgt_weights::Error),
    Font(stgt_weights::Error),
    Core(stgt_core::Error),
    Taken,
    /// An interval reached the counter's period, so its count would be ambiguous.
    TooLong,
    /// The DSP kernel's output differs from the scalar kernel's.
    KernelsDiffer {
        rows: usize,
        cols: usize,
        tokens: usize,
    },
    Write,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Model(e) => write!(f, "embedded model rejected: {e}"),
            Failure::Avatar(e) => write!(f, "embedded avatar rejected: {e}"),
            Failure::Font(e) => write!(f, "embedded caption font rejected: {e}"),
            Failure::Core(e) => write!(f, "device path failed: {e}"),
            Failure::Taken => f.write_str("static storage taken twice"),
            Failure::TooLong => f.write_str("an interval exceeded the SysTick period"),
            Failure::KernelsDiffer { rows, cols, tokens } => write!(
                f,
                "the ArmDsp kernel differs from the scalar one ({rows} × {cols}, {tokens} tokens)"
            ),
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
#[inline]
pub fn report(model: &'static [u8], decoder: Option<(&mut [f32], &mut [i8])>) -> i32 {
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
#[inline]
fn run(
    out: &mut impl Write,
    model: &'static [u8],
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

    let products = kernels_agree()?;
    writeln!(
        out,
        "stgt-m7: kernels agree: {products} int8 products, ArmDsp (SXTB16/SMLAD) against Scalar, bit for bit"
    )?;

    for (rows, cols, tokens) in [(64, 64, 1), (64, 64, 50), (256, 64, 50), (16, 32, 1)] {
        let (ticks, macs) = kernel_rate(rows, cols, tokens)?;
        let n = scale.of(ticks);
        writeln!(
            out,
            "stgt-m7: ArmDsp product {rows}×{cols} × {tokens} tokens: {n} instructions, {}.{:02} a MAC",
            n / macs,
            n * 100 / macs % 100
        )?;
    }

    let slot = MODEL_SLOT.take().ok_or(Failure::Taken)?;
    let blocks = DECODER_STORAGE.take().ok_or(Failure::Taken)?;
    let (parsed, parse_stack) = paint::peak_stack(PAINT, move || timed(move || slot.parse(model)));
    let (view, parse) = parsed?;
    let view = view.map_err(Failure::Model)?;

    // Decode: one tick reading after the start and after every frame.
    let mut marks = [0u32; sign::MAX_FRAMES + 1];
    let mut start_ops = [0u32; stgt_core::profile::OPS];
    stgt_core::profile::reset();
    let (signed, decode_stack) = paint::peak_stack(PAINT, || {
        let mut last = cm::systick();
        sign::sign_in(view, blocks, None, sign::WORD, f32s, i8s, &mut |k| {
            let now = cm::systick();
            if let Some(m) = marks.get_mut(k) {
                *m = cm::elapsed(last, now);
            }
            if k == 0 {
                // The start's per-op totals, then the frames' from zero.
                start_ops = stgt_core::profile::totals();
                stgt_core::profile::reset();
            }
            last = now;
        })
    });
    let signed = signed.map_err(Failure::Core)?;
    print_ops(out, scale, "start", &start_ops, 1)?;
    print_ops(
        out,
        scale,
        "decode",
        &stgt_core::profile::totals(),
        signed.frames,
    )?;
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
    let mut starts = [0u64; MAX_LODS];
    let mut draw_stack = None;
    for (lod, (d, st)) in draws
        .iter_mut()
        .zip(starts.iter_mut())
        .enumerate()
        .take(av.lod_count())
    {
        let mut state = stgt_core::ik::IkState::new();
        let mut buffers = storage.buffers();
        stgt_core::profile::reset();
        // Ticks at the call, after the pipeline's start (once per level on a device) and after
        // the frame (before the checksum only the simulator compares).
        let mut marks = [0u32; 3];
        let mut k = 0;
        let (drawn, stack) = paint::peak_stack(PAINT, || {
            marks[0] = cm::systick();
            avatar::draw_lod_marked(
                &av,
                &avatar::FRAME,
                lod,
                &mut state,
                &mut buffers,
                None,
                &mut || {
                    k += 1;
                    if let Some(m) = marks.get_mut(k) {
                        *m = cm::systick();
                    }
                },
            )
        });
        let f = drawn.map_err(Failure::Core)?;
        let (start_ticks, frame_ticks) = (
            cm::elapsed(marks[0], marks[1]),
            cm::elapsed(marks[1], marks[2]),
        );
        if k != 2 || start_ticks.max(frame_ticks) >= cm::PERIOD / 2 {
            return Err(Failure::TooLong);
        }
        *st = scale.of(start_ticks);
        *d = scale.of(frame_ticks);
        print_ops(out, scale, "draw", &stgt_core::profile::totals(), 1)?;
        draw_stack = draw_stack.max(stack);
        writeln!(
            out,
            "stgt-m7: drew LOD {lod}: {} vertices, {} triangles, {} pixels written, framebuffer \
             FNV-1a {:08x}: {} instructions a frame (pipeline start {}); draw peak stack {} bytes",
            f.vertices,
            f.triangles,
            f.stats.pixels,
            f.checksum,
            *d,
            *st,
            Bytes(stack),
        )?;
    }
    let caption = count_caption(out, scale, &mut storage.buffers())?;
    write!(
        out,
        "stgt-m7 counts: model_bytes={} frames={} start={start} frame_mean={mean} frame_max={max} \
         parse_stack={} decode_stack={} draw_stack={} caption={caption}",
        model.len(),
        signed.frames,
        Bytes(parse_stack),
        Bytes(decode_stack),
        Bytes(draw_stack),
    )?;
    for (lod, d) in draws.iter().enumerate().take(av.lod_count()) {
        write!(out, " draw{lod}={d}")?;
    }
    for (lod, d) in starts.iter().enumerate().take(av.lod_count()) {
        write!(out, " draw_start{lod}={d}")?;
    }
    writeln!(out)?;
    Ok(())
}

/// Counts captioning a frame: the strip with the firmware's word, its third letter highlighted,
/// drawn into each band of the frame in turn as the band sink does (bands above the strip return
/// at once). Prints the strip and the instructions; returns them.
#[inline]
fn count_caption(
    out: &mut impl Write,
    scale: Scale,
    buffers: &mut avatar::Buffers<'_>,
) -> Result<u64, Failure> {
    use stgt_core::raster::{Caption, CaptionStyle, Color, Target};
    let font = stgt_weights::font::FontView::parse(avatar::FONT).map_err(Failure::Font)?;
    let caption = Caption {
        font: &font,
        text: sign::WORD,
        highlight: 2..3,
        style: CaptionStyle::for_height(avatar::HEIGHT),
    };
    let mut band = Target::band(
        avatar::WIDTH,
        avatar::HEIGHT,
        avatar::BAND_ROWS,
        Color::Rgb565(&mut *buffers.color),
        &mut *buffers.depth,
    )
    .map_err(Failure::Core)?;
    let (drawn, ticks) = timed(|| {
        let mut glyphs = 0;
        let mut top = 0;
        while top < avatar::HEIGHT {
            band.set_top(top);
            glyphs += caption.draw(&mut band)?.glyphs;
            top += band.rows();
        }
        Ok::<_, stgt_core::Error>(glyphs)
    })?;
    let glyphs = drawn.map_err(Failure::Core)?;
    let n = scale.of(ticks);
    writeln!(
        out,
        "stgt-m7: captioned {} ({glyphs} glyphs, a {}-row strip, font {} bytes in flash): {n} \
         instructions a frame",
        sign::WORD,
        caption.rows(),
        avatar::FONT.len()
    )?;
    Ok(n)
}

/// With the `op-profile` feature: the instructions per frame of every op with a nonzero total in
/// `totals`, over `frames` frames, on one line (`stgt-m7 ops <what>: op=n ...`).
#[inline]
fn print_ops(
    out: &mut impl Write,
    scale: Scale,
    what: &str,
    totals: &[u32; stgt_core::profile::OPS],
    frames: usize,
) -> Result<(), Failure> {
    if !cfg!(feature = "op-profile") {
        return Ok(());
    }
    write!(out, "stgt-m7 ops {what}:")?;
    for (op, &ticks) in stgt_core::profile::Op::ALL.iter().zip(totals) {
        if ticks > 0 {
            let per_frame = scale.of(ticks) / (frames.max(1) as u64);
            write!(out, " {}={per_frame}", op.name())?;
        }
    }
    writeln!(out)?;
    Ok(())
}

/// Runs the DSP and the scalar kernels on the same fixed-seed products (every tail length, the
/// int8 extremes −128 and 127 mixed in, plain and accumulating) and compares the bits: the real
/// `SXTB16`/`SMLAD` against the reference, which the host tests cannot do. The count of products.
#[inline]
fn kernels_agree() -> Result<usize, Failure> {
    use stgt_core::quant::{Kernel, QMatrix, Scales, XScale, matmul_accumulate_with, matmul_with};
    const ROWS: usize = 9;
    const COLS: usize = 67;
    const TOKENS: usize = 3;
    let mut rng = stgt_core::hash::SplitMix64::new(0x4D37_0001);
    let mut products = 0;
    for cols in 0..=COLS {
        let rows = 1 + (cols % ROWS);
        let tokens = 1 + (cols % TOKENS);
        let mut w = [0i8; ROWS * COLS];
        let mut x = [0i8; TOKENS * COLS];
        #[allow(clippy::cast_possible_truncation)]
        for (i, v) in w.iter_mut().chain(x.iter_mut()).enumerate() {
            *v = match i % 11 {
                0 => -128,
                1 => 127,
                _ => rng.next_u64() as i8,
            };
        }
        let scales = [0.013f32, 0.021, 0.0007, 1.5, 0.25, 0.003, 0.9, 0.011, 0.05];
        let w = w.get(..rows * cols).unwrap_or_default();
        let x = x.get(..tokens * cols).unwrap_or_default();
        let m = QMatrix::new(
            w,
            Scales::PerChannel(scales.get(..rows).unwrap_or_default()),
            rows,
            cols,
        )
        .map_err(Failure::Core)?;
        let bias = [0.5f32, -0.25, 1.0, 0.0, -2.0, 0.125, 3.0, -0.75, 0.0625];
        let bias = bias.get(..rows);
        let mut want = [0f32; ROWS * TOKENS];
        let mut got = [0f32; ROWS * TOKENS];
        let (want, got) = (&mut want[..rows * tokens], &mut got[..rows * tokens]);
        matmul_with(Kernel::Scalar, &m, x, tokens, 0.037, bias, want).map_err(Failure::Core)?;
        matmul_with(Kernel::ArmDsp, &m, x, tokens, 0.037, bias, got).map_err(Failure::Core)?;
        let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits());
        if !same(want, got) {
            return Err(Failure::KernelsDiffer { rows, cols, tokens });
        }
        // Accumulating with one scale per token, as the decoder's residual pass does.
        let per_token = XScale::Token([0.5f32, 0.031, 0.0007].get(..tokens).unwrap_or_default());
        matmul_accumulate_with(Kernel::Scalar, &m, x, tokens, per_token, want)
            .map_err(Failure::Core)?;
        matmul_accumulate_with(Kernel::ArmDsp, &m, x, tokens, per_token, got)
            .map_err(Failure::Core)?;
        if !same(want, got) {
            return Err(Failure::KernelsDiffer { rows, cols, tokens });
        }
        products += 2;
    }
    Ok(products)
}

/// Ticks of one `rows × cols` int8 product over `tokens` activation rows with the DSP kernel
/// (epilogue and argument checks included), and its MACs: the kernel's rate on its own.
#[inline]
fn kernel_rate(rows: usize, cols: usize, tokens: usize) -> Result<(u32, u64), Failure> {
    use stgt_core::quant::{Kernel, QMatrix, Scales, matmul_with};
    const MAX: usize = 256 * 64;
    let mut w = [0i8; MAX];
    let mut x = [0i8; 50 * 64];
    let mut y = [0f32; 50 * 256];
    let mut rng = stgt_core::hash::SplitMix64::new(0x4D37_0002);
    #[allow(clippy::cast_possible_truncation)]
    for v in w.iter_mut().chain(x.iter_mut()) {
        *v = rng.next_u64() as i8;
    }
    let m = QMatrix::new(
        w.get(..rows * cols).unwrap_or_default(),
        Scales::PerTensor(0.01),
        rows,
        cols,
    )
    .map_err(Failure::Core)?;
    let (x, y) = (
        x.get(..tokens * cols).unwrap_or_default(),
        y.get_mut(..tokens * rows).unwrap_or_default(),
    );
    let (r, ticks) = timed(|| matmul_with(Kernel::ArmDsp, &m, x, tokens, 0.02, None, y))?;
    r.map_err(Failure::Core)?;
    Ok((ticks, (rows * cols * tokens) as u64))
}
