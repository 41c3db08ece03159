//! The operations every block is made of, each in one place: Linear (int8 or calibrating f32),
//! residual + LayerNorm, multi-head attention over an int8 (or f32) key/value bank, KV stores,
//! and the sinusoidal PE.
//!
//! Bank layout, per head: keys `[cap × d_k]` row-major (one row per key: the key matrix of
//! `q · kᵀ`), values transposed `[d_k × cap]` (one row per output feature: the matrix of `p · v`),
//! so both products are plain [`crate::quant::matvec`] calls with a per-tensor scale. Only rows
//! (keys) `0..n` are valid, and `p · v` reads only value columns `0..n` (a strided view).

use super::bind::{Attention, AttnScales, Linear, Norm};
use super::name::{Leaf, TensorName};
use super::{Dims, Observer, Tap};
use crate::Error;
use crate::profile::{Op, span};
use crate::quant::{
    Int8, QMatrix, Scales, XScale, layer_norm, matmul, matmul_accumulate, matvec, quantize,
    quantize_one, relu_in_place, row_scale, softmax_in_place, softmax_numerators,
};

/// Optional callbacks: with an observer the network runs in f32 (calibration).
#[derive(Default)]
pub(crate) struct Hooks<'h> {
    pub observer: Option<&'h mut dyn Observer>,
    pub tap: Option<&'h mut dyn Tap>,
}

impl core::fmt::Debug for Hooks<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Hooks")
            .field("observer", &self.observer.is_some())
            .field("tap", &self.tap.is_some())
            .finish()
    }
}

/// Capacity error for a slice of `len` that needed `end`.
fn short(end: usize, len: usize) -> Error {
    Error::CapacityExceeded {
        needed: end,
        max: len,
    }
}

/// `&s[a..a + n]`, or a capacity error.
pub(crate) fn sub<T>(s: &[T], a: usize, n: usize) -> Result<&[T], Error> {
    let end = a.checked_add(n).ok_or(Error::SizeOverflow)?;
    s.get(a..end).ok_or(short(end, s.len()))
}

/// `&mut s[a..a + n]`, or a capacity error.
pub(crate) fn sub_mut<T>(s: &mut [T], a: usize, n: usize) -> Result<&mut [T], Error> {
    let len = s.len();
    let end = a.checked_add(n).ok_or(Error::SizeOverflow)?;
    s.get_mut(a..end).ok_or(short(end, len))
}

/// `a · b`, or [`Error::SizeOverflow`].
pub(crate) fn mul(a: usize, b: usize) -> Result<usize, Error> {
    a.checked_mul(b).ok_or(Error::SizeOverflow)
}

/// Quantises the `tokens` rows of `x` (`cols` each) into `xq`, each on its own grid
/// ([`row_scale`]; `fallback`, the layer's calibrated `input_scale`, for a row with no finite
/// maximum), and writes each row's scale into `scales`. A static per-tensor scale spent most of
/// its steps on the largest token of the calibration set; a row's own scale gives every token the
/// whole int8 range (joint-token model, free-running error 0.0110 → 0.0090 shoulder widths,
/// models/README.md).
fn quantize_rows(
    x: &[f32],
    cols: usize,
    fallback: f32,
    xq: &mut [i8],
    scales: &mut [f32],
) -> Result<(), Error> {
    for (t, s) in scales.iter_mut().enumerate() {
        let row = sub(x, t * cols, cols)?;
        *s = row_scale(row).unwrap_or(fallback);
        quantize(row, *s, sub_mut(xq, t * cols, cols)?)?;
    }
    Ok(())
}

/// Adds `W · r` to `out` (`scales.len()` rows), where `r` is the rounding residual of quantising
/// `x` to `xq` at each row's scale, itself quantised at that scale / 254 (the residual lies
/// within half a step unless `x` was clipped) into `xq` and multiplied in int8: about 15 bits of
/// input precision from the int8 kernel, `rows · cols` more MACs per token. `scales` ends as the
/// residuals' scales.
fn refine_product<W: Int8>(
    m: &QMatrix<'_, W>,
    x: &[f32],
    xq: &mut [i8],
    scales: &mut [f32],
    out: &mut [f32],
) -> Result<(), Error> {
    let cols = m.cols();
    for (t, s) in scales.iter_mut().enumerate() {
        let xs = *s;
        *s = xs / 254.0;
        for (q, &v) in sub_mut(xq, t * cols, cols)?
            .iter_mut()
            .zip(sub(x, t * cols, cols)?)
        {
            *q = quantize_one(v - f32::from(*q) * xs, *s);
        }
    }
    matmul_accumulate(m, xq, scales.len(), XScale::Token(scales), out)
}

/// The int8 scratch of the quantized path.
#[derive(Debug)]
pub(crate) struct Scratch8<'a> {
    /// Quantised Linear inputs, `tokens × in`.
    pub x: &'a mut [i8],
    /// Their per-token scales (f32), one per token of the longest batch.
    pub x_scales: &'a mut [f32],
    /// One quantised query.
    pub q: &'a mut [i8],
    /// One quantised probability row.
    pub p: &'a mut [i8],
    /// The PE's divisors `10000^(2i/d)`, f64 little-endian bytes ([`fill_pe_divisors`]), filled
    /// once per word so that a frame's PE row costs no `pow`.
    pub pe_div: &'a mut [i8],
}

/// Everything an operation needs besides its f32 operands.
pub(crate) struct Ctx<'a, 'h> {
    pub hooks: &'a mut Hooks<'h>,
    pub s8: Scratch8<'a>,
    /// `2·d` f32: LayerNorm's γ and β copied out of the (possibly unaligned) file, or a PE row.
    pub ln: &'a mut [f32],
}

impl Ctx<'_, '_> {
    pub fn calibrating(&self) -> bool {
        self.hooks.observer.is_some()
    }

    fn observe(&mut self, name: &str, x: &[f32]) {
        if let Some(o) = self.hooks.observer.as_mut() {
            o.observe(name, x);
        }
    }

    /// The observer sees `x` under the scale tensor `leaf` of attention `a`.
    fn observe_scale(&mut self, a: &Attention<'_>, leaf: Leaf, x: &[f32]) {
        if let Some(o) = self.hooks.observer.as_mut() {
            // Bound names are short: their text always fits.
            if let Some(name) = a.name.leaf(leaf).text() {
                o.observe(&name, x);
            }
        }
    }

    /// The tap, if any, sees the output `x` of block `name`.
    pub fn tap(&mut self, name: TensorName, x: &[f32]) {
        if let Some(t) = self.hooks.tap.as_mut()
            && let Some(name) = name.text()
        {
            t.tap(&name, x);
        }
    }

    /// `out[t] = W x[t] + b` for `tokens` rows of `x`. Quantized: each row of `x` is quantised on
    /// its own scale ([`quantize_rows`], the weight's `input_scale` as the fallback), multiplied in
    /// i32, then the bias is added (the same single rounding the kernel epilogue would do). Calibrating: the observer sees `x`, and the product is f32
    /// over the dequantised weights, summed in index order.
    pub fn linear(
        &mut self,
        l: &Linear<'_>,
        x: &[f32],
        tokens: usize,
        out: &mut [f32],
    ) -> Result<(), Error> {
        self.linear_with(l, x, tokens, out, false)
    }

    /// [`Ctx::linear`] for a layer at the joint-coordinate interface (input embedding, heads): a
    /// second int8 pass over the input's rounding residual (see [`refine_product`]) whether or not
    /// the file gives the layer a `refine_scale`. Any other Linear refines when it has one.
    pub fn linear_refined(
        &mut self,
        l: &Linear<'_>,
        x: &[f32],
        tokens: usize,
        out: &mut [f32],
    ) -> Result<(), Error> {
        self.linear_with(l, x, tokens, out, true)
    }

    fn linear_with(
        &mut self,
        l: &Linear<'_>,
        x: &[f32],
        tokens: usize,
        out: &mut [f32],
        interface: bool,
    ) -> Result<(), Error> {
        let m = &l.w;
        let (rows, cols) = (m.rows(), m.cols());
        let x = sub(x, 0, mul(tokens, cols)?)?;
        let out = sub_mut(out, 0, mul(tokens, rows)?)?;
        if self.calibrating() {
            self.observe(l.name, x);
            for (xt, yt) in x
                .chunks_exact(cols.max(1))
                .zip(out.chunks_exact_mut(rows.max(1)))
            {
                for (o, y) in yt.iter_mut().enumerate() {
                    let s = m.scale(o);
                    let mut acc = 0.0f32;
                    for (&q, &v) in m.row(o).iter().zip(xt) {
                        acc += f32::from(q.cast_signed()) * s * v;
                    }
                    *y = acc;
                }
            }
        } else {
            let xq = sub_mut(self.s8.x, 0, x.len())?;
            let xs = sub_mut(self.s8.x_scales, 0, tokens)?;
            span(Op::Quantize, || {
                quantize_rows(x, cols, l.input_scale, xq, xs)
            })?;
            span(Op::Product, || {
                matmul(m, xq, tokens, XScale::Token(xs), None, out)
            })?;
            if l.refine || interface {
                span(Op::Refine, || refine_product(m, x, xq, xs, out))?;
            }
        }
        add_bias(l, out);
        Ok(())
    }

    /// The query, key and value projections of attention `a` from one input `x` (`tokens` rows)
    /// into `q`, `k` and `v`: three [`Ctx::linear`]s, with `x` quantised once when the three share
    /// an input scale (the converter calibrates them on the same tensor, so they do) and none has
    /// a residual pass (which rewrites the quantised input). The same bits either way.
    pub fn qkv(
        &mut self,
        a: &Attention<'_>,
        x: &[f32],
        tokens: usize,
        [q, k, v]: [&mut [f32]; 3],
    ) -> Result<(), Error> {
        let ls = [&a.q, &a.k, &a.v];
        let xs = a.q.input_scale;
        let shared = !self.calibrating()
            && ls.iter().all(|l| {
                l.input_scale.to_bits() == xs.to_bits() && !l.refine && l.w.cols() == a.q.w.cols()
            });
        if !shared {
            for (l, out) in ls.into_iter().zip([q, k, v]) {
                self.linear(l, x, tokens, out)?;
            }
            return Ok(());
        }
        let cols = a.q.w.cols();
        let x = sub(x, 0, mul(tokens, cols)?)?;
        let xq = sub_mut(self.s8.x, 0, x.len())?;
        let scales = sub_mut(self.s8.x_scales, 0, tokens)?;
        span(Op::Quantize, || quantize_rows(x, cols, xs, xq, scales))?;
        for (l, out) in ls.into_iter().zip([q, k, v]) {
            let out = sub_mut(out, 0, mul(tokens, l.w.rows())?)?;
            let scale = XScale::Token(scales);
            span(Op::Product, || matmul(&l.w, xq, tokens, scale, None, out))?;
            add_bias(l, out);
        }
        Ok(())
    }

    /// `x ← LN(x + att·Wₒ + b)` on `n` tokens: an attention's output projection `o`, then the
    /// residual and LayerNorm; `y` is scratch. Every self- and cross-attention sub-layer ends so.
    #[allow(clippy::too_many_arguments)]
    pub fn project_add_norm(
        &mut self,
        dims: &Dims,
        o: &Linear<'_>,
        norm: &Norm<'_>,
        n: usize,
        att: &[f32],
        x: &mut [f32],
        y: &mut [f32],
    ) -> Result<(), Error> {
        let nd = mul(n, dims.d)?;
        self.linear(o, att, n, y)?;
        self.add_norm(
            norm,
            sub_mut(x, 0, nd)?,
            sub_mut(y, 0, nd)?,
            dims.d,
            dims.eps,
        )
    }

    /// `x ← LN(x + FFN(x))` on `n` tokens: `fc1`, ReLU, `fc2`, then the residual and LayerNorm;
    /// `hid` and `y` are scratch. The end of every encoder and decoder block.
    #[allow(clippy::too_many_arguments)]
    pub fn ffn_add_norm(
        &mut self,
        dims: &Dims,
        fc1: &Linear<'_>,
        fc2: &Linear<'_>,
        norm: &Norm<'_>,
        n: usize,
        x: &mut [f32],
        hid: &mut [f32],
        y: &mut [f32],
    ) -> Result<(), Error> {
        let nd = mul(n, dims.d)?;
        self.linear(fc1, x, n, hid)?;
        relu_in_place(sub_mut(hid, 0, mul(n, dims.ffn)?)?);
        self.linear(fc2, hid, n, y)?;
        self.add_norm(
            norm,
            sub_mut(x, 0, nd)?,
            sub_mut(y, 0, nd)?,
            dims.d,
            dims.eps,
        )
    }

    /// `x ← LN(x + f)` per token (post-LN) with `norm`; `f` is overwritten by the sum.
    pub fn add_norm(
        &mut self,
        norm: &Norm<'_>,
        x: &mut [f32],
        f: &mut [f32],
        d: usize,
        eps: f32,
    ) -> Result<(), Error> {
        let (gamma, beta) = sub_mut(self.ln, 0, 2 * d)?.split_at_mut(d);
        span(Op::Norm, || {
            for ((o, p), (gv, bv)) in gamma
                .iter_mut()
                .zip(beta.iter_mut())
                .zip(norm.gamma.iter().zip(norm.beta.iter()))
            {
                *o = gv;
                *p = bv;
            }
            for (xt, ft) in x
                .chunks_exact_mut(d.max(1))
                .zip(f.chunks_exact_mut(d.max(1)))
            {
                for (s, &v) in ft.iter_mut().zip(xt.iter()) {
                    *s += v;
                }
                layer_norm(ft, gamma, beta, eps, xt)?;
            }
            Ok(())
        })
    }
}

/// Adds `l`'s bias (if any) to every row of `out`.
fn add_bias(l: &Linear<'_>, out: &mut [f32]) {
    if let Some(b) = l.bias {
        span(Op::Bias, || {
            for yt in out.chunks_exact_mut(l.w.rows().max(1)) {
                for (y, bv) in yt.iter_mut().zip(b.iter()) {
                    *y += bv;
                }
            }
        });
    }
}

/// f32 work areas of one decoding step: `N × d` each (N tokens per frame) unless noted.
#[derive(Debug)]
pub(crate) struct StepBufs<'a> {
    pub x: &'a mut [f32],
    pub a: &'a mut [f32],
    pub b: &'a mut [f32],
    pub c: &'a mut [f32],
    pub e: &'a mut [f32],
    pub q: &'a mut [f32],
    pub att: &'a mut [f32],
    /// `N × ffn`.
    pub hid: &'a mut [f32],
    /// One attention row (the longest key set).
    pub logits: &'a mut [f32],
    /// Head input / output staging: `max(3·G, G·pe_k)`.
    pub inp: &'a mut [f32],
    /// `d`: a PE row or a token mean.
    pub row: &'a mut [f32],
}

/// Keys and values of one attention, per head (module doc for the layout).
#[derive(Debug)]
pub(crate) enum Bank<'a> {
    /// Quantized path: int8 with the attention's `k_scale` / `v_scale`.
    I8 { k: &'a mut [i8], v: &'a mut [i8] },
    /// Calibration path.
    F32 { k: &'a mut [f32], v: &'a mut [f32] },
}

/// Geometry of a bank: heads, head width, rows per head.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Geom {
    pub heads: usize,
    pub dk: usize,
    pub cap: usize,
}

impl Bank<'_> {
    /// The sub-bank of `len` keys and `len` values starting at element `at` of both regions.
    pub fn part(&mut self, at: usize, len: usize) -> Result<Bank<'_>, Error> {
        Ok(match self {
            Bank::I8 { k, v } => Bank::I8 {
                k: sub_mut(k, at, len)?,
                v: sub_mut(v, at, len)?,
            },
            Bank::F32 { k, v } => Bank::F32 {
                k: sub_mut(k, at, len)?,
                v: sub_mut(v, at, len)?,
            },
        })
    }

    /// Stores key `k` and value `v` of attention `a` (each `heads · d_k`, head-major as PyTorch
    /// splits) at `slot`. Calibrating, the observer sees both first.
    pub fn store(
        &mut self,
        ctx: &mut Ctx<'_, '_>,
        a: &Attention<'_>,
        g: Geom,
        slot: usize,
        k: &[f32],
        v: &[f32],
    ) -> Result<(), Error> {
        let sc = a.scales;
        let d = mul(g.heads, g.dk)?;
        let k = sub(k, 0, d)?;
        let v = sub(v, 0, d)?;
        if slot >= g.cap {
            return Err(short(slot + 1, g.cap));
        }
        ctx.observe_scale(a, Leaf::KScale, k);
        ctx.observe_scale(a, Leaf::VScale, v);
        let block = mul(g.cap, g.dk)?;
        span(Op::KvStore, || self.store_heads(g, sc, block, slot, k, v))
    }

    /// The per-head writes of [`Bank::store`].
    fn store_heads(
        &mut self,
        g: Geom,
        sc: AttnScales,
        block: usize,
        slot: usize,
        k: &[f32],
        v: &[f32],
    ) -> Result<(), Error> {
        for h in 0..g.heads {
            let kh = sub(k, h * g.dk, g.dk)?;
            let vh = sub(v, h * g.dk, g.dk)?;
            match self {
                Bank::I8 { k: bk, v: bv } => {
                    let row = sub_mut(bk, h * block + slot * g.dk, g.dk)?;
                    for (o, &x) in row.iter_mut().zip(kh) {
                        *o = quantize_one(x, sc.k);
                    }
                    let vt = sub_mut(bv, h * block, block)?;
                    for (c, &x) in vh.iter().enumerate() {
                        if let Some(o) = vt.get_mut(c * g.cap + slot) {
                            *o = quantize_one(x, sc.v);
                        }
                    }
                }
                Bank::F32 { k: bk, v: bv } => {
                    sub_mut(bk, h * block + slot * g.dk, g.dk)?.copy_from_slice(kh);
                    let vt = sub_mut(bv, h * block, block)?;
                    for (c, &x) in vh.iter().enumerate() {
                        if let Some(o) = vt.get_mut(c * g.cap + slot) {
                            *o = x;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Multi-head attention `a` of one query `q` (already scaled by `1/√d_k`) over keys `0..n`:
    /// `out_h = softmax(q_h · K_hᵀ + add(h, s)) · V_h`, written head-major into `out` (`heads · d_k`).
    /// `logits` needs `cap` values.
    #[allow(clippy::too_many_arguments)]
    pub fn attend(
        &self,
        ctx: &mut Ctx<'_, '_>,
        a: &Attention<'_>,
        g: Geom,
        n: usize,
        q: &[f32],
        add: &dyn Fn(usize, usize) -> f32,
        logits: &mut [f32],
        out: &mut [f32],
    ) -> Result<(), Error> {
        let sc = a.scales;
        let d = mul(g.heads, g.dk)?;
        let q = sub(q, 0, d)?;
        let out = sub_mut(out, 0, d)?;
        if n > g.cap {
            return Err(short(n, g.cap));
        }
        let logits = sub_mut(logits, 0, g.cap)?;
        ctx.observe_scale(a, Leaf::QScale, q);
        let block = mul(g.cap, g.dk)?;
        for h in 0..g.heads {
            let qh = sub(q, h * g.dk, g.dk)?;
            let oh = sub_mut(out, h * g.dk, g.dk)?;
            let lg = sub_mut(logits, 0, n)?;
            match self {
                Bank::I8 { k, .. } => {
                    // Each head's query on its own finest grid (its `q_scale` only when the
                    // row has no finite maximum): the calibrated scale left a head's small
                    // queries a few steps wide.
                    let qq = sub_mut(ctx.s8.q, 0, g.dk)?;
                    let qs = row_scale(qh).unwrap_or(sc.q);
                    span(Op::Quantize, || quantize(qh, qs, qq))?;
                    let km = QMatrix::new(
                        sub(k, h * block, n * g.dk)?,
                        Scales::PerTensor(sc.k),
                        n,
                        g.dk,
                    )?;
                    span(Op::Product, || matvec(&km, qq, qs, None, lg))?;
                }
                Bank::F32 { k, .. } => {
                    let kh = sub(k, h * block, n * g.dk)?;
                    for (l, kr) in lg.iter_mut().zip(kh.chunks_exact(g.dk.max(1))) {
                        let mut acc = 0.0f32;
                        for (&a, &b) in qh.iter().zip(kr) {
                            acc += a * b;
                        }
                        *l = acc;
                    }
                }
            }
            span(Op::Softmax, || {
                for (s, l) in lg.iter_mut().enumerate() {
                    *l += add(h, s);
                }
            });
            match self {
                Bank::I8 { v, .. } => {
                    // The numerators `exp(l − max)` on the fixed grid 1/127, `1/Σ` folded into
                    // the product's scale (`softmax_numerators`). Only the `n` valid value
                    // columns: the rest would meet probability 0.
                    let sum = span(Op::Softmax, || softmax_numerators(lg));
                    let ps = PROBABILITY_GRID / sum;
                    if !(ps > 0.0 && ps.is_finite()) {
                        // Nothing to attend to (Σ = 0) or NaN logits: a zero row, as a NaN
                        // never crosses a product.
                        oh.fill(0.0);
                        continue;
                    }
                    let pq = sub_mut(ctx.s8.p, 0, n)?;
                    span(Op::Quantize, || quantize(lg, PROBABILITY_GRID, pq))?;
                    let vm = QMatrix::with_stride(
                        sub(v, h * block, block)?,
                        Scales::PerTensor(sc.v),
                        g.dk,
                        n,
                        g.cap,
                    )?;
                    span(Op::Product, || matvec(&vm, pq, ps, None, oh))?;
                }
                Bank::F32 { v, .. } => {
                    span(Op::Softmax, || softmax_in_place(lg));
                    ctx.observe_scale(a, Leaf::PScale, lg);
                    let vt = sub(v, h * block, block)?;
                    for (o, vr) in oh.iter_mut().zip(vt.chunks_exact(g.cap.max(1))) {
                        let mut acc = 0.0f32;
                        for (&p, &x) in lg.iter().zip(vr) {
                            acc += p * x;
                        }
                        *o = acc;
                    }
                }
            }
        }
        Ok(())
    }
}

/// The int8 grid of softmax numerators, whose largest is exactly 1 (`1 → 127`).
const PROBABILITY_GRID: f32 = 1.0 / 127.0;

/// Row `p` of the sinusoidal PE of eq. 4 (`sin` on even features, `cos` on odd), computed in f64
/// and rounded once to f32, as the float model does.
pub(crate) fn sinusoid(divisors: &[i8], p: usize, out: &mut [f32]) {
    span(Op::Position, || sinusoid_row(divisors, p, out));
}

/// Writes the PE divisors `10000^(2i/d)` of width `d` into `out` (8 bytes each, f64 little
/// endian; `⌈d/2⌉` of them), the per-word table [`sinusoid`] reads. The int8 scratch holds them as
/// bytes, so no bit pattern is ever reinterpreted as a float in between.
pub(crate) fn fill_pe_divisors(d: usize, out: &mut [i8]) {
    #[allow(clippy::cast_precision_loss)] // widths are far below 2^52
    for (pair, o) in out.chunks_exact_mut(8).take(d.div_ceil(2)).enumerate() {
        let div = libm::pow(10000.0, (2 * pair) as f64 / d as f64);
        for (b, v) in o.iter_mut().zip(div.to_le_bytes()) {
            *b = v.cast_signed();
        }
    }
}

/// Divisor `pair` of the table ([`fill_pe_divisors`]); `None` past its end.
fn pe_divisor(divisors: &[i8], pair: usize) -> Option<f64> {
    let b = divisors.get(8 * pair..8 * pair + 8)?;
    let mut bytes = [0u8; 8];
    for (o, &v) in bytes.iter_mut().zip(b) {
        *o = v.cast_unsigned();
    }
    Some(f64::from_le_bytes(bytes))
}

fn sinusoid_row(divisors: &[i8], p: usize, out: &mut [f32]) {
    let d = out.len();
    // Features 2i and 2i + 1 share one angle: one `sincos` per pair, which gives the same bits
    // as separate `sin` and `cos` (`sincos_is_sin_and_cos`); the divisor comes from the word's
    // table, or is computed where the table does not reach (a caller with a shorter one).
    #[allow(clippy::cast_precision_loss)] // positions and widths are far below 2^52
    for (pair, o) in out.chunks_mut(2).enumerate() {
        let div = pe_divisor(divisors, pair)
            .unwrap_or_else(|| libm::pow(10000.0, (2 * pair) as f64 / d as f64));
        let angle = p as f64 / div;
        let (sin, cos) = libm::sincos(angle);
        #[allow(clippy::cast_possible_truncation)]
        for (v, x) in o.iter_mut().zip([sin, cos]) {
            *v = x as f32;
        }
    }
}

/// The first `len` queries of `q` scaled by `inv` (`1/√d_k`) in place, before their dot products
/// with the keys.
pub(crate) fn scale_queries(q: &mut [f32], len: usize, inv: f32) -> Result<(), Error> {
    for v in sub_mut(q, 0, len)? {
        *v *= inv;
    }
    Ok(())
}

/// `1/√d_k` rounded once to f32, as candle's `Tensor * f64` does.
pub(crate) fn inv_sqrt(dk: usize) -> f32 {
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation)]
    {
        (1.0 / libm::sqrt(dk as f64)) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::quantize_per_channel;

    /// `|W x − out|` summed over rows, with `W` the dequantised int8 weights.
    fn error(q: &[i8], s: &[f32], x: &[f32], out: &[f32]) -> f32 {
        let cols = x.len();
        out.iter()
            .enumerate()
            .map(|(r, &y)| {
                let exact: f32 = q[r * cols..(r + 1) * cols]
                    .iter()
                    .zip(x)
                    .map(|(&w, &v)| f32::from(w) * s[r] * v)
                    .sum();
                (exact - y).abs()
            })
            .sum()
    }

    /// The PE row as eq. 4 writes it: a `pow` per feature, `sin` on even and `cos` on odd ones.
    fn sinusoid_by_feature(p: usize, out: &mut [f32]) {
        let d = out.len();
        for (c, o) in out.iter_mut().enumerate() {
            let i2 = (c - c % 2) as f64;
            let angle = p as f64 / libm::pow(10000.0, i2 / d as f64);
            *o = if c % 2 == 0 {
                libm::sin(angle)
            } else {
                libm::cos(angle)
            } as f32;
        }
    }

    #[test]
    fn sincos_is_sin_and_cos() {
        // Every position a model file allows (max_frames ≤ 2048, glosses ≤ 256) and more, at
        // widths from 1 to 256, odd ones included: the paired form changes no bit.
        for d in (1..=16).chain([31, 32, 48, 64, 96, 128, 255, 256]) {
            let (mut a, mut b) = (vec![0f32; d], vec![0f32; d]);
            let mut table = vec![0i8; 8 * d.div_ceil(2)];
            fill_pe_divisors(d, &mut table);
            for p in 0..=4096 {
                sinusoid_row(&table, p, &mut a);
                sinusoid_by_feature(p, &mut b);
                let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "d {d} position {p}");
                // Without a table the divisors are computed: the same bits.
                sinusoid_row(&[], p, &mut a);
                sinusoid_by_feature(p, &mut b);
                let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "d {d} position {p}");
            }
        }
    }

    #[test]
    fn the_residual_pass_removes_most_of_the_input_rounding_error() {
        let (rows, cols) = (3, 32);
        #[allow(clippy::cast_precision_loss)]
        let w: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0)
            .collect();
        let (mut q, mut s) = (vec![0i8; rows * cols], vec![0f32; rows]);
        quantize_per_channel(&w, rows, cols, &mut q, &mut s).unwrap();
        let m = QMatrix::new(&q, Scales::PerChannel(&s), rows, cols).unwrap();
        #[allow(clippy::cast_precision_loss)]
        let x: Vec<f32> = (0..cols)
            .map(|i| ((i * 13 % 29) as f32 - 14.0) / 7.0)
            .collect();
        let mut xq = vec![0i8; cols];
        let mut xs = [0f32];
        quantize_rows(&x, cols, 1.0, &mut xq, &mut xs).unwrap();
        // The row's own scale: its largest magnitude, 2.0, lands on 127.
        assert_eq!(xs[0], 2.0 / 127.0);
        let mut out = vec![0f32; rows];
        matmul(&m, &xq, 1, XScale::Token(&xs), None, &mut out).unwrap();
        let one_pass = error(&q, &s, &x, &out);
        refine_product(&m, &x, &mut xq, &mut xs, &mut out).unwrap();
        assert_eq!(xs[0], 2.0 / 127.0 / 254.0);
        let two_pass = error(&q, &s, &x, &out);
        assert!(one_pass > 1e-3, "the test input must round: {one_pass}");
        assert!(two_pass < one_pass / 50.0, "{two_pass} vs {one_pass}");
    }
}
