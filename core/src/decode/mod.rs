//! The streaming decoder: gloss ids in, one 50-joint frame per call out, until the predicted
//! counter ends the sequence (docs/DESIGN.md §4–§6).
//!
//! Contract:
//! - No heap. All working memory is the caller's two buffers; [`MemoryPlan::for_model`] gives
//!   their exact sizes for a gloss capacity before anything runs (longer buffers are fine, their
//!   tail is unused). Buffers are re-split on every call, so a [`Decoder`] holds no pointers into
//!   itself and can live in a `static` with its buffers.
//! - No panic for any gloss id, any model file that parsed, any buffer length: an unknown id is
//!   [`Error::UnknownGloss`], a short buffer [`Error::CapacityExceeded`], a model that lacks a
//!   tensor or has the wrong shape [`Error::MissingTensor`] / [`Error::TensorShape`] (both found
//!   when the memory is planned or the decoder starts, never while it decodes), and NaN/∞ input
//!   joints quantise to 0/±127 (a defined, finite result).
//! - Tensors are resolved once: [`Decoder::start`] binds every weight a frame reads to a view of
//!   the file, so [`Decoder::next_frame`] does no name lookup.
//! - Deterministic: integer products are exact, every f32 sum runs in one fixed order, no FMA.
//! - Honest decoding: [`Decoder::next_frame`] starts from the model's rest frame
//!   (`buffers.rest_frame`) and feeds back its own output; it never sees a ground-truth length.
//!
//! Numerics (docs/DESIGN.md §5) and the tensor conventions are in `crate::model` and
//! weights-format/SPEC.md ("Tensor conventions"). It computes the float model's incremental
//! `Stgt::step`; like host-tools `infer::decode`, [`Decoder::next_frame`] replaces joints never
//! observed in training (`buffers.joint_observed` = 0) by the rest frame, in the output and in what
//! it feeds back, and stops after the first frame whose counter reaches `config.counter_stop`, or
//! after `config.max_frames` frames.
//!
//! Calibration keeps its attention caches in f32, so it needs the larger buffers of
//! [`MemoryPlan::for_calibration`]; taps (per-block outputs) and the observer are passed together
//! to [`Decoder::start_with`]; [`Decoder::start`] and [`Decoder::start_calibrating`] are its two
//! common cases.

use stgt_weights::ModelView;

use crate::Error;
use crate::graph::JOINTS;
use crate::model::{
    Bank, Blocks, Ctx, Dims, EncBufs, EncoderLayer, Hooks, Scratch8, StepBufs, Weights,
    check_scales, cross_kv, encoder_block, encoder_embed,
};
pub use crate::model::{Observer, Tap};

/// Exact sizes of the caller's buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryPlan {
    /// Length of the f32 buffer.
    pub f32_words: usize,
    /// Length of the i8 buffer.
    pub i8_bytes: usize,
}

impl MemoryPlan {
    /// Buffers for decoding any sentence of at most `max_glosses` glosses with `model`.
    ///
    /// Errors: the model's own [`Error`]s (missing or mis-shaped tensors, unsupported config);
    /// [`Error::CapacityExceeded`] if `max_glosses` exceeds the config's `max_glosses` or the model
    /// has more than [`MAX_DECODER_LAYERS`](crate::model::MAX_DECODER_LAYERS) decoder layers.
    pub fn for_model(model: &ModelView<'_>, max_glosses: usize) -> Result<MemoryPlan, Error> {
        Sizes::new(&checked_dims(model, max_glosses)?, false)?.plan()
    }

    /// [`for_model`](Self::for_model) from the model's config alone, without binding its tensors
    /// (the decoder checks them as it binds them, once): what a firmware checks its static
    /// buffers against before starting a decoder.
    pub fn for_config(model: &ModelView<'_>, max_glosses: usize) -> Result<MemoryPlan, Error> {
        Sizes::new(&dims_for(model, max_glosses)?, false)?.plan()
    }

    /// Buffers for [`Decoder::start_calibrating`]: as [`for_model`](Self::for_model) plus the
    /// attention caches in f32.
    pub fn for_calibration(model: &ModelView<'_>, max_glosses: usize) -> Result<MemoryPlan, Error> {
        Sizes::new(&checked_dims(model, max_glosses)?, true)?.plan()
    }
}

/// The model's sizes for buffers of `glosses` glosses.
fn dims_for(model: &ModelView<'_>, glosses: usize) -> Result<Dims, Error> {
    let mut dims = Dims::new(model)?;
    if glosses > dims.smax {
        return Err(Error::CapacityExceeded {
            needed: glosses,
            max: dims.smax,
        });
    }
    dims.smax = glosses.max(1);
    Ok(dims)
}

/// [`dims_for`], with every tensor checked as the decoder would bind it.
fn checked_dims(model: &ModelView<'_>, glosses: usize) -> Result<Dims, Error> {
    let dims = Dims::new(model)?;
    Weights::bind(model, &dims)?;
    Blocks::check(model, &dims)?;
    dims_for(model, glosses)
}

fn cap(a: usize, b: usize) -> Result<usize, Error> {
    a.checked_mul(b).ok_or(Error::SizeOverflow)
}

/// Region lengths, in the order [`split`] takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Sizes {
    calib: bool,
    pe_g: usize,
    prev_y: usize,
    cross: usize,
    cache: usize,
    tmp: usize,
    s8x: usize,
    /// f32: the per-token scales of `s8x`'s rows.
    x_scales: usize,
    s8q: usize,
    logits: usize,
    pe_div: usize,
    rd: usize,
    hid: usize,
    inp: usize,
    row: usize,
    ln: usize,
}

impl Sizes {
    fn new(d: &Dims, calib: bool) -> Result<Self, Error> {
        let g = JOINTS;
        let r = d.smax.max(d.n);
        let rd = cap(r, d.d)?;
        let mut logits = d.smax;
        if d.s_attn {
            logits = logits.max(g);
        }
        if d.cached() {
            logits = logits.max(d.window);
        }
        let inp = (3 * g).max(cap(g, d.pe_k)?);
        Ok(Sizes {
            calib,
            pe_g: if d.joint { cap(g, d.d)? } else { 0 },
            prev_y: if d.joint && d.t_gcn {
                cap(cap(d.dec_layers, g)?, d.d)?
            } else {
                0
            },
            cross: cap(cap(d.dec_layers, d.smax)?, d.d)?,
            cache: if d.cached() {
                cap(cap(cap(d.dec_layers, d.n)?, d.window)?, d.d)?
            } else {
                0
            },
            tmp: rd,
            s8x: rd.max(cap(r, d.ffn)?).max(inp),
            // The most tokens one Linear takes: the glosses, a frame's tokens, or the joints
            // of the joint-coordinate input layers.
            x_scales: r.max(g),
            s8q: d.d,
            logits,
            pe_div: pe_divisor_bytes(d.d),
            rd,
            hid: cap(r, d.ffn)?,
            inp,
            row: d.d,
            ln: cap(d.d, 2)?,
        })
    }

    fn plan(&self) -> Result<MemoryPlan, Error> {
        let sum = |parts: &[usize]| {
            parts
                .iter()
                .try_fold(0usize, |a, &b| a.checked_add(b))
                .ok_or(Error::SizeOverflow)
        };
        let banks = cap(sum(&[self.cross, self.cache, self.tmp])?, 2)?;
        let f = sum(&[
            self.pe_g,
            self.prev_y,
            cap(self.rd, 7)?,
            self.hid,
            self.logits,
            self.inp,
            self.row,
            self.ln,
            self.x_scales,
        ])?;
        let i = sum(&[self.s8x, self.s8q, self.logits, self.pe_div])?;
        Ok(if self.calib {
            MemoryPlan {
                f32_words: sum(&[f, banks])?,
                i8_bytes: i,
            }
        } else {
            MemoryPlan {
                f32_words: f,
                i8_bytes: sum(&[i, banks])?,
            }
        })
    }
}

/// Bytes of the PE divisor table for width `d` (see `model::fill_pe_divisors`).
fn pe_divisor_bytes(d: usize) -> usize {
    d.div_ceil(2).saturating_mul(8)
}

fn take<'x, T>(buf: &mut &'x mut [T], n: usize) -> Result<&'x mut [T], Error> {
    let b = core::mem::take(buf);
    let len = b.len();
    let (a, rest) = b.split_at_mut_checked(n).ok_or(Error::CapacityExceeded {
        needed: n,
        max: len,
    })?;
    *buf = rest;
    Ok(a)
}

fn bank<'x>(
    sz: &Sizes,
    f: &mut &'x mut [f32],
    i: &mut &'x mut [i8],
    n: usize,
) -> Result<Bank<'x>, Error> {
    Ok(if sz.calib {
        Bank::F32 {
            k: take(f, n)?,
            v: take(f, n)?,
        }
    } else {
        Bank::I8 {
            k: take(i, n)?,
            v: take(i, n)?,
        }
    })
}

/// The caller's buffers cut into regions (the same cut on every call).
#[derive(Debug)]
struct Parts<'x> {
    pe_g: &'x mut [f32],
    prev_y: &'x mut [f32],
    cross: Bank<'x>,
    cache: Bank<'x>,
    tmp: Bank<'x>,
    s8: Scratch8<'x>,
    ln: &'x mut [f32],
    step: StepBufs<'x>,
}

fn split<'x>(sz: &Sizes, f32_buf: &'x mut [f32], i8_buf: &'x mut [i8]) -> Result<Parts<'x>, Error> {
    let plan = sz.plan()?;
    if f32_buf.len() < plan.f32_words {
        return Err(Error::CapacityExceeded {
            needed: plan.f32_words,
            max: f32_buf.len(),
        });
    }
    if i8_buf.len() < plan.i8_bytes {
        return Err(Error::CapacityExceeded {
            needed: plan.i8_bytes,
            max: i8_buf.len(),
        });
    }
    let (mut f, mut i) = (f32_buf, i8_buf);
    let pe_g = take(&mut f, sz.pe_g)?;
    let prev_y = take(&mut f, sz.prev_y)?;
    let cross = bank(sz, &mut f, &mut i, sz.cross)?;
    let cache = bank(sz, &mut f, &mut i, sz.cache)?;
    let tmp = bank(sz, &mut f, &mut i, sz.tmp)?;
    let s8 = Scratch8 {
        x: take(&mut i, sz.s8x)?,
        x_scales: take(&mut f, sz.x_scales)?,
        q: take(&mut i, sz.s8q)?,
        p: take(&mut i, sz.logits)?,
        pe_div: take(&mut i, sz.pe_div)?,
    };
    let step = StepBufs {
        x: take(&mut f, sz.rd)?,
        a: take(&mut f, sz.rd)?,
        b: take(&mut f, sz.rd)?,
        c: take(&mut f, sz.rd)?,
        e: take(&mut f, sz.rd)?,
        q: take(&mut f, sz.rd)?,
        att: take(&mut f, sz.rd)?,
        hid: take(&mut f, sz.hid)?,
        logits: take(&mut f, sz.logits)?,
        inp: take(&mut f, sz.inp)?,
        row: take(&mut f, sz.row)?,
    };
    let ln = take(&mut f, sz.ln)?;
    Ok(Parts {
        pe_g,
        prev_y,
        cross,
        cache,
        tmp,
        s8,
        ln,
        step,
    })
}

/// One frame of 50 joints × (x, y, z), in shoulder widths.
pub use crate::graph::Frame;

/// Caller storage for a decoder's bound blocks, the largest part of a decoder (13 KB on a 32-bit
/// core: the layers' tensor views in an inline `heapless::Vec`). A firmware keeps one in a
/// `static` (all zero until bound: `.bss`) and starts its decoders in it with
/// [`Decoder::start_in`], so neither is built on the stack nor moved; [`Decoder::start`] holds one
/// inline, which is simpler where the stack is large.
pub struct DecoderStorage<'m> {
    blocks: Blocks<'m>,
}

impl DecoderStorage<'_> {
    /// Nothing bound yet.
    pub const fn new() -> Self {
        DecoderStorage {
            blocks: Blocks::Unbound,
        }
    }
}

impl Default for DecoderStorage<'_> {
    fn default() -> Self {
        Self::new()
    }
}

impl core::fmt::Debug for DecoderStorage<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DecoderStorage")
            .field("bytes", &size_of::<Self>())
            .finish_non_exhaustive()
    }
}

impl<'m> AsRef<DecoderStorage<'m>> for DecoderStorage<'m> {
    fn as_ref(&self) -> &DecoderStorage<'m> {
        self
    }
}

impl<'m> AsMut<DecoderStorage<'m>> for DecoderStorage<'m> {
    fn as_mut(&mut self) -> &mut DecoderStorage<'m> {
        self
    }
}

/// A decoding in progress: borrows the model and the caller's buffers, and holds its blocks in
/// `S`: a [`DecoderStorage`] of its own ([`Decoder::start`]) or one borrowed from the caller
/// ([`Decoder::start_in`]).
pub struct Decoder<'m, 'b, S = DecoderStorage<'m>> {
    dims: Dims,
    weights: Weights<'m>,
    storage: S,
    sizes: Sizes,
    hooks: Hooks<'b>,
    f32_buf: &'b mut [f32],
    i8_buf: &'b mut [i8],
    glosses: usize,
    t: usize,
    done: bool,
    prev: Frame,
    rest: Frame,
    observed: [bool; JOINTS],
}

impl<S> core::fmt::Debug for Decoder<'_, '_, S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Decoder")
            .field("dims", &self.dims)
            .field("glosses", &self.glosses)
            .field("frames_decoded", &self.t)
            .field("done", &self.done)
            .field("hooks", &self.hooks)
            .finish_non_exhaustive()
    }
}

impl<'m, 'b> Decoder<'m, 'b, &'b mut DecoderStorage<'m>> {
    /// [`Decoder::start`] with the blocks bound into the caller's `storage`, in place: the
    /// decoder itself is then a few kilobytes, and the stack of a start holds no copy of the
    /// blocks. `storage` may be reused for the next word (it is bound anew).
    pub fn start_in(
        storage: &'b mut DecoderStorage<'m>,
        model: &'m ModelView<'m>,
        glosses: &[u16],
        f32_buf: &'b mut [f32],
        i8_buf: &'b mut [i8],
    ) -> Result<Self, Error> {
        Self::start_with_storage(storage, model, glosses, f32_buf, i8_buf, None, None)
    }
}

impl<'m, 'b> Decoder<'m, 'b> {
    /// Encodes the glosses (ids from `ModelView::gloss_id`) and prepares the rest frame; no frame
    /// decoded yet. Buffers at least [`MemoryPlan::for_model`]`(model, glosses.len())` long.
    pub fn start(
        model: &'m ModelView<'m>,
        glosses: &[u16],
        f32_buf: &'b mut [f32],
        i8_buf: &'b mut [i8],
    ) -> Result<Self, Error> {
        Self::start_with(model, glosses, f32_buf, i8_buf, None, None)
    }

    /// The same decoder with f32 activations (no activation quantisation; weights are the int8
    /// ones dequantised), calling `observer` with every matrix-product input before it would be
    /// quantised (see [`Observer`] for the keys). Buffers from [`MemoryPlan::for_calibration`].
    pub fn start_calibrating(
        model: &'m ModelView<'m>,
        glosses: &[u16],
        f32_buf: &'b mut [f32],
        i8_buf: &'b mut [i8],
        observer: &'b mut dyn Observer,
    ) -> Result<Self, Error> {
        Self::start_with(model, glosses, f32_buf, i8_buf, Some(observer), None)
    }

    /// [`start`](Self::start) with optional hooks: an `observer` switches to calibration mode,
    /// a `tap` receives every block's output (encoder blocks during this call, decoder blocks
    /// during each frame).
    pub fn start_with(
        model: &'m ModelView<'m>,
        glosses: &[u16],
        f32_buf: &'b mut [f32],
        i8_buf: &'b mut [i8],
        observer: Option<&'b mut dyn Observer>,
        tap: Option<&'b mut dyn Tap>,
    ) -> Result<Self, Error> {
        Self::start_with_storage(
            DecoderStorage::new(),
            model,
            glosses,
            f32_buf,
            i8_buf,
            observer,
            tap,
        )
    }
}

impl<'m, 'b, S: AsRef<DecoderStorage<'m>> + AsMut<DecoderStorage<'m>>> Decoder<'m, 'b, S> {
    /// Every start: checks, binds the blocks into `storage` in place, encodes.
    fn start_with_storage(
        storage: S,
        model: &'m ModelView<'m>,
        glosses: &[u16],
        f32_buf: &'b mut [f32],
        i8_buf: &'b mut [i8],
        observer: Option<&'b mut dyn Observer>,
        tap: Option<&'b mut dyn Tap>,
    ) -> Result<Self, Error> {
        let calib = observer.is_some();
        let dims = dims_for(model, glosses.len())?;
        if glosses.is_empty() {
            return Err(Error::NoGlosses);
        }
        #[allow(clippy::cast_possible_truncation)] // vocab_size is a u16
        for &id in glosses {
            if usize::from(id) >= dims.vocab {
                return Err(Error::UnknownGloss {
                    id,
                    vocab: dims.vocab as u16,
                });
            }
        }
        if !calib {
            check_scales(model)?;
        }
        let sizes = Sizes::new(&dims, calib)?;
        let mut dec = Decoder {
            dims,
            weights: Weights::bind(model, &dims)?,
            storage,
            sizes,
            hooks: Hooks { observer, tap },
            f32_buf,
            i8_buf,
            glosses: glosses.len(),
            t: 0,
            done: false,
            prev: [[0.0; 3]; JOINTS],
            rest: [[0.0; 3]; JOINTS],
            observed: [true; JOINTS],
        };
        let rest = dec.weights.rest_frame;
        for (j, xyz) in dec.rest.iter_mut().enumerate() {
            for (c, v) in xyz.iter_mut().enumerate() {
                *v = rest.get(j * 3 + c).unwrap_or(0.0);
            }
        }
        if let Some(obs) = dec.weights.observed {
            for (j, o) in dec.observed.iter_mut().enumerate() {
                *o = crate::model::joint_observed(obs.get(j).unwrap_or(1.0));
            }
        }
        dec.prev = dec.rest;
        let blocks = &mut dec.storage.as_mut().blocks;
        blocks.bind_inputs(model, &dims)?;
        blocks.bind_layers(model, &dims)?;
        dec.encode(model, glosses)?;
        Ok(dec)
    }

    fn encode(&mut self, model: &ModelView<'m>, glosses: &[u16]) -> Result<(), Error> {
        let dims = self.dims;
        let s = glosses.len();
        let d = dims.d;
        // Fresh state: caches, previous GCN inputs (y_{−1} = 0) and scratch all start at zero.
        self.f32_buf.fill(0.0);
        self.i8_buf.fill(0);
        let p = split(&self.sizes, self.f32_buf, self.i8_buf)?;
        let Parts {
            pe_g,
            mut cross,
            mut tmp,
            s8,
            ln,
            step,
            ..
        } = p;
        crate::model::fill_pe_divisors(d, s8.pe_div);
        let mut ctx = Ctx {
            hooks: &mut self.hooks,
            s8,
            ln,
        };
        let mut b = EncBufs {
            x: step.x,
            q: step.q,
            k: step.a,
            v: step.b,
            att: step.att,
            y: step.c,
            hid: step.hid,
            logits: step.logits,
        };
        let w = &self.weights;
        encoder_embed(&mut ctx, &w.embed, d, glosses, b.x)?;
        for i in 0..dims.enc_layers {
            let layer = EncoderLayer::bind(model, &dims, i)?;
            encoder_block(&mut ctx, &dims, &layer, s, &mut b, &mut tmp)?;
        }
        let sd = cap(s, d)?;
        let stride = cap(dims.smax, d)?;
        let mut project = |layer: usize, a| {
            let mut bank = cross.part(cap(layer, stride)?, sd)?;
            cross_kv(&mut ctx, &dims, a, s, b.x, b.k, b.v, &mut bank)
        };
        match &self.storage.as_ref().blocks {
            Blocks::Unbound => {}
            Blocks::Frame { layers, .. } => {
                for (i, l) in layers.iter().enumerate() {
                    project(i, &l.rest.cross)?;
                }
            }
            Blocks::Joint { input, layers } => {
                for (i, l) in layers.iter().enumerate() {
                    project(i, &l.rest.cross)?;
                }
                crate::model::joint_pe(&mut ctx, &dims, input, step.inp, pe_g)?;
            }
        }
        Ok(())
    }

    fn step(&mut self, prev: &Frame, out: &mut Frame) -> Result<f32, Error> {
        if self.t >= self.dims.max_frames {
            return Err(Error::CapacityExceeded {
                needed: self.t + 1,
                max: self.dims.max_frames,
            });
        }
        let dims = self.dims;
        let p = split(&self.sizes, self.f32_buf, self.i8_buf)?;
        let Parts {
            pe_g,
            prev_y,
            cross,
            cache,
            tmp,
            s8,
            ln,
            mut step,
        } = p;
        let mut ctx = Ctx {
            hooks: &mut self.hooks,
            s8,
            ln,
        };
        let w = &self.weights;
        let heads = [&w.joint_out, &w.counter_out];
        let mut flat = [0f32; 3 * JOINTS];
        for (o, v) in flat.iter_mut().zip(prev.iter().flatten()) {
            *o = *v;
        }
        let mut joints = [0f32; 3 * JOINTS];
        let counter = match &self.storage.as_ref().blocks {
            Blocks::Unbound => {
                return Err(Error::UnsupportedModel {
                    what: "a decoder whose blocks were never bound",
                });
            }
            Blocks::Joint { input, layers } => {
                let mut st = crate::model::JointState {
                    pe_g,
                    prev_y,
                    cache,
                    cross,
                    tmp,
                };
                crate::model::joint_step(
                    &mut ctx,
                    &dims,
                    input,
                    layers,
                    heads,
                    self.t,
                    self.glosses,
                    &flat,
                    &mut st,
                    &mut step,
                    &mut joints,
                )?
            }
            Blocks::Frame { frame_in, layers } => {
                let mut st = crate::model::FrameState { cache, cross };
                crate::model::frame_step(
                    &mut ctx,
                    &dims,
                    frame_in,
                    layers,
                    heads,
                    self.t,
                    self.glosses,
                    &flat,
                    &mut st,
                    &mut step,
                    &mut joints,
                )?
            }
        };
        for (o, v) in out.iter_mut().flatten().zip(joints.iter()) {
            *o = *v;
        }
        self.t += 1;
        Ok(counter)
    }

    /// Decodes the next frame into `out` (50 joints × 3, shoulder widths) from the previous
    /// output (the rest frame at first). Returns the frame's counter; `Ok(None)` (and `out`
    /// untouched) once the counter has ended the sequence or `max_frames` frames were decoded.
    pub fn next_frame(&mut self, out: &mut Frame) -> Result<Option<f32>, Error> {
        if self.done || self.t >= self.dims.max_frames {
            return Ok(None);
        }
        let prev = self.prev;
        let mut raw = [[0f32; 3]; JOINTS];
        let counter = self.step(&prev, &mut raw)?;
        for (((o, r), &rest), &keep) in out
            .iter_mut()
            .zip(raw.iter())
            .zip(self.rest.iter())
            .zip(self.observed.iter())
        {
            *o = if keep { *r } else { rest };
        }
        self.prev = *out;
        if counter >= self.dims.counter_stop {
            self.done = true;
        }
        Ok(Some(counter))
    }

    /// Teacher forcing (the float-vs-device check): decodes the next frame from `prev` instead of
    /// the decoder's own output. `out` is the raw model output (what the float `Stgt::step`
    /// returns, no rest-frame substitution). Errors with [`Error::CapacityExceeded`] after
    /// `max_frames` frames; ignores the counter.
    pub fn next_frame_forced(&mut self, prev: &Frame, out: &mut Frame) -> Result<f32, Error> {
        self.step(prev, out)
    }

    /// Frames decoded so far.
    pub fn frames_decoded(&self) -> usize {
        self.t
    }

    /// The rest frame decoding starts from (`buffers.rest_frame`).
    pub fn rest_frame(&self) -> &Frame {
        &self.rest
    }

    /// Whether the counter has ended the sequence.
    pub fn finished(&self) -> bool {
        self.done
    }
}
