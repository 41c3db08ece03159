//! The `decoder` fuzz target's input layout and drive, shared with the corpus replay in
//! `core/tests/decoder_corpus.rs` so the two cannot drift apart.
//!
//! Input: byte 0 holds the number of ids in its low 7 bits (taken modulo `max_glosses + 3`) and,
//! in bit 7, whether a model follows: then bytes 1–2 are its length `L` (LE) and bytes 3..3+L the
//! file. The ids follow, two bytes each; the high bit of the first picks an in-vocabulary id (the
//! common case) or the raw u16.
//!
//! Speed (issue 29: 37,056 executions in 30 minutes before): the bundled model is parsed once by
//! the caller, and on it an input decodes at most [`BUNDLED_IDS`] ids (more than `max_glosses` are
//! still passed whole, to reach the capacity error) for at most [`BUNDLED_FRAMES`] frames: the
//! 64-gloss, 400-frame worst case cost tens of milliseconds an input and reached no new code.

use stgt_core::decode::{Decoder, Frame, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;

/// The largest plan a parsed model may ask for, bytes: a device refuses a larger one by its RAM
/// (the bundled model's is 190 KB; zeroing 16 MiB an input was most of the target's time).
pub const PLAN_BUDGET: usize = 1 << 20;
/// Frames decoded per parsed model: past the tiny seeds' windows (8 frames), so the ring buffer
/// wraps, and to their counter's stop.
pub const PARSED_FRAMES: usize = 16;
/// Frames decoded on the bundled model: past the first (rest-frame input) and into the cache.
pub const BUNDLED_FRAMES: usize = 2;
/// Ids decoded on the bundled model while within its capacity.
pub const BUNDLED_IDS: usize = 3;

/// What one input did.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// No model file, one the parser refuses, or one whose plan exceeds [`PLAN_BUDGET`].
    NoModel,
    /// The model or the ids were refused with a typed error.
    Refused,
    /// Frames decoded, each finite, at most the model's `max_frames`.
    Decoded(usize),
}

/// Decodes `data` with `bundled` (parsed once by the caller) or the model the input carries;
/// panics only on a broken promise (a non-finite frame or counter, or more than `max_frames`
/// frames).
pub fn run(data: &[u8], bundled: &ModelView<'_>) -> Outcome {
    let head = data.first().copied().unwrap_or(0);
    let rest = data.get(1..).unwrap_or(&[]);
    if head & 0x80 == 0 {
        return decode(bundled, head, rest, BUNDLED_FRAMES, BUNDLED_IDS);
    }
    let Some((len, tail)) = rest.split_first_chunk::<2>() else {
        return Outcome::NoModel;
    };
    let Some((file, ids)) = tail.split_at_checked(usize::from(u16::from_le_bytes(*len))) else {
        return Outcome::NoModel;
    };
    let Ok(view) = ModelView::parse(file) else {
        return Outcome::NoModel;
    };
    decode(&view, head, ids, PARSED_FRAMES, usize::MAX)
}

/// Starts `view` on the ids of `ids` (count from `head`, at most `id_cap` while within capacity)
/// and decodes up to `cap` frames.
fn decode(view: &ModelView<'_>, head: u8, ids: &[u8], cap: usize, id_cap: usize) -> Outcome {
    let max_glosses = usize::from(view.config().max_glosses);
    let max_frames = usize::from(view.config().max_frames);
    let n = usize::from(head & 0x7f) % (max_glosses + 3);
    // Buffers for the ids at hand, as a firmware sizes them for its longest word (past the
    // model's capacity: for the capacity, so that `Decoder::start` is what refuses).
    let Ok(plan) = MemoryPlan::for_model(view, n.min(id_cap).clamp(1, max_glosses.max(1))) else {
        return Outcome::Refused;
    };
    if plan
        .f32_words
        .saturating_mul(4)
        .saturating_add(plan.i8_bytes)
        > PLAN_BUDGET
    {
        return Outcome::NoModel;
    }
    let vocab = (view.vocab().len() as u16).max(1);
    let mut ids: Vec<u16> = ids
        .chunks_exact(2)
        .take(n)
        .map(|c| {
            let raw = u16::from_le_bytes([c[0] & 0x7f, c[1]]);
            if c[0] & 0x80 == 0 { raw % vocab } else { raw }
        })
        .collect();
    if n > max_glosses {
        // Past the capacity whatever the input's length: the refusal is what is under test.
        ids.resize(n, 1 % vocab);
    } else {
        ids.truncate(id_cap);
    }
    let (mut f, mut i) = (vec![0.0; plan.f32_words], vec![0; plan.i8_bytes]);
    let Ok(mut dec) = Decoder::start(view, &ids, &mut f, &mut i) else {
        return Outcome::Refused;
    };
    let mut out: Frame = [[0.0; 3]; JOINTS];
    let mut frames = 0;
    while frames < cap {
        match dec.next_frame(&mut out) {
            Ok(Some(counter)) => {
                frames += 1;
                assert!(
                    frames <= max_frames,
                    "{frames} frames past max_frames {max_frames}"
                );
                assert!(counter.is_finite(), "counter {counter}");
                assert!(
                    out.iter().flatten().all(|v| v.is_finite()),
                    "a non-finite joint"
                );
            }
            Ok(None) | Err(_) => break,
        }
    }
    Outcome::Decoded(frames)
}
