//! One decoding step of the frame-token `pt` decoder (Progressive Transformers; host-tools
//! `model/pt.rs` `FrameDecoder::step`): one token per frame, `frame_in(y_{t−1}) + PE(t)`, post-LN
//! blocks of causal self-attention (int8 KV ring of `W` frames), cross-attention and FFN.

use super::bind::{FrameLayer, Linear};
use super::joint::{counter, cross_ffn};
use super::name::TensorName;
use super::ops::{Bank, Geom, StepBufs, inv_sqrt, mul, scale_queries, sinusoid, sub, sub_mut};
use super::{Ctx, Dims};
use crate::Error;
use crate::graph::JOINTS;

/// Decoder state that lives across frames.
#[derive(Debug)]
pub(crate) struct FrameState<'a> {
    /// Self-attention KV rings, `layers × W·d` keys and values.
    pub cache: Bank<'a>,
    /// Cross-attention banks, `layers × S_max·d`.
    pub cross: Bank<'a>,
}

/// Decodes frame `t` from `prev` (`G × 3` flattened): joints into `joints` (`3·G`), returns the counter.
#[allow(clippy::too_many_arguments)]
pub(crate) fn frame_step(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    frame_in: &Linear<'_>,
    layers: &[FrameLayer<'_>],
    heads: [&Linear<'_>; 2],
    t: usize,
    s_len: usize,
    prev: &[f32],
    st: &mut FrameState<'_>,
    b: &mut StepBufs<'_>,
    joints: &mut [f32],
) -> Result<f32, Error> {
    let d = dims.d;
    let inv = inv_sqrt(dims.dk);
    ctx.linear_refined(frame_in, prev, 1, b.x)?;
    let row = sub_mut(b.row, 0, d)?;
    sinusoid(ctx.s8.pe_div, t, row);
    for (o, &p) in sub_mut(b.x, 0, d)?.iter_mut().zip(row.iter()) {
        *o += p;
    }
    ctx.tap(TensorName::top("decoder.embed"), sub(b.x, 0, d)?);
    let ring = mul(dims.window, d)?;
    let slot = t % dims.window.max(1);
    let n_keys = (t + 1).min(dims.window);
    let geom = Geom {
        heads: dims.heads,
        dk: dims.dk,
        cap: dims.window,
    };
    for (layer, l) in layers.iter().enumerate() {
        let a = &l.attn;
        ctx.qkv(a, b.x, 1, [&mut *b.q, &mut *b.a, &mut *b.b])?;
        scale_queries(b.q, d, inv)?;
        let mut bank = st.cache.part(mul(layer, ring)?, ring)?;
        bank.store(ctx, a, geom, slot, b.a, b.b)?;
        bank.attend(ctx, a, geom, n_keys, b.q, &|_, _| 0.0, b.logits, b.att)?;
        ctx.project_add_norm(dims, &a.o, &l.norm1, 1, b.att, b.x, b.c)?;
        cross_ffn(ctx, dims, &l.rest, layer, s_len, 1, &mut st.cross, b)?;
        ctx.tap(l.rest.layer, sub(b.x, 0, d)?);
    }
    let [joint_out, counter_out] = heads;
    ctx.linear_refined(joint_out, b.x, 1, joints)?;
    ctx.tap(
        TensorName::top("decoder.joint_out"),
        sub(joints, 0, 3 * JOINTS)?,
    );
    sub_mut(b.row, 0, d)?.copy_from_slice(sub(b.x, 0, d)?);
    counter(ctx, counter_out, b)
}
