//! One decoding step of the joint-token decoder (paper §III-C; host-tools `model/decoder.rs`
//! `JointDecoder::step`): 50 tokens per frame, each block spatial sub-layer → temporal sub-layer →
//! cross-attention → FFN, post-LN, then the joint and counter heads.
//!
//! Temporal state per layer and joint: an int8 key/value ring of `W` frames (frame `t` in slot
//! `t mod W`; attention over the last `min(t + 1, W)` frames, offset bias by age, clamped to
//! `max_offset − 1`) and the previous frame's sub-layer input for the temporal GCN
//! (`1·y_t − 0.5·y_{t−1}`, `y_{−1} = 0`).

use super::bind::{CrossFfn, Gate, JointInput, JointLayer, Linear, SubLayer};
use super::name::TensorName;
use super::ops::{Bank, Geom, StepBufs, inv_sqrt, mul, scale_queries, sinusoid, sub, sub_mut};
use super::{Ctx, Dims};
use crate::Error;
use crate::graph::JOINTS;
use crate::graph::temporal_offset_bias;
use crate::quant::sigmoid_in_place;

/// Decoder state that lives across frames.
#[derive(Debug)]
pub(crate) struct JointState<'a> {
    /// `pe_proj(laplacian_pe)`, `G × d`, fixed at start.
    pub pe_g: &'a mut [f32],
    /// Temporal-GCN inputs of the previous frame, `layers × G × d` (empty without temporal GCN).
    pub prev_y: &'a mut [f32],
    /// Temporal KV rings, `layers × G × W·d` keys and values.
    pub cache: Bank<'a>,
    /// Cross-attention banks, `layers × S_max·d`, the first `S·d` of each used.
    pub cross: Bank<'a>,
    /// Spatial-attention bank of the current frame, `G·d`.
    pub tmp: Bank<'a>,
}

/// `pe_g = pe_proj(laplacian_pe)` (no bias), once per sequence.
pub(crate) fn joint_pe(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    w: &JointInput<'_>,
    inp: &mut [f32],
    pe_g: &mut [f32],
) -> Result<(), Error> {
    let k = dims.pe_k;
    let inp = sub_mut(inp, 0, mul(JOINTS, k)?)?;
    for (o, v) in inp.iter_mut().zip(w.laplacian_pe.iter()) {
        *o = v;
    }
    ctx.linear(&w.pe_proj, inp, JOINTS, pe_g)
}

/// `c ← (1 − σ) ⊙ e + σ ⊙ c` with `σ = sigmoid(w1 y + w2 e + w3 c)` (eq. 9–10), as the float
/// model writes it: `e + σ ⊙ (c − e)`. `a`, `b` are work areas.
#[allow(clippy::too_many_arguments)]
fn gate(
    ctx: &mut Ctx<'_, '_>,
    w: &Gate<'_>,
    n: usize,
    y: &[f32],
    e: &[f32],
    c: &mut [f32],
    a: &mut [f32],
    b: &mut [f32],
) -> Result<(), Error> {
    let nd = y.len();
    ctx.linear(&w.w1, y, n, a)?;
    ctx.linear(&w.w2, e, n, b)?;
    for (p, &v) in sub_mut(a, 0, nd)?.iter_mut().zip(b.iter()) {
        *p += v;
    }
    ctx.linear(&w.w3, c, n, b)?;
    let a = sub_mut(a, 0, nd)?;
    for (p, &v) in a.iter_mut().zip(b.iter()) {
        *p += v;
    }
    sigmoid_in_place(a);
    for ((o, &g), &l) in c.iter_mut().zip(a.iter()).zip(e.iter()) {
        *o = l + g * (*o - l);
    }
    Ok(())
}

/// Decodes frame `t` from `prev` (`G × 3`, flattened joint-major): joints into `joints` (`G × 3`),
/// returns the counter.
#[allow(clippy::too_many_lines, clippy::too_many_arguments)]
pub(crate) fn joint_step(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    w: &JointInput<'_>,
    layers: &[JointLayer<'_>],
    heads: [&Linear<'_>; 2],
    t: usize,
    s_len: usize,
    prev: &[f32],
    st: &mut JointState<'_>,
    b: &mut StepBufs<'_>,
    joints: &mut [f32],
) -> Result<f32, Error> {
    let (d, g) = (dims.d, JOINTS);
    let nd = mul(g, d)?;
    let inv = inv_sqrt(dims.dk);
    let geom = |cap| Geom {
        heads: dims.heads,
        dk: dims.dk,
        cap,
    };

    // Tokens: joint_in(y_{t−1, g}) + pe_proj(PE_g) + PE(t).
    ctx.linear_refined(&w.joint_in, prev, g, b.x)?;
    let row = sub_mut(b.row, 0, d)?;
    sinusoid(ctx.s8.pe_div, t, row);
    let x = sub_mut(b.x, 0, nd)?;
    for ((xt, pt), _) in x
        .chunks_exact_mut(d.max(1))
        .zip(st.pe_g.chunks_exact(d.max(1)))
        .zip(0..g)
    {
        for ((o, &p), &r) in xt.iter_mut().zip(pt).zip(row.iter()) {
            *o = *o + p + r;
        }
    }
    ctx.tap(TensorName::top("decoder.embed"), x);

    let ring = mul(dims.window, d)?;
    let slot = t % dims.window.max(1);
    let n_keys = (t + 1).min(dims.window);
    for (layer, l) in layers.iter().enumerate() {
        // Spatial sub-layer: S-GSA over the G joints of this frame ‖ σ(gcn(L_sym · Y_t)).
        let sp = &l.spatial;
        if let Some(a) = &sp.attn {
            ctx.qkv(a, b.x, g, [&mut *b.q, &mut *b.a, &mut *b.b])?;
            scale_queries(b.q, nd, inv)?;
            for j in 0..g {
                st.tmp
                    .store(ctx, a, geom(g), j, sub(b.a, j * d, d)?, sub(b.b, j * d, d)?)?;
            }
            let bias = sp.bias;
            for i in 0..g {
                let add = |h: usize, j: usize| bias.get((h * g + i) * g + j).unwrap_or(0.0) * inv;
                let q = sub(b.q, i * d, d)?;
                let o = sub_mut(b.att, i * d, d)?;
                st.tmp.attend(ctx, a, geom(g), g, q, &add, b.logits, o)?;
            }
            ctx.linear(&a.o, b.att, g, b.c)?;
        }
        if let Some(gcn) = &sp.gcn {
            let x = sub(b.x, 0, nd)?;
            let z = sub_mut(b.a, 0, nd)?;
            for (i, zi) in z.chunks_exact_mut(d.max(1)).enumerate() {
                zi.fill(0.0);
                for (j, xj) in x.chunks_exact(d.max(1)).enumerate() {
                    let w = w.lsym.get(i * g + j).unwrap_or(0.0);
                    for (o, &v) in zi.iter_mut().zip(xj) {
                        *o += w * v;
                    }
                }
            }
            ctx.linear(gcn, b.a, g, b.e)?;
            sigmoid_in_place(sub_mut(b.e, 0, nd)?);
        }
        fuse(ctx, dims, sp, g, b)?;
        ctx.tap(sp.name, sub(b.x, 0, nd)?);

        // Temporal sub-layer, one token per joint: causal T-GSA over the ring ‖ temporal GCN.
        let tp = &l.temporal;
        if let Some(a) = &tp.attn {
            ctx.qkv(a, b.x, g, [&mut *b.q, &mut *b.a, &mut *b.b])?;
            scale_queries(b.q, nd, inv)?;
            let bias = tp.bias;
            let win = dims.window;
            let offsets = w.offsets;
            let last = offsets.saturating_sub(1);
            let add = |h: usize, s: usize| {
                let age = (slot + win - s) % win.max(1);
                bias.get(h * offsets + age.min(last)).unwrap_or(0.0) * inv
            };
            for j in 0..g {
                let mut bank = st.cache.part(mul(layer * g + j, ring)?, ring)?;
                bank.store(
                    ctx,
                    a,
                    geom(win),
                    slot,
                    sub(b.a, j * d, d)?,
                    sub(b.b, j * d, d)?,
                )?;
                let q = sub(b.q, j * d, d)?;
                let o = sub_mut(b.att, j * d, d)?;
                bank.attend(ctx, a, geom(win), n_keys, q, &add, b.logits, o)?;
            }
            ctx.linear(&a.o, b.att, g, b.c)?;
        }
        if let Some(gcn) = &tp.gcn {
            let (c0, c1) = (temporal_offset_bias(0), temporal_offset_bias(1));
            let prev_y = sub_mut(st.prev_y, mul(layer, nd)?, nd)?;
            let x = sub(b.x, 0, nd)?;
            let z = sub_mut(b.a, 0, nd)?;
            for ((o, &v), p) in z.iter_mut().zip(x).zip(prev_y.iter_mut()) {
                // y_{−1} = 0: the ring of previous inputs starts zeroed.
                *o = v * c0 + *p * c1;
                *p = v;
            }
            ctx.linear(gcn, b.a, g, b.e)?;
            sigmoid_in_place(sub_mut(b.e, 0, nd)?);
        }
        fuse(ctx, dims, tp, g, b)?;
        ctx.tap(tp.name, sub(b.x, 0, nd)?);

        cross_ffn(ctx, dims, &l.rest, layer, s_len, g, &mut st.cross, b)?;
        ctx.tap(l.rest.layer, sub(b.x, 0, nd)?);
    }

    // Heads: joints per token; the counter from the mean token.
    let [joint_out, counter_out] = heads;
    ctx.linear_refined(joint_out, b.x, g, joints)?;
    ctx.tap(TensorName::top("decoder.joint_out"), sub(joints, 0, 3 * g)?);
    let mean = sub_mut(b.row, 0, d)?;
    mean.fill(0.0);
    for xt in sub(b.x, 0, nd)?.chunks_exact(d.max(1)) {
        for (m, &v) in mean.iter_mut().zip(xt) {
            *m += v;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let inv_g = (1.0 / g as f64) as f32;
    for m in mean.iter_mut() {
        *m *= inv_g;
    }
    counter(ctx, counter_out, b)
}

/// The counter head on `b.row` (one token).
pub(crate) fn counter(
    ctx: &mut Ctx<'_, '_>,
    head: &Linear<'_>,
    b: &mut StepBufs<'_>,
) -> Result<f32, Error> {
    let mut out = [0f32; 1];
    ctx.linear_refined(head, b.row, 1, &mut out)?;
    ctx.tap(TensorName::top("decoder.counter_out"), &out);
    Ok(out[0])
}

/// Residual + LayerNorm of the sub-layer output: the gated fusion of GSA (`b.c`) and GCN
/// (`b.e`), or the one branch present.
fn fuse(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    sl: &SubLayer<'_>,
    n: usize,
    b: &mut StepBufs<'_>,
) -> Result<(), Error> {
    let nd = mul(n, dims.d)?;
    let x = sub_mut(b.x, 0, nd)?;
    let f = match (&sl.gate, sl.attn.is_some()) {
        (Some(w), _) => {
            let e = sub(b.e, 0, nd)?;
            let c = sub_mut(b.c, 0, nd)?;
            gate(ctx, w, n, x, e, c, b.a, b.b)?;
            c
        }
        (None, true) => sub_mut(b.c, 0, nd)?,
        // Binding leaves a sub-layer without attention only when it has a GCN.
        (None, false) => sub_mut(b.e, 0, nd)?,
    };
    ctx.add_norm(&sl.norm, x, f, dims.d, dims.eps)
}

/// Cross-attention over the encoder memory and the FFN, each post-LN, on `n` tokens of `b.x`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cross_ffn(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    l: &CrossFfn<'_>,
    layer: usize,
    s_len: usize,
    n: usize,
    cross: &mut Bank<'_>,
    b: &mut StepBufs<'_>,
) -> Result<(), Error> {
    let d = dims.d;
    let nd = mul(n, d)?;
    let inv = inv_sqrt(dims.dk);
    let a = &l.cross;
    ctx.linear(&a.q, b.x, n, b.q)?;
    scale_queries(b.q, nd, inv)?;
    let sd = mul(s_len, d)?;
    let bank = cross.part(mul(layer, mul(dims.smax, d)?)?, sd)?;
    let geom = Geom {
        heads: dims.heads,
        dk: dims.dk,
        cap: s_len,
    };
    for i in 0..n {
        let q = sub(b.q, i * d, d)?;
        let o = sub_mut(b.att, i * d, d)?;
        bank.attend(ctx, a, geom, s_len, q, &|_, _| 0.0, b.logits, o)?;
    }
    ctx.project_add_norm(dims, &a.o, &l.norm_cross, n, b.att, b.x, b.c)?;
    ctx.tap(l.cross_out, sub(b.x, 0, nd)?);
    ctx.ffn_add_norm(dims, &l.fc1, &l.fc2, &l.norm_ffn, n, b.x, b.hid, b.c)
}
