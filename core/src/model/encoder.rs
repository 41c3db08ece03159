//! Gloss encoder (paper §III-B, eq. 4–5): `embed · √d + PE`, then post-LN blocks of self-attention
//! and a ReLU FFN. One sentence, no padding, so no key mask. Its output is consumed at once: the
//! cross-attention keys and values of every decoder layer are projected into their banks.

use super::bind::{Attention, Embed, EncoderLayer};
use super::ops::{Bank, Geom, inv_sqrt, scale_queries, sinusoid, sub, sub_mut};
use super::{Ctx, Dims};
use crate::Error;

/// f32 work areas of the encoder, each `S × d` unless noted.
#[derive(Debug)]
pub(crate) struct EncBufs<'a> {
    pub x: &'a mut [f32],
    pub q: &'a mut [f32],
    pub k: &'a mut [f32],
    pub v: &'a mut [f32],
    pub att: &'a mut [f32],
    pub y: &'a mut [f32],
    /// `S × ffn`.
    pub hid: &'a mut [f32],
    /// `S` logits.
    pub logits: &'a mut [f32],
}

/// Cross-attention `a`'s keys and values from the encoder memory `x` (`s` tokens) into `bank`
/// (capacity `s` rows per head); `k`, `v` are `s × d` work areas.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cross_kv(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    a: &Attention<'_>,
    s: usize,
    x: &[f32],
    k: &mut [f32],
    v: &mut [f32],
    bank: &mut Bank<'_>,
) -> Result<(), Error> {
    let d = dims.d;
    ctx.linear(&a.k, x, s, k)?;
    ctx.linear(&a.v, x, s, v)?;
    let g = Geom {
        heads: dims.heads,
        dk: dims.dk,
        cap: s,
    };
    for i in 0..s {
        bank.store(ctx, a, g, i, sub(k, i * d, d)?, sub(v, i * d, d)?)?;
    }
    Ok(())
}

/// Token embeddings `embed[id] · √d + PE(pos)` into `x` (`S × d`).
pub(crate) fn embed(
    ctx: &mut Ctx<'_, '_>,
    table: &Embed<'_>,
    d: usize,
    glosses: &[u16],
    x: &mut [f32],
) -> Result<(), Error> {
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation)]
    let sqrt_d = libm::sqrt(d as f64) as f32;
    for (i, &id) in glosses.iter().enumerate() {
        let row = sub_mut(x, i * d, d)?;
        let at = usize::from(id) * d;
        match table {
            Embed::F32(v) => {
                for (c, o) in row.iter_mut().enumerate() {
                    *o = v.get(at + c).unwrap_or(0.0) * sqrt_d;
                }
            }
            Embed::I8 { data, scales } => {
                let s = scales.get(usize::from(id)).unwrap_or(0.0);
                let q = sub(data, at, d)?;
                for (o, &b) in row.iter_mut().zip(q) {
                    *o = f32::from(b.cast_signed()) * s * sqrt_d;
                }
            }
        }
        let pe = sub_mut(ctx.ln, 0, d)?;
        sinusoid(ctx.s8.pe_div, i, pe);
        for (o, &p) in row.iter_mut().zip(pe.iter()) {
            *o += p;
        }
    }
    Ok(())
}

/// One encoder block `l` in place on `b.x` (`s` tokens).
pub(crate) fn block(
    ctx: &mut Ctx<'_, '_>,
    dims: &Dims,
    l: &EncoderLayer<'_>,
    s: usize,
    b: &mut EncBufs<'_>,
    bank: &mut Bank<'_>,
) -> Result<(), Error> {
    let d = dims.d;
    let a = &l.attn;
    let sd = s * d;
    ctx.linear(&a.q, b.x, s, b.q)?;
    scale_queries(b.q, sd, inv_sqrt(dims.dk))?;
    ctx.linear(&a.k, b.x, s, b.k)?;
    ctx.linear(&a.v, b.x, s, b.v)?;
    let g = Geom {
        heads: dims.heads,
        dk: dims.dk,
        cap: s,
    };
    for i in 0..s {
        bank.store(ctx, a, g, i, sub(b.k, i * d, d)?, sub(b.v, i * d, d)?)?;
    }
    for i in 0..s {
        let q = sub(b.q, i * d, d)?;
        let o = sub_mut(b.att, i * d, d)?;
        bank.attend(ctx, a, g, s, q, &|_, _| 0.0, b.logits, o)?;
    }
    ctx.project_add_norm(dims, &a.o, &l.norm1, s, b.att, b.x, b.y)?;
    ctx.ffn_add_norm(dims, &l.fc1, &l.fc2, &l.norm2, s, b.x, b.hid, b.y)?;
    ctx.tap(l.name, sub(b.x, 0, sd)?);
    Ok(())
}
