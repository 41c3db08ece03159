//! The quantized STGT network: gloss encoder, joint-token decoder blocks (S-GSA ‖ GCN, T-GSA ‖ GCN,
//! gated fusion, cross-attention, FFN), the frame-token `pt` decoder, and the heads
//! (docs/DESIGN.md §4).
//!
//! It computes the same function as the float model's incremental `Stgt::step` (host-tools
//! `model/`): same tensor names (docs/TENSORS.md), same operations in the same order, post-LN,
//! ReLU FFN, PyTorch head split, logits `(q kᵀ + B)/√d_k`, sinusoidal PE (eq. 4) from f64 `libm`.
//!
//! Numerics (docs/DESIGN.md §5): every matrix product takes int8 activations, each row on its own
//! grid ([`crate::quant::row_scale`]; a Linear's `input_scale` and an attention's `q_scale` are
//! the fallbacks for a row without a finite maximum), except the KV caches' keys and values (their
//! static `k_scale`, `v_scale`) and attention's probabilities (a fixed grid of the softmax
//! numerators, `ops::Bank::attend`); it accumulates in i32 through [`crate::quant`], and everything
//! between products is f32. Calibration mode (an [`Observer`] is present) runs the same graph in
//! f32 with the int8 weights dequantised, reporting each product's input where the device would
//! quantise it.
//!
//! Contract: no heap, no panic. Every tensor is looked up by name once, checked against the config
//! and kept as a view ([`bind`]) before anything runs; decoding steps only index those views. Every
//! slice access is checked and a short slice is an [`Error::CapacityExceeded`], never an index panic.

mod bind;
mod encoder;
mod frame;
mod joint;
mod name;
mod ops;
pub mod schema;

pub use bind::MAX_DECODER_LAYERS;
pub(crate) use bind::{Blocks, EncoderLayer, Weights};
pub(crate) use encoder::{EncBufs, block as encoder_block, cross_kv, embed as encoder_embed};
pub(crate) use frame::FrameState;
pub(crate) use frame::frame_step;
pub(crate) use joint::{JointState, joint_pe, joint_step};
pub use name::{
    Leaf, Part, Scope, TensorName, is_attention_scale, joint_observed, takes_input_scale,
};
pub(crate) use ops::{Bank, Ctx, Hooks, Scratch8, StepBufs, fill_pe_divisors};

use stgt_weights::{Branches, DecoderVariant, ModelView, NormPlacement};

use crate::Error;
use crate::graph::JOINTS;

/// Receives every matrix-product input before it would be quantised (calibration).
///
/// `tensor` names where the scale lives: a Linear's weight (`….weight`, whose `input_scale` the
/// host sets), or an attention scale tensor (`….q_scale`, `….k_scale`, `….v_scale`, `….p_scale`).
/// `input` holds the f32 values (one or more tokens, row-major).
pub trait Observer {
    /// One product input.
    fn observe(&mut self, tensor: &str, input: &[f32]);
}

/// Receives the output of each block (`encoder.layers.{i}`, `decoder.embed`,
/// `decoder.layers.{i}.spatial` / `.temporal` / `.cross` / the block itself `decoder.layers.{i}`,
/// `decoder.joint_out`, `decoder.counter_out`), for per-layer error reports.
pub trait Tap {
    /// Values of one block output, tokens row-major.
    fn tap(&mut self, name: &str, values: &[f32]);
}

/// Sizes of one model, from its config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dims {
    pub variant: DecoderVariant,
    /// Joint-token variant (false: `pt`).
    pub joint: bool,
    pub d: usize,
    pub heads: usize,
    pub dk: usize,
    pub ffn: usize,
    /// Tokens per decoded frame: 50 joints, or 1 for `pt`.
    pub n: usize,
    pub enc_layers: usize,
    pub dec_layers: usize,
    /// Ring buffer length `W`.
    pub window: usize,
    pub max_frames: usize,
    pub vocab: usize,
    pub pe_k: usize,
    /// Spatial branches (attention, GCN), temporal branches; all false for `pt`.
    pub s_attn: bool,
    pub s_gcn: bool,
    pub t_attn: bool,
    pub t_gcn: bool,
    pub eps: f32,
    pub counter_stop: f32,
    /// Gloss capacity of the caller's buffers (cross-attention bank stride); `max_glosses` of the
    /// config until the caller narrows it.
    pub smax: usize,
}

impl Dims {
    /// Reads the config; [`Weights::bind`] checks the tensors against it.
    pub fn new(m: &ModelView<'_>) -> Result<Self, Error> {
        let c = m.config();
        if c.norm != NormPlacement::Post {
            return Err(Error::UnsupportedModel {
                what: "pre-LN (the float model is post-LN)",
            });
        }
        if usize::from(c.joints) != JOINTS {
            return Err(Error::UnsupportedModel {
                what: "joints other than the 50-joint layout",
            });
        }
        let d = usize::from(c.d_model);
        let heads = usize::from(c.heads);
        let none = Branches {
            attention: false,
            gcn: false,
        };
        let s = c.variant.spatial().unwrap_or(none);
        let t = c.variant.temporal().unwrap_or(none);
        let joint = c.variant.joint_tokens();
        let dims = Dims {
            variant: c.variant,
            joint,
            d,
            heads,
            // validate() guarantees heads >= 1 and divides d.
            dk: d / heads.max(1),
            ffn: usize::from(c.ffn_dim),
            n: if joint { JOINTS } else { 1 },
            enc_layers: usize::from(c.encoder_layers),
            dec_layers: usize::from(c.decoder_layers),
            window: usize::from(c.window),
            max_frames: usize::from(c.max_frames),
            vocab: usize::from(c.vocab_size),
            pe_k: usize::from(c.pe_k),
            s_attn: s.attention,
            s_gcn: s.gcn,
            t_attn: t.attention,
            t_gcn: t.gcn,
            eps: c.layer_norm_eps,
            counter_stop: c.counter_stop,
            smax: usize::from(c.max_glosses),
        };
        if joint && dims.pe_k == 0 {
            return Err(Error::UnsupportedModel {
                what: "a joint-token variant without Laplacian PE (pe_k = 0)",
            });
        }
        Ok(dims)
    }

    /// The network of these sizes (its tensors: [`schema`]), with the temporal offset-bias length
    /// `max_offset` (read from the file's layer-0 bias; 0 where only its name is needed).
    pub fn network(&self, max_offset: usize) -> schema::Network {
        schema::Network {
            variant: self.variant,
            d: self.d,
            heads: self.heads,
            ffn: self.ffn,
            encoder_layers: self.enc_layers,
            decoder_layers: self.dec_layers,
            vocab: self.vocab,
            pe_k: self.pe_k,
            max_offset,
        }
    }

    /// Whether the per-token self/temporal attention has a KV cache (T-GSA, or `pt`'s self-attention).
    pub fn cached(&self) -> bool {
        !self.joint || self.t_attn
    }
}

/// Every static activation scale the quantized path divides by must be positive and finite:
/// checked once at start so that a calibration-only file (scales still 0) fails up front.
pub(crate) fn check_scales(m: &ModelView<'_>) -> Result<(), Error> {
    for t in m.tensors() {
        let name = t.name();
        if takes_input_scale(name, t.dtype()) {
            let s = t.input_scale();
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidScale);
            }
        }
        if is_attention_scale(name) {
            let s = t.f32s().and_then(|v| v.get(0)).unwrap_or(0.0);
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidScale);
            }
        }
    }
    Ok(())
}
