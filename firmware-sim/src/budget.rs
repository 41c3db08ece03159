//! What a model, an avatar level of detail and a 320×240 RGB565 image drawn in bands cost on a device:
//! measured here where it can be (bytes, plans, painted stack, heap calls, MACs, vertices,
//! pixels), estimated from the profile's cost model where it cannot (time).
//!
//! [`measure`] runs the device path (decode the word, draw a frame) once on a thread with a
//! known stack, with the counting allocator armed around it: start-up (parsing, reserving
//! buffers, spawning that thread) may allocate, the device path may not. [`Estimate::new`] turns
//! the counts into time on a profile and checks that everything fits it.

use std::fmt::Write as _;
use std::path::PathBuf;

use stgt_core::decode::MemoryPlan;
use stgt_core::ik::IkState;
use stgt_core::raster::DrawStats;
use stgt_firmware::avatar::{self, BAND_ROWS, HEIGHT, WIDTH};
use stgt_firmware::{paint, sign};
use stgt_weights::ModelView;
use stgt_weights::avatar::AvatarView;

use crate::heap;
use crate::macs::{self, Macs};
use crate::profile::Profile;
use crate::qemu::Counts;

/// Bytes painted below the stack pointer of the measuring thread.
const PAINT: usize = 4 << 20;
/// The measuring thread's stack: the painted range plus room for the thread's own frames.
const THREAD_STACK: usize = 16 << 20;
/// Where [`measure`] paints the stack.
const HOST_STACK: &str = "this host std build";
/// One decoded frame kept for playback (50 joints × 3 f32), when the word is decoded ahead.
const FRAME_BYTES: usize = stgt_core::graph::JOINTS * 3 * 4;

/// A bundled model.
#[derive(Debug, Clone, Copy)]
pub struct Model {
    /// Its path in the repository.
    pub path: &'static str,
    /// The decoder kind.
    pub kind: &'static str,
    /// The file.
    pub bytes: &'static [u8],
}

/// Both bundled models: the default the firmware embeds and the joint-token STGT.
pub const MODELS: [Model; 2] = [
    Model {
        path: "models/default.stgt",
        kind: "frame-token",
        bytes: crate::MODEL,
    },
    Model {
        path: "models/stgt.stgt",
        kind: "joint-token",
        bytes: include_bytes!("../../models/stgt.stgt"),
    },
];

/// Where the code size came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Code {
    /// Flash bytes of code and constants, without the embedded model and avatar.
    pub bytes: usize,
    /// The image it was read from.
    pub image: String,
}

/// Everything [`measure`] found.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The model.
    pub model: Model,
    /// Level of detail drawn, and how many the avatar has.
    pub lod: usize,
    /// Levels in the avatar file.
    pub lods: usize,
    /// The word, with its language in brackets when one was given.
    pub word: String,
    /// Code and constants, from a built firmware image, if one was found.
    pub code: Option<Code>,
    /// The avatar file with only this level's index list (the others' bytes left out).
    pub avatar_flash: usize,
    /// The model's plan for [`sign::MAX_GLOSSES`] glosses.
    pub plan: MemoryPlan,
    /// Whether the decoder ran in this build's static storage (else in buffers of the plan's size
    /// reserved at start-up: the plan is larger than the static storage).
    pub static_decoder: bool,
    /// Avatar working buffers for its vertices and this level's triangles, bytes.
    pub avatar_ram: usize,
    /// Colour (RGB565) and depth (u16), bytes.
    pub framebuffer: usize,
    /// Painted peak stack of parsing the model (start-up), decoding the word and drawing a frame.
    pub stack: [Option<usize>; 3],
    /// Which build [`Measured::stack`] was painted in.
    pub stack_source: &'static str,
    /// Heap calls during the device path.
    pub heap_calls: usize,
    /// The model's frame rate (its header's `fps`): the word plays at it, each decoded frame drawn
    /// once, so a frame's period is `1 / fps` (80 ms for the bundled 12.5 fps models).
    pub fps: f64,
    /// Frames decoded, and whether the counter ended them.
    pub frames: usize,
    /// See [`Measured::frames`].
    pub ended: bool,
    /// int8 MACs of the word.
    pub macs: Macs,
    /// Vertices skinned per frame.
    pub vertices: usize,
    /// Triangles of this level.
    pub triangles: usize,
    /// Raster statistics of the drawn frame.
    pub stats: DrawStats,
}

impl Measured {
    /// Decoder working memory, bytes.
    pub fn decoder_ram(&self) -> usize {
        self.plan.f32_words * 4 + self.plan.i8_bytes
    }

    /// The largest painted stack (parse, decode and draw run one after the other).
    pub fn stack_peak(&self) -> Option<usize> {
        self.stack.iter().flatten().copied().max()
    }
}

/// Avatar working memory per vertex of a level (`FramePlan::mesh_bytes` of one vertex), for
/// saying how many vertices the rest of a part's RAM leaves room for.
fn bytes_per_vertex() -> usize {
    stgt_core::avatar::FramePlan {
        vertices: 1,
        chunks: 0,
        derived_normals: 0,
        width: WIDTH,
        height: HEIGHT,
    }
    .mesh_bytes()
}

/// A built firmware image's code size: the Cortex-M7 image (`m7/`) if built, else the
/// freestanding x86-64 one.
fn code_size() -> Option<Code> {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let [m7, _] = crate::qemu::images();
    let images = [
        m7,
        crate::qemu::target_dir("freestanding").join("release/stgt-freestanding"),
    ];
    images.iter().find_map(|path| {
        let bytes = std::fs::read(path).ok()?;
        let loaded = usize::try_from(crate::elf::loaded_bytes(&bytes)?).ok()?;
        // Both images embed the default model and the avatar; what remains is code and constants.
        let files = crate::MODEL.len() + avatar::AVATAR.len();
        Some(Code {
            bytes: loaded.saturating_sub(files),
            image: path
                .strip_prefix(here.parent().unwrap_or(&here))
                .unwrap_or(path)
                .display()
                .to_string(),
        })
    })
}

/// What the device path produced on the measuring thread.
struct Run<'w> {
    /// Whether the counter ended every word, or the word that failed.
    signed: Result<bool, (&'w str, stgt_core::Error)>,
    frame: Result<avatar::Frame, stgt_core::Error>,
    stack: [Option<usize>; 3],
}

/// The words of `text` as a device signs them, one decode each: split at white space, hyphens,
/// dashes, slashes and sentence punctuation, as `host-tools sign` splits them.
pub fn words(text: &str) -> Vec<&str> {
    const BREAKS: [char; 12] = [
        '-', '\u{2010}', '\u{2011}', '\u{2013}', '\u{2014}', '/', ',', ';', ':', '.', '!', '?',
    ];
    text.split(|c: char| c.is_whitespace() || BREAKS.contains(&c))
        .filter(|w| !w.is_empty())
        .collect()
}

/// Measures decoding `text` (a word or a sentence, one decode per [`words`] word, in the same
/// static storage) with `model` and drawing the bundled avatar at `lod`. A later word's decoder
/// start is counted into its first frame: playback is already running when it starts.
///
/// Errors: one line naming what failed (a model or avatar rejected, a letter unknown, a level
/// the avatar lacks, no word at all).
pub fn measure(
    model: Model,
    language: Option<&str>,
    text: &str,
    lod: usize,
) -> Result<Measured, String> {
    let words = words(text);
    if words.is_empty() {
        return Err(format!("--text {text:?}: no word to sign"));
    }
    let view =
        ModelView::parse(model.bytes).map_err(|e| format!("{} rejected: {e}", model.path))?;
    let plan = MemoryPlan::for_model(&view, sign::MAX_GLOSSES).map_err(|e| e.to_string())?;
    let av = AvatarView::parse(avatar::AVATAR).map_err(|e| format!("avatar rejected: {e}"))?;
    if lod >= av.lod_count() {
        return Err(format!(
            "the avatar has levels of detail 0 to {}, not {lod}",
            av.lod_count().saturating_sub(1)
        ));
    }
    // What `avatar::Buffers` and the band hold per frame (the rest mesh stays in flash).
    let frame_plan = stgt_core::avatar::FramePlan::for_avatar(&av, lod, WIDTH, HEIGHT)
        .map_err(|e| format!("avatar buffers: {e}"))?;
    // Start-up: take the static storage, or reserve buffers of the plan's size once.
    let mut sign_storage = crate::SIGN_STORAGE
        .lock()
        .map_err(|_| "decoder storage poisoned".to_string())?;
    let static_decoder = plan.f32_words <= sign::F32_WORDS && plan.i8_bytes <= sign::I8_BYTES;
    let (mut f32_heap, mut i8_heap) = if static_decoder {
        (Vec::new(), Vec::new())
    } else {
        (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes])
    };
    let (f32s, i8s) = if static_decoder {
        sign_storage.parts()
    } else {
        (&mut f32_heap[..], &mut i8_heap[..])
    };
    let mut avatar_storage = crate::AVATAR_STORAGE
        .lock()
        .map_err(|_| "avatar storage poisoned".to_string())?;
    let mut buffers = avatar_storage.buffers();
    let mut state = IkState::new();
    // Frames each word decoded (allocated here: the decode is counted for heap calls).
    let mut word_frames = vec![0usize; words.len()];
    // The view is parsed in place, as a firmware parses into its `static` slot, and the decoder's
    // blocks are bound into storage of their own, as into a firmware's `static`.
    let mut slot = Box::new(stgt_weights::ModelSlot::new());
    let mut blocks = Box::new(stgt_core::decode::DecoderStorage::new());

    let (run, heap_calls) = std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(THREAD_STACK)
            .spawn_scoped(s, || {
                // Parsing is start-up (outside the count), but its stack is part of the budget.
                let (_, parse_stack) =
                    paint::peak_stack(PAINT, || slot.parse(model.bytes).map(|v| v.tensors().len()));
                heap::count(|| {
                    let (signed, decode_stack) = paint::peak_stack(PAINT, || {
                        let mut ended = true;
                        for (word, frames) in words.iter().zip(word_frames.iter_mut()) {
                            let signed = sign::sign_in(
                                &view,
                                &mut blocks,
                                language,
                                word,
                                f32s,
                                i8s,
                                &mut |_| {},
                            )
                            .map_err(|e| (*word, e))?;
                            *frames = signed.frames;
                            ended &= signed.ended;
                        }
                        Ok(ended)
                    });
                    let (frame, draw_stack) = paint::peak_stack(PAINT, || {
                        avatar::draw_lod(&av, &avatar::FRAME, lod, &mut state, &mut buffers)
                    });
                    Run {
                        signed,
                        frame,
                        stack: [parse_stack, decode_stack, draw_stack],
                    }
                })
            })
            .map_err(|e| format!("cannot start the measuring thread: {e}"))?
            .join()
            .map_err(|_| "the measuring thread panicked".to_string())
    })?;
    let ended = run
        .signed
        .map_err(|(word, e)| format!("decoding {word} failed: {e}"))?;
    let frame = run.frame.map_err(|e| format!("avatar frame failed: {e}"))?;
    let mut macs = Macs {
        start: 0,
        frames: Vec::new(),
    };
    for (i, (word, &frames)) in words.iter().zip(&word_frames).enumerate() {
        let m = macs::count(&view, language, word, frames)
            .map_err(|e| format!("counting MACs failed: {e}"))?;
        if i == 0 {
            macs.start = m.start;
            macs.frames = m.frames;
        } else {
            let first = macs.frames.len();
            macs.frames.extend(m.frames);
            if let Some(f) = macs.frames.get_mut(first) {
                *f += m.start;
            }
        }
    }

    Ok(Measured {
        model,
        lod,
        lods: av.lod_count(),
        word: match language {
            Some(l) => format!("{text} ({l})"),
            None => text.to_string(),
        },
        code: code_size(),
        // The whole file: every level is in it, and it is read in place.
        avatar_flash: avatar::AVATAR.len(),
        plan,
        static_decoder,
        avatar_ram: frame_plan.mesh_bytes(),
        framebuffer: frame_plan.band_bytes(BAND_ROWS),
        stack: run.stack,
        stack_source: HOST_STACK,
        heap_calls,
        fps: f64::from(view.config().fps),
        frames: macs.frames.len(),
        ended,
        macs,
        vertices: frame.vertices,
        triangles: frame.triangles,
        stats: frame.stats,
    })
}

/// How the word plays on the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Playback {
    /// Each frame is decoded and drawn within its period; playback starts after the first.
    RealTime {
        /// Seconds from the request to the first frame on screen.
        first_frame: f64,
    },
    /// Frames take longer than their period to decode: decoding runs ahead, playback waits.
    DecodeAhead {
        /// Seconds from the request until playback can start and never stall.
        latency: f64,
    },
    /// Drawing alone takes longer than a frame period.
    TooSlow {
        /// Frames per second the renderer reaches.
        fps: f64,
    },
}

/// Something the profile cannot hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Overflow {
    /// `flash` or `RAM`.
    pub what: &'static str,
    /// Bytes needed and what they are.
    pub needed: usize,
    /// See [`Overflow::needed`].
    pub parts: String,
    /// Bytes the profile has.
    pub available: usize,
}

/// The measured counts on one profile.
#[derive(Debug, Clone)]
pub struct Estimate<'a> {
    /// The measurement.
    pub m: &'a Measured,
    /// The profile.
    pub p: &'a Profile,
    /// Estimated cycles: decoder start, mean decoded frame, one drawn frame.
    pub cycles: [f64; 3],
    /// Seconds: encoder start, mean and worst decoded frame, one drawn frame, the whole word.
    pub start: f64,
    /// See [`Estimate::start`].
    pub decode_mean: f64,
    /// See [`Estimate::start`].
    pub decode_max: f64,
    /// See [`Estimate::start`].
    pub draw: f64,
    /// See [`Estimate::start`].
    pub word: f64,
    /// How the word plays.
    pub playback: Playback,
    /// Flash needed (code, model, avatar at this level).
    pub flash: usize,
    /// RAM needed: the sum of [`Estimate::ram_parts`].
    pub ram: usize,
    /// What the RAM holds, each part once: the report, its JSON and the overflow line all list
    /// these, so their sums agree.
    pub ram_parts: RamParts,
    /// What does not fit.
    pub overflows: Vec<Overflow>,
}

/// The RAM a configuration needs, by part (bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RamParts {
    /// The decoder's plan (f32 words and int8 bytes).
    pub decoder: usize,
    /// The parsed model view.
    pub view: usize,
    /// The avatar's per-frame buffers.
    pub avatar: usize,
    /// One band of colour and depth (the frame is drawn band by band).
    pub framebuffer: usize,
    /// The IK state carried between frames.
    pub ik: usize,
    /// The painted peak stack.
    pub stack: usize,
    /// Frames decoded ahead of playback (0 when it plays in real time).
    pub decoded_frames: usize,
}

impl RamParts {
    /// Their sum.
    pub fn total(&self) -> usize {
        self.decoder
            + self.view
            + self.avatar
            + self.framebuffer
            + self.ik
            + self.stack
            + self.decoded_frames
    }
}

impl std::fmt::Display for RamParts {
    /// `decoder plan D + model view V + …`, each part named once.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "decoder plan {} + model view {} + avatar buffers {} + band buffer {} + IK state {} + \
             stack {}",
            self.decoder, self.view, self.avatar, self.framebuffer, self.ik, self.stack
        )?;
        if self.decoded_frames > 0 {
            write!(f, " + decoded frames {}", self.decoded_frames)?;
        }
        Ok(())
    }
}

impl<'a> Estimate<'a> {
    /// Applies `p`'s cost model to `m` and checks its memory.
    #[allow(clippy::cast_precision_loss)] // counts far below 2^52
    pub fn new(m: &'a Measured, p: &'a Profile) -> Self {
        let c = &p.cost;
        let hz = p.clock_hz as f64;
        let mac_cycles = |macs: u64| macs as f64 / c.macs_per_cycle;
        let mac_s = |macs: u64| mac_cycles(macs) / hz;
        let draw_cycles = m.vertices as f64 * c.cycles_per_vertex
            + m.triangles as f64 * c.cycles_per_triangle
            + m.stats.pixels as f64 * c.cycles_per_pixel
            + (WIDTH * HEIGHT) as f64 * c.cycles_per_clear;
        let draw = draw_cycles / hz;
        let decode: Vec<f64> = m.macs.frames.iter().map(|&n| mac_s(n)).collect();
        // The decoder's start also zeroes its whole plan (the KV caches above all).
        let start_cycles =
            mac_cycles(m.macs.start) + m.decoder_ram() as f64 / c.fill_bytes_per_cycle;
        let start = start_cycles / hz;
        let period = 1.0 / m.fps;
        // The decoding core's spare time per period once playback runs: all of it where another
        // core draws, else what drawing leaves. Frame k (from 0) must be decoded by
        // `latency + k·period`; decoding alone before playback, then in the spare time.
        let spare = if p.cores >= 2 { period } else { period - draw };
        let mut done = start;
        let mut latency = 0.0f64;
        for (k, d) in decode.iter().enumerate() {
            done += d;
            latency = latency.max(done - k as f64 * spare);
        }
        let first_frame = start + decode.first().copied().unwrap_or(0.0) + draw;
        let decode_max = decode.iter().copied().fold(0.0, f64::max);
        let playback = if draw > period {
            Playback::TooSlow { fps: 1.0 / draw }
        } else if decode_max <= spare {
            Playback::RealTime { first_frame }
        } else {
            Playback::DecodeAhead {
                latency: latency + draw,
            }
        };
        let code = m.code.as_ref().map_or(0, |c| c.bytes);
        let flash = code + m.model.bytes.len() + m.avatar_flash;
        let ahead = match playback {
            Playback::DecodeAhead { .. } => m.frames * FRAME_BYTES,
            _ => 0,
        };
        let ram_parts = RamParts {
            decoder: m.decoder_ram(),
            view: size_of::<ModelView<'static>>(),
            avatar: m.avatar_ram,
            framebuffer: m.framebuffer,
            ik: size_of::<IkState>(),
            stack: m.stack_peak().unwrap_or(0),
            decoded_frames: ahead,
        };
        let ram = ram_parts.total();
        let mut overflows = Vec::new();
        if ram > p.ram {
            overflows.push(Overflow {
                what: "RAM",
                needed: ram,
                parts: ram_parts.to_string(),
                available: p.ram,
            });
            // What the rest leaves for the avatar: the vertex count a smaller mesh must keep to.
            let rest = ram - m.avatar_ram;
            let room = p.ram.saturating_sub(rest) / bytes_per_vertex();
            if let Some(o) = overflows.last_mut() {
                let _ = write!(
                    o.parts,
                    "; the rest leaves room for an avatar of {room} vertices (this level skins {})",
                    m.vertices
                );
            }
        }
        if let Some(have) = p.flash
            && flash > have
        {
            overflows.push(Overflow {
                what: "flash",
                needed: flash,
                parts: format!(
                    "code {code} + model {} + avatar LOD {} {}",
                    m.model.bytes.len(),
                    m.lod,
                    m.avatar_flash
                ),
                available: have,
            });
        }
        Estimate {
            m,
            p,
            cycles: [start_cycles, mac_cycles(m.macs.mean()), draw_cycles],
            start,
            decode_mean: mac_s(m.macs.mean()),
            decode_max,
            draw,
            word: start + decode.iter().sum::<f64>() + m.frames as f64 * draw,
            playback,
            flash,
            ram,
            ram_parts,
            overflows,
        }
    }

    /// The one line that says what overflows, if anything does.
    pub fn overflow_line(&self) -> Option<String> {
        if self.overflows.is_empty() {
            return None;
        }
        let what: Vec<String> = self
            .overflows
            .iter()
            .map(|o| {
                format!(
                    "{} needs {} bytes ({}) but {} has {}",
                    o.what, o.needed, o.parts, self.p.name, o.available
                )
            })
            .collect();
        Some(format!(
            "{} with avatar LOD {} does not fit {}: {}",
            self.m.model.path,
            self.m.lod,
            self.p.name,
            what.join("; ")
        ))
    }
}

fn ms(s: f64) -> String {
    format!("{:.1} ms", s * 1e3)
}

fn stack_text(s: Option<usize>) -> String {
    s.map_or("more than the painted range".to_string(), |n| {
        format!("{n} bytes")
    })
}

impl std::fmt::Display for Playback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Playback::RealTime { first_frame } => {
                write!(f, "real time, first frame after {}", ms(first_frame))
            }
            Playback::DecodeAhead { latency } => write!(
                f,
                "not real time: decode ahead, playback starts after {}",
                ms(latency)
            ),
            Playback::TooSlow { fps } => {
                write!(f, "not real time: drawing alone reaches {fps:.1} fps")
            }
        }
    }
}

impl std::fmt::Display for Estimate<'_> {
    /// The report of `firmware-sim --profile NAME`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (m, p) = (self.m, self.p);
        writeln!(f, "profile {}: {}", p.name, p.part)?;
        writeln!(f, "  cost model: {}", p.cost.source)?;
        writeln!(
            f,
            "  model {} ({}), avatar LOD {} of {}, word {}",
            m.model.path, m.model.kind, m.lod, m.lods, m.word
        )?;
        let code = m.code.as_ref().map_or_else(
            || "code not measured (no firmware image built)".to_string(),
            |c| format!("code {} (from {})", c.bytes, c.image),
        );
        writeln!(
            f,
            "  flash: {} bytes = {code} + model {} + avatar LOD {} {}{}",
            self.flash,
            m.model.bytes.len(),
            m.lod,
            m.avatar_flash,
            p.flash
                .map_or(" (storage: file system)".to_string(), |h| format!(
                    " of {h}"
                ))
        )?;
        writeln!(
            f,
            "  RAM: {} bytes of {} = {} (decoder plan: {} f32 words + {} i8 bytes, {}; band buffer \
             320x{} RGB565 + z, the 320x240 image drawn in {} bands)",
            self.ram,
            p.ram,
            self.ram_parts,
            m.plan.f32_words,
            m.plan.i8_bytes,
            if m.static_decoder {
                "in static storage"
            } else {
                "reserved at start-up"
            },
            BAND_ROWS,
            HEIGHT.div_ceil(BAND_ROWS),
        )?;
        writeln!(
            f,
            "  peak stack (painted in {}): model parse {}, decode {}, draw {}{}",
            m.stack_source,
            stack_text(m.stack[0]),
            stack_text(m.stack[1]),
            stack_text(m.stack[2]),
            if m.stack_source == HOST_STACK && p.part.contains("Cortex-M7") {
                " (the host build's frames are larger; --qemu paints the Cortex-M7 image's)"
            } else {
                ""
            }
        )?;
        writeln!(f, "  heap allocations after start-up: {}", m.heap_calls)?;
        writeln!(
            f,
            "  decode: {} frames ({}); int8 MACs: start {}, per frame mean {} max {}",
            m.frames,
            if m.ended {
                "ended by the counter"
            } else {
                "stopped at the frame limit"
            },
            m.macs.start,
            m.macs.mean(),
            m.macs.max()
        )?;
        writeln!(
            f,
            "  draw: {} vertices skinned, {} triangles ({} drawn, {} culled), {} pixels written",
            m.vertices, m.triangles, m.stats.drawn, m.stats.culled, m.stats.pixels
        )?;
        writeln!(
            f,
            "  estimated: start {}, decode {} per frame (worst {}), draw {} per frame, word {}",
            ms(self.start),
            ms(self.decode_mean),
            ms(self.decode_max),
            ms(self.draw),
            ms(self.word)
        )?;
        match self.overflow_line() {
            // The verdict first: a timing of a configuration that cannot run is only a what-if.
            Some(line) => write!(
                f,
                "  DOES NOT FIT: {line}\n  playback at {} fps, if it fitted: {}",
                m.fps, self.playback
            )?,
            None => write!(f, "  playback at {} fps: {}", m.fps, self.playback)?,
        }
        Ok(())
    }
}

/// A JSON string literal (the report's strings hold no control characters but may hold quotes).
fn json_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if u32::from(c) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn json_opt(v: Option<usize>) -> String {
    v.map_or("null".to_string(), |n| n.to_string())
}

impl Estimate<'_> {
    /// The report as one JSON object, with the QEMU counts if there are any.
    pub fn json(&self, qemu: Option<&Counts>) -> String {
        let (m, p) = (self.m, self.p);
        let (kind, seconds) = match self.playback {
            Playback::RealTime { first_frame } => ("real-time", first_frame),
            Playback::DecodeAhead { latency } => ("decode-ahead", latency),
            Playback::TooSlow { fps } => ("too-slow", 1.0 / fps),
        };
        let overflows: Vec<String> = self
            .overflows
            .iter()
            .map(|o| {
                format!(
                    "{{\"what\":{},\"needed\":{},\"available\":{},\"parts\":{}}}",
                    json_str(o.what),
                    o.needed,
                    o.available,
                    json_str(&o.parts)
                )
            })
            .collect();
        format!(
            "{{\"profile\":{},\"model\":{},\"kind\":{},\"lod\":{},\"word\":{},\
             \"flash\":{{\"total\":{},\"code\":{},\"model\":{},\"avatar\":{},\"available\":{}}},\
             \"ram\":{{\"total\":{},\"decoder\":{},\"decoder_static\":{},\"view\":{},\"avatar\":{},\"framebuffer\":{},\"ik\":{},\"stack\":{},\"decoded_frames\":{},\"available\":{}}},\
             \"stack\":{{\"parse\":{},\"decode\":{},\"draw\":{}}},\"heap_allocations\":{},\
             \"fps\":{},\"frames\":{},\"macs\":{{\"start\":{},\"frame_mean\":{},\"frame_max\":{}}},\
             \"vertices\":{},\"triangles\":{},\"pixels\":{},\
             \"seconds\":{{\"start\":{},\"decode_frame\":{},\"decode_frame_max\":{},\"draw_frame\":{},\"word\":{}}},\
             \"playback\":{{\"kind\":{},\"seconds\":{}}},\"fits\":{},\"overflows\":[{}],\"qemu\":{}}}",
            json_str(p.name),
            json_str(m.model.path),
            json_str(m.model.kind),
            m.lod,
            json_str(&m.word),
            self.flash,
            json_opt(m.code.as_ref().map(|c| c.bytes)),
            m.model.bytes.len(),
            m.avatar_flash,
            json_opt(p.flash),
            self.ram,
            self.ram_parts.decoder,
            m.static_decoder,
            self.ram_parts.view,
            self.ram_parts.avatar,
            self.ram_parts.framebuffer,
            self.ram_parts.ik,
            self.ram_parts.stack,
            self.ram_parts.decoded_frames,
            p.ram,
            json_opt(m.stack[0]),
            json_opt(m.stack[1]),
            json_opt(m.stack[2]),
            m.heap_calls,
            m.fps,
            m.frames,
            m.macs.start,
            m.macs.mean(),
            m.macs.max(),
            m.vertices,
            m.triangles,
            m.stats.pixels,
            self.start,
            self.decode_mean,
            self.decode_max,
            self.draw,
            self.word,
            json_str(kind),
            seconds,
            self.overflows.is_empty(),
            overflows.join(","),
            qemu.map_or("null".to_string(), |q| format!(
                "{{\"frames\":{},\"start\":{},\"frame_mean\":{},\"frame_max\":{},\"draw\":{:?},\
                 \"parse_stack\":{},\"decode_stack\":{},\"draw_stack\":{}}}",
                q.frames,
                q.start,
                q.frame_mean,
                q.frame_max,
                q.draw,
                q.parse_stack,
                q.decode_stack,
                q.draw_stack
            ))
        )
    }
}

fn kib(n: usize) -> String {
    #[allow(clippy::cast_precision_loss)]
    let k = n as f64 / 1024.0;
    format!("{k:.0} KiB")
}

/// The header of [`markdown_row`]'s table.
pub const MARKDOWN_HEADER: &str = "| profile | model | LOD (triangles) | flash | RAM | \
    MACs/frame (mean) | pixels | decode/frame | draw/frame | word | playback |\n\
    |---|---|---|---|---|---|---|---|---|---|---|";

/// One row of the README's budget table.
pub fn markdown_row(e: &Estimate<'_>) -> String {
    let (m, p) = (e.m, e.p);
    let fits = |what: &str, have: Option<usize>, need: usize| {
        let over = e.overflows.iter().any(|o| o.what == what);
        match have {
            Some(h) if over => format!("**{} > {}**", kib(need), kib(h)),
            Some(h) => format!("{} of {}", kib(need), kib(h)),
            None => kib(need),
        }
    };
    let playback = match e.playback {
        _ if !e.overflows.is_empty() => "does not fit".to_string(),
        Playback::RealTime { first_frame } => {
            format!("real time (first frame {})", ms(first_frame))
        }
        Playback::DecodeAhead { latency } => format!("decode ahead, starts after {}", ms(latency)),
        Playback::TooSlow { fps } => format!("too slow ({fps:.1} fps)"),
    };
    format!(
        "| {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} |",
        p.name,
        m.model.kind,
        m.lod,
        m.triangles,
        fits("flash", p.flash, e.flash),
        fits("RAM", Some(p.ram), e.ram),
        m.macs.mean(),
        m.stats.pixels,
        ms(e.decode_mean),
        ms(e.draw),
        ms(e.word),
        playback
    )
}

/// Where this build's QEMU instruction count must lie relative to the Cortex-M7 cost model's
/// cycles (count / estimate): within a factor of two either way, since the model is fitted to
/// these counts (docs/BUDGETS.md, "Estimate against QEMU"). A change that moves a count out of
/// the band must refit the model and say why.
pub const AGREEMENT: [(&str, f64, f64); 2] = [("decode", 0.5, 2.0), ("draw", 0.5, 2.0)];

/// Whether counts from the Cortex-M7 images apply on `p`.
fn on_m7(p: &Profile) -> bool {
    p.part.contains("Cortex-M7")
}

/// `m` with the stack painted on the Cortex-M7 under QEMU where `q` (the image with `m`'s model)
/// applies to `p`: the target's own frames, not the host build's (which inlines and copies
/// differently).
pub fn on_target(m: &Measured, p: &Profile, q: Option<&Counts>) -> Measured {
    let mut m = m.clone();
    if let Some(q) = q
        && on_m7(p)
    {
        let n = |v: u64| usize::try_from(v).ok();
        m.stack = [n(q.parse_stack), n(q.decode_stack), n(q.draw_stack)];
        m.stack_source = "the Cortex-M7 image under QEMU";
    }
    m
}

/// One QEMU count against the estimate: the ratio, whether it lies in `stage`'s [`AGREEMENT`]
/// band, and the band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
fn ratio(stage: &str, count: u64, cycles: f64) -> (f64, bool, (f64, f64)) {
    let r = count as f64 / cycles.max(1.0);
    let band = AGREEMENT
        .iter()
        .find(|a| a.0 == stage)
        .map_or((0.0, f64::INFINITY), |a| (a.1, a.2));
    (r, (band.0..=band.1).contains(&r), band)
}

/// The three compared stages of `e` with `q`: name, band stage, count, estimated cycles.
fn stages(e: &Estimate<'_>, q: &Counts) -> [(&'static str, &'static str, u64, f64); 3] {
    let draw = q.draw.get(e.m.lod).copied().unwrap_or(0);
    [
        ("decoder start", "decode", q.start, e.cycles[0]),
        ("decoded frame (mean)", "decode", q.frame_mean, e.cycles[1]),
        ("drawn frame", "draw", draw, e.cycles[2]),
    ]
}

/// The QEMU counts beside the estimate on a Cortex-M7 profile (`q`: the image with `e`'s model);
/// `Err` with the lines if a ratio leaves its [`AGREEMENT`] band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
pub fn beside_qemu(e: &Estimate<'_>, q: &Counts) -> Result<String, String> {
    let p = e.p;
    if !on_m7(p) {
        return Ok("  QEMU: the counts are for a Cortex-M7; none for this profile".to_string());
    }
    let mut out = format!(
        "  QEMU mps2-an500 Cortex-M7, -icount shift=0 ({} frames): instructions of this build vs \
         the estimate's cycles:",
        q.frames
    );
    let mut outside = false;
    for (what, stage, count, cycles) in stages(e, q) {
        let (r, ok, (lo, hi)) = ratio(stage, count, cycles);
        outside |= !ok;
        let _ = write!(
            out,
            "\n    {what}: {count} instructions, estimate {cycles:.0} cycles, ratio {r:.1} \
             ({} {lo}..{hi})",
            if ok { "within" } else { "OUTSIDE" }
        );
    }
    let hz = p.clock_hz as f64;
    let draw = q.draw.get(e.m.lod).copied().unwrap_or(0);
    let _ = write!(
        out,
        "\n    this build at 1 instruction per cycle on {}: decode {} per frame, draw {} per frame; \
         painted stack on the Cortex-M7: model parse {} bytes, decode {} bytes, draw {} bytes",
        p.name,
        ms(q.frame_mean as f64 / hz),
        ms(draw as f64 / hz),
        q.parse_stack,
        q.decode_stack,
        q.draw_stack
    );
    if outside { Err(out) } else { Ok(out) }
}

/// The README's second table: each Cortex-M7 image's QEMU counts beside the Cortex-M7 estimate,
/// per model and level of detail (`measured`: the budget's measurements; those without an image
/// are left out); `Err` if a ratio leaves its [`AGREEMENT`] band.
#[allow(clippy::cast_precision_loss)] // counts far below 2^52
pub fn qemu_table(measured: &[Measured], counts: &[Counts]) -> Result<String, String> {
    let m7: Vec<&Profile> = crate::profile::PROFILES
        .iter()
        .filter(|p| on_m7(p))
        .collect();
    let mut out =
        String::from("| model | LOD | decoder start | decoded frame (mean) | drawn frame |");
    for p in &m7 {
        let _ = write!(out, " {} at 1 instruction/cycle: decode, draw |", p.name);
    }
    out.push_str("\n|---|---|---|---|---|");
    for _ in &m7 {
        out.push_str("---|");
    }
    let mut outside = Vec::new();
    let mut notes = Vec::new();
    for m in measured {
        let (Some(p), Some(q)) = (
            m7.first(),
            crate::qemu::for_model(counts, m.model.bytes.len()),
        ) else {
            continue;
        };
        let e = Estimate::new(m, p);
        let _ = write!(out, "\n| {} | {} |", m.model.kind, m.lod);
        for (what, stage, count, cycles) in stages(&e, q) {
            let (r, ok, (lo, hi)) = ratio(stage, count, cycles);
            if !ok {
                outside.push(format!(
                    "{} LOD {} {what}: {r:.1} outside {lo}..{hi}",
                    m.model.kind, m.lod
                ));
            }
            let _ = write!(out, " {count} / {cycles:.0} = {r:.1} |");
        }
        let draw = q.draw.get(m.lod).copied().unwrap_or(0);
        for p in &m7 {
            let hz = p.clock_hz as f64;
            let _ = write!(
                out,
                " {}, {} |",
                ms(q.frame_mean as f64 / hz),
                ms(draw as f64 / hz)
            );
        }
        if m.lod == 0 {
            notes.push(format!(
                "{}: painted stack on the Cortex-M7: model parse {} bytes, decode {} bytes, draw {} \
                 bytes; {} frames",
                m.model.kind, q.parse_stack, q.decode_stack, q.draw_stack, q.frames
            ));
        }
    }
    let _ = write!(
        out,
        "\n\nEach cell: QEMU instructions / estimated cycles = ratio. {}.",
        notes.join("; ")
    );
    if outside.is_empty() {
        Ok(out)
    } else {
        Err(format!(
            "{out}\nthe QEMU count left the stated band: {}",
            outside.join("; ")
        ))
    }
}
