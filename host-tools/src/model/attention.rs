//! Multi-head scaled dot-product attention (eq. 5) with an additive logit term.
//!
//! `attend` computes `softmax(q kᵀ / √d_k + add) v` per head. The graph biases of eq. 6 and eq. 8,
//! `softmax((q kᵀ + L) / √d_k)`, are passed as `add = L / √d_k` (plus −∞-like masks), which keeps the
//! large logit tensor to one matmul and one broadcast add. Queries and keys/values are projected
//! separately so the step decoder can cache keys and values.

use candle_core::{D, Result, Tensor};

use super::linear::Linear;
use super::params::Vb;

/// Additive logit for masked positions; finite so a fully masked row stays NaN-free.
pub const MASKED: f32 = -1e9;

/// Projections of one attention layer.
#[derive(Debug, Clone)]
pub struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
}

impl Attention {
    /// `heads` heads over width `d`.
    pub fn new(vb: &Vb, d: usize, heads: usize) -> Result<Self> {
        Ok(Attention {
            q: Linear::new(&vb.pp("q"), d, d, true)?,
            k: Linear::new(&vb.pp("k"), d, d, true)?,
            v: Linear::new(&vb.pp("v"), d, d, true)?,
            o: Linear::new(&vb.pp("o"), d, d, true)?,
            heads,
        })
    }

    /// `1/√d_k` for width `d`.
    pub fn scale(&self, d: usize) -> f64 {
        1.0 / ((d / self.heads) as f64).sqrt()
    }

    /// `(N, L, d) → (N, h, L, d_k)`.
    fn split(&self, x: &Tensor) -> Result<Tensor> {
        let (n, l, d) = x.dims3()?;
        x.reshape((n, l, self.heads, d / self.heads))?
            .transpose(1, 2)?
            .contiguous()
    }

    /// Scaled queries `q / √d_k`, `(N, L, d) → (N, h, L, d_k)`.
    pub fn queries(&self, x: &Tensor) -> Result<Tensor> {
        let d = x.dim(D::Minus1)?;
        self.split(&(self.q.forward(x)? * self.scale(d))?)
    }

    /// Keys and values, each `(N, L, d) → (N, h, L, d_k)`.
    pub fn keys_values(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        Ok((
            self.split(&self.k.forward(x)?)?,
            self.split(&self.v.forward(x)?)?,
        ))
    }

    /// Attention output `(N, L_q, d)` from split queries, keys and values; `add` broadcasts to
    /// `(N, h, L_q, L_k)`.
    pub fn attend(
        &self,
        q: &Tensor,
        k: &Tensor,
        v: &Tensor,
        add: Option<&Tensor>,
    ) -> Result<Tensor> {
        Ok(self.attend_weights(q, k, v, add)?.0)
    }

    /// [`Attention::attend`], also returning the attention weights `(N, h, L_q, L_k)`.
    pub fn attend_weights(
        &self,
        q: &Tensor,
        k: &Tensor,
        v: &Tensor,
        add: Option<&Tensor>,
    ) -> Result<(Tensor, Tensor)> {
        let logits = q.matmul(&k.t()?)?;
        let weights = match add {
            Some(a) => super::rows::softmax_add(&logits, a)?,
            None => super::rows::softmax(&logits)?,
        };
        let out = weights.matmul(v)?; // (N, h, L_q, d_k)
        let (n, h, l, dk) = out.dims4()?;
        let out = self
            .o
            .forward(&out.transpose(1, 2)?.reshape((n, l, h * dk))?)?;
        Ok((out, weights))
    }

    /// Self- or cross-attention in one call: queries from `x`, keys and values from `src`.
    pub fn forward(&self, x: &Tensor, src: &Tensor, add: Option<&Tensor>) -> Result<Tensor> {
        Ok(self.forward_weights(x, src, add)?.0)
    }

    /// [`Attention::forward`], also returning the attention weights `(N, h, L_x, L_src)`.
    pub fn forward_weights(
        &self,
        x: &Tensor,
        src: &Tensor,
        add: Option<&Tensor>,
    ) -> Result<(Tensor, Tensor)> {
        let q = self.queries(x)?;
        let (k, v) = self.keys_values(src)?;
        self.attend_weights(&q, &k, &v, add)
    }
}
