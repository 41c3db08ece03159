//! What a model, an avatar level of detail and a 320×240 RGB565 image drawn in bands cost on a device:
//! measured here where it can be (bytes, plans, painted stack, heap calls, MACs, vertices,
//! pixels), estimated from the profile's cost model where it cannot (time).
//!
//! [`measure`] runs the device path (decode the word, draw a frame) once on a thread with a
//! known stack, with the counting allocator armed around it: start-up (parsing, reserving
//! buffers, spawning that thread) may allocate, the device path may not. [`Estimate::new`]
//! (`estimate`) turns the counts into time on a profile and checks that everything fits it;
//! `report` and `json` print that for people and for programs, and `agreement` holds the
//! estimate to the Cortex-M7 images' QEMU counts.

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

mod agreement;
mod estimate;
mod json;
mod report;

pub use agreement::{beside_qemu, on_target, qemu_table};
pub use estimate::{Estimate, Playback};
pub use report::{MARKDOWN_HEADER, markdown_row};

/// Bytes painted below the stack pointer of the measuring thread.
const PAINT: usize = 4 << 20;
/// The measuring thread's stack: the painted range plus room for the thread's own frames.
const THREAD_STACK: usize = 16 << 20;
/// Where [`measure`] paints the stack.
const HOST_STACK: &str = "this host std build";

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
        bytes: include_bytes!("../../../models/stgt.stgt"),
    },
];

/// Where the code size came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Code {
    /// Flash bytes of code and constants, without the embedded model, avatar and font.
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
    /// The caption font (`assets/caption.stgf`), read in place.
    pub font_flash: usize,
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
        // Both images embed the default model, the avatar and the caption font; what remains is
        // code and constants.
        let files = crate::MODEL.len() + avatar::AVATAR.len() + avatar::FONT.len();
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
        font_flash: avatar::FONT.len(),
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
