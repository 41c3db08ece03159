//! Counts the int8 multiply-accumulates a decoding performs, from the decoder itself: the
//! calibration path of `stgt-core` runs the same graph and hands every matrix-product input to an
//! [`Observer`] before the int8 path would quantise it, named by the tensor it meets. From those
//! names and lengths this module reconstructs what the int8 path multiplies:
//!
//! - `<prefix>.weight` (a Linear): `tokens × rows × cols`, `tokens = input / cols`. The layers at
//!   the joint-coordinate interface run a second int8 pass over their input's rounding residual
//!   (ARCHITECTURE.md, `Ctx::linear_refined`), and so does any Linear the file gives a
//!   `<prefix>.refine_scale` (`convert-weights --refine-all`): theirs count twice.
//! - `<attention>.p_scale` (one head of one query, its `n` probabilities): `q·Kᵀ` is `n × d_k`
//!   and `p·V` is `d_k × n` (the value bank is read through a strided view of its first `n`
//!   columns, core `model/ops.rs`, "Bank layout").
//!
//! Host analysis only: it allocates (calibration keeps f32 caches), so it runs outside the window
//! the counting allocator guards.

use std::cell::Cell;

use stgt_core::Error;
use stgt_core::decode::{Decoder, MemoryPlan, Observer};
use stgt_core::graph::JOINTS;
use stgt_core::model::Leaf;
use stgt_firmware::sign;
use stgt_weights::ModelView;

/// The Linears with the residual pass (ARCHITECTURE.md, "Where to change what").
const REFINED: [&str; 4] = [
    "decoder.frame_in",
    "decoder.joint_in",
    "decoder.joint_out",
    "decoder.counter_out",
];

/// int8 MACs of one word.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Macs {
    /// Encoder and cross-attention keys/values, once per word.
    pub start: u64,
    /// Each decoded frame, in order.
    pub frames: Vec<u64>,
}

impl Macs {
    /// Mean per frame.
    pub fn mean(&self) -> u64 {
        self.frames.iter().sum::<u64>() / (self.frames.len().max(1) as u64)
    }

    /// The most expensive frame (attention grows with the frames decoded).
    pub fn max(&self) -> u64 {
        self.frames.iter().copied().max().unwrap_or(0)
    }
}

/// The observer; its total lives outside it so that it can be read between frames while the
/// decoder holds the observer.
struct Counter<'m, 't> {
    model: &'m ModelView<'m>,
    dk: u64,
    total: &'t Cell<u64>,
}

impl Counter<'_, '_> {
    fn add(&self, macs: u64) {
        self.total.set(self.total.get() + macs);
    }
}

impl Observer for Counter<'_, '_> {
    fn observe(&mut self, tensor: &str, input: &[f32]) {
        let len = input.len() as u64;
        if let Some(prefix) = tensor.strip_suffix(Leaf::Weight.suffix()) {
            let Some(w) = self.model.tensor(tensor) else {
                return;
            };
            let (rows, cols) = match w.shape() {
                [r, c] => (u64::from(*r), u64::from(*c)),
                _ => return,
            };
            let refined = REFINED.contains(&prefix)
                || self
                    .model
                    .tensor(&format!("{prefix}{}", Leaf::RefineScale.suffix()))
                    .is_some();
            let passes = if refined { 2 } else { 1 };
            self.add(passes * (len / cols.max(1)) * rows * cols);
        } else if tensor.ends_with(Leaf::PScale.suffix()) {
            self.add(2 * self.dk * len);
        }
    }
}

/// MACs of decoding `word` for `frames` frames with `model`.
///
/// Errors: the gloss and decoder errors of [`sign::glosses`] and [`Decoder::start_calibrating`].
pub fn count(
    model: &ModelView<'_>,
    language: Option<&str>,
    word: &str,
    frames: usize,
) -> Result<Macs, Error> {
    let mut ids = [0u16; sign::MAX_GLOSSES];
    let n = sign::glosses(model, language, word, &mut ids)?;
    let glosses = ids.get(..n).unwrap_or(&[]);
    let plan = MemoryPlan::for_calibration(model, n)?;
    let mut f32s = vec![0f32; plan.f32_words];
    let mut i8s = vec![0i8; plan.i8_bytes];
    let c = model.config();
    let total = Cell::new(0);
    let mut counter = Counter {
        model,
        dk: u64::from(c.d_model / u16::from(c.heads.max(1))),
        total: &total,
    };
    let mut dec = Decoder::start_calibrating(model, glosses, &mut f32s, &mut i8s, &mut counter)?;
    let start = total.replace(0);
    // The work of a frame depends on its index and the gloss count, not on the joints fed in.
    let prev = *dec.rest_frame();
    let mut out = [[0f32; 3]; JOINTS];
    let mut per_frame = Vec::with_capacity(frames);
    for _ in 0..frames {
        dec.next_frame_forced(&prev, &mut out)?;
        per_frame.push(total.replace(0));
    }
    Ok(Macs {
        start,
        frames: per_frame,
    })
}
