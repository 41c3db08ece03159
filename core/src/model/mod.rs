//! The quantized STGT network: gloss encoder, joint-token decoder blocks (S-GSA ‖ GCN, T-GSA ‖ GCN,
//! gated fusion, cross-attention, FFN), the frame-token `pt` decoder, and the heads (DESIGN §4).
//!
//! It computes the same function as the float model's incremental `Stgt::step` (host-tools
//! `model/`): same tensor names (docs/TENSORS.md), same operations in the same order, post-LN,
//! ReLU FFN, PyTorch head split, logits `(q kᵀ + B)/√d_k`, sinusoidal PE (eq. 4) from f64 `libm`.
//!
//! Numerics (DESIGN §5): every matrix product takes int8 activations quantised with a static scale
//! (a Linear's `input_scale`; for attention products the `q_scale`, `k_scale`, `v_scale`, `p_scale`
//! tensors), accumulates in i32 through [`crate::quant`], and everything between products is f32.
//! Calibration mode (an [`Observer`] is present) runs the same graph in f32 with the int8 weights
//! dequantised, reporting each product's input where the device would quantise it.
//!
//! Contract: no heap, no panic. Every tensor is looked up by name and checked against the config by
//! [`Dims::new`] before anything runs; every slice access is checked and a short slice is an
//! [`Error::CapacityExceeded`], never an index panic.

mod encoder;
mod frame;
mod joint;
mod name;
mod ops;

pub(crate) use encoder::{EncBufs, block as encoder_block, cross_kv, embed as encoder_embed};
pub(crate) use frame::FrameState;
pub(crate) use frame::frame_step;
pub(crate) use joint::{JointState, joint_pe, joint_step};
pub(crate) use name::Name;
pub(crate) use ops::{Bank, Ctx, Hooks, Scratch8, StepBufs};

use stgt_weights::{DType, DecoderVariant, ModelView, NormPlacement, TensorView};

use crate::Error;
use crate::error::TensorName;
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

/// Sizes of one model, validated against its tensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dims {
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
    /// Length of the learnable temporal offset bias (`max_offset`), 0 without T-GSA.
    pub offsets: usize,
    pub eps: f32,
    pub counter_stop: f32,
    /// Gloss capacity of the caller's buffers (cross-attention bank stride); `max_glosses` of the
    /// config until the caller narrows it.
    pub smax: usize,
}

fn tensor_err(name: &Name, dim: u8, expected: usize, actual: usize) -> Error {
    Error::TensorShape {
        name: TensorName::new(name.as_str()),
        dim,
        expected,
        actual,
    }
}

/// The tensor `name`, with dtype and shape checked.
pub(crate) fn get<'m>(
    m: &ModelView<'m>,
    name: &Name,
    dtype: DType,
    shape: &[usize],
) -> Result<TensorView<'m>, Error> {
    let t = m
        .tensor(name.as_str())
        .ok_or(Error::MissingTensor(TensorName::new(name.as_str())))?;
    if t.dtype() != dtype {
        return Err(Error::TensorDType(TensorName::new(name.as_str())));
    }
    if t.shape().len() != shape.len() {
        return Err(tensor_err(name, u8::MAX, shape.len(), t.shape().len()));
    }
    for (i, (&a, &e)) in t.shape().iter().zip(shape).enumerate() {
        let a = usize::try_from(a).unwrap_or(usize::MAX);
        if a != e {
            #[allow(clippy::cast_possible_truncation)] // rank <= 4
            return Err(tensor_err(name, i as u8, e, a));
        }
    }
    Ok(t)
}

/// Checks that `<prefix>.weight` is `I8 [out, inp]` and, if `bias`, `<prefix>.bias` is `F32 [out]`.
fn check_linear(
    m: &ModelView<'_>,
    prefix: &Name,
    out: usize,
    inp: usize,
    bias: bool,
) -> Result<(), Error> {
    get(m, &prefix.with(".weight"), DType::I8, &[out, inp])?;
    if bias {
        get(m, &prefix.with(".bias"), DType::F32, &[out])?;
    }
    Ok(())
}

fn check_norm(m: &ModelView<'_>, prefix: &Name, d: usize) -> Result<(), Error> {
    get(m, &prefix.with(".weight"), DType::F32, &[d])?;
    get(m, &prefix.with(".bias"), DType::F32, &[d])?;
    Ok(())
}

/// Checks an attention block `<prefix>.{q,k,v,o}` and its four scales `<prefix>.{q,k,v,p}_scale`.
fn check_attention(m: &ModelView<'_>, prefix: &Name, d: usize) -> Result<(), Error> {
    for p in [".q", ".k", ".v", ".o"] {
        check_linear(m, &prefix.with(p), d, d, true)?;
    }
    for s in ATTENTION_SCALES {
        get(m, &prefix.with(s), DType::F32, &[1])?;
    }
    Ok(())
}

/// Suffixes of an attention block's static activation scales, in the order of use.
pub(crate) const ATTENTION_SCALES: [&str; 4] = [".q_scale", ".k_scale", ".v_scale", ".p_scale"];

fn check_gate(m: &ModelView<'_>, prefix: &Name, d: usize) -> Result<(), Error> {
    check_linear(m, &prefix.with(".gate.w1"), d, d, true)?;
    check_linear(m, &prefix.with(".gate.w2"), d, d, false)?;
    check_linear(m, &prefix.with(".gate.w3"), d, d, false)
}

impl Dims {
    /// Reads the config and checks every tensor the variant uses (names, dtypes, shapes).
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
        let (s, t) = match c.variant {
            DecoderVariant::Pt => ((false, false), (false, false)),
            DecoderVariant::SGsaGcn => ((true, false), (false, true)),
            DecoderVariant::GcnTGsa => ((false, true), (true, false)),
            DecoderVariant::StGsa => ((true, false), (true, false)),
            DecoderVariant::StGsaGcn => ((true, true), (true, true)),
        };
        let joint = c.variant != DecoderVariant::Pt;
        let mut dims = Dims {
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
            s_attn: s.0,
            s_gcn: s.1,
            t_attn: t.0,
            t_gcn: t.1,
            offsets: 0,
            eps: c.layer_norm_eps,
            counter_stop: c.counter_stop,
            smax: usize::from(c.max_glosses),
        };
        if joint && dims.pe_k == 0 {
            return Err(Error::UnsupportedModel {
                what: "a joint-token variant without Laplacian PE (pe_k = 0)",
            });
        }
        dims.check_tensors(m)?;
        Ok(dims)
    }

    fn check_tensors(&mut self, m: &ModelView<'_>) -> Result<(), Error> {
        let (d, g) = (self.d, JOINTS);
        let embed = Name::new("encoder.embed.weight");
        if get(m, &embed, DType::F32, &[self.vocab, d]).is_err() {
            get(m, &embed, DType::I8, &[self.vocab, d])?;
        }
        for i in 0..self.enc_layers {
            let l = Name::layer("encoder.layers.", i);
            check_attention(m, &l.with(".self_attn"), d)?;
            check_norm(m, &l.with(".norm1"), d)?;
            check_linear(m, &l.with(".ffn.fc1"), self.ffn, d, true)?;
            check_linear(m, &l.with(".ffn.fc2"), d, self.ffn, true)?;
            check_norm(m, &l.with(".norm2"), d)?;
        }
        get(m, &Name::new("buffers.rest_frame"), DType::F32, &[g, 3])?;
        let observed = Name::new("buffers.joint_observed");
        if m.tensor(observed.as_str()).is_some() {
            get(m, &observed, DType::F32, &[g])?;
        }
        let n_out = if self.joint { 3 } else { 3 * g };
        check_linear(m, &Name::new("decoder.joint_out"), n_out, d, true)?;
        check_linear(m, &Name::new("decoder.counter_out"), 1, d, true)?;
        if !self.joint {
            check_linear(m, &Name::new("decoder.frame_in"), d, 3 * g, true)?;
            for i in 0..self.dec_layers {
                let l = Name::layer("decoder.layers.", i);
                check_attention(m, &l.with(".self_attn"), d)?;
                check_attention(m, &l.with(".cross_attn"), d)?;
                check_linear(m, &l.with(".ffn.fc1"), self.ffn, d, true)?;
                check_linear(m, &l.with(".ffn.fc2"), d, self.ffn, true)?;
                for n in [".norm1", ".norm2", ".norm3"] {
                    check_norm(m, &l.with(n), d)?;
                }
            }
            return Ok(());
        }
        check_linear(m, &Name::new("decoder.joint_in"), d, 3, true)?;
        check_linear(m, &Name::new("decoder.pe_proj"), d, self.pe_k, false)?;
        if self.s_gcn {
            get(m, &Name::new("buffers.lsym"), DType::F32, &[g, g])?;
        }
        // The offset-bias length (`max_offset`) is read from layer 0 and must agree everywhere.
        if self.t_attn {
            let b = m
                .tensor("decoder.layers.0.temporal.bias")
                .ok_or(Error::MissingTensor(TensorName::new(
                    "decoder.layers.0.temporal.bias",
                )))?;
            self.offsets = b
                .shape()
                .get(1)
                .map_or(0, |&w| usize::try_from(w).unwrap_or(0));
            if self.offsets == 0 {
                return Err(tensor_err(
                    &Name::new("decoder.layers.0.temporal.bias"),
                    u8::MAX,
                    2,
                    b.shape().len(),
                ));
            }
        }
        for i in 0..self.dec_layers {
            let l = Name::layer("decoder.layers.", i);
            if self.s_attn {
                check_attention(m, &l.with(".spatial.attn"), d)?;
                get(m, &l.with(".spatial.bias"), DType::F32, &[self.heads, g, g])?;
            }
            if self.s_gcn {
                check_linear(m, &l.with(".spatial.gcn"), d, d, true)?;
            }
            if self.s_attn && self.s_gcn {
                check_gate(m, &l.with(".spatial"), d)?;
            }
            if self.t_attn {
                check_attention(m, &l.with(".temporal.attn"), d)?;
                get(
                    m,
                    &l.with(".temporal.bias"),
                    DType::F32,
                    &[self.heads, self.offsets],
                )?;
            }
            if self.t_gcn {
                check_linear(m, &l.with(".temporal.gcn"), d, d, true)?;
            }
            if self.t_attn && self.t_gcn {
                check_gate(m, &l.with(".temporal"), d)?;
            }
            check_attention(m, &l.with(".cross_attn"), d)?;
            check_linear(m, &l.with(".ffn.fc1"), self.ffn, d, true)?;
            check_linear(m, &l.with(".ffn.fc2"), d, self.ffn, true)?;
            for n in [".norm_s", ".norm_t", ".norm_c", ".norm_f"] {
                check_norm(m, &l.with(n), d)?;
            }
        }
        Ok(())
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
        if t.dtype() == DType::I8 && name.ends_with(".weight") && name != "encoder.embed.weight" {
            let s = t.input_scale();
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidScale);
            }
        }
        if ATTENTION_SCALES.iter().any(|s| name.ends_with(s)) {
            let s = t.f32s().and_then(|v| v.get(0)).unwrap_or(0.0);
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidScale);
            }
        }
    }
    Ok(())
}
