//! Temporal sub-layer of a decoder block: causal T-GSA (eq. 8) ‖ temporal GCN, fused by the gate.
//! Works on `(N, T, d)`: every joint of every sequence is one of the N rows.
//!
//! The bias of eq. 8 is parameterised by relative offset `i − j` (the chain Laplacian is Toeplitz),
//! one learnable value per head and offset up to `max_offset − 1`; older offsets share the last value,
//! so it is defined for any length and for a sliding window. Attention is causal: frame i sees j ≤ i.
//! The temporal GCN uses the causal half of the chain Laplacian row, `c₀ y_t + c₁ y_{t−1}`: the
//! `y_{t+1}` term of the symmetric chain would leak the future into teacher-forced training.

use candle_core::{Device, Result, Tensor};

use super::attention::{Attention, MASKED};
use super::config::BiasInit;
use super::gate::Gate;
use super::kv_cache::KvCache;
use super::linear::Linear;
use super::params::Vb;

/// T-GSA and/or temporal GCN.
#[derive(Debug, Clone)]
pub struct Temporal {
    attn: Option<(Attention, Tensor)>,
    gcn: Option<Linear>,
    gate: Option<Gate>,
    /// Causal chain Laplacian coefficients at offsets 0 and 1.
    chain: (f64, f64),
    max_offset: usize,
    d: usize,
}

/// Per-layer state of incremental decoding.
#[derive(Debug, Clone, Default)]
pub struct TemporalCache {
    kv: KvCache,
    prev: Option<Tensor>,
}

impl Temporal {
    /// `chain` is the chain-Laplacian row by offset (`chain[0]` diagonal, `chain[1]` neighbour).
    pub fn new(
        vb: &Vb,
        d: usize,
        heads: usize,
        (with_attn, with_gcn): (bool, bool),
        chain: &[f32],
        init: BiasInit,
    ) -> Result<Self> {
        let w = chain.len();
        let attn = if with_attn {
            let one: Vec<f32> = match init {
                BiasInit::Lsym => chain.to_vec(),
                BiasInit::Adjacency => chain
                    .iter()
                    .enumerate()
                    .map(|(i, &c)| if i == 0 { 0.0 } else { -c })
                    .collect(),
                BiasInit::Zero => vec![0.0; w],
            };
            let values = one.iter().copied().cycle().take(heads * w).collect();
            let bias = vb.from_values("bias", &[heads, w], values)?;
            Some((Attention::new(&vb.pp("attn"), d, heads)?, bias))
        } else {
            None
        };
        let gcn = if with_gcn {
            Some(Linear::new(&vb.pp("gcn"), d, d, true)?)
        } else {
            None
        };
        let gate = if with_attn && with_gcn {
            Some(Gate::new(&vb.pp("gate"), d)?)
        } else {
            None
        };
        let chain = (f64::from(chain[0]), f64::from(chain[1]));
        Ok(Temporal {
            attn,
            gcn,
            gate,
            chain,
            max_offset: w,
            d,
        })
    }

    /// Offsets `i − j` (clamped to the bias length) for query rows `rows` and key columns `0..cols`,
    /// with the additive causal mask.
    fn offsets(
        &self,
        rows: std::ops::Range<usize>,
        cols: usize,
        device: &Device,
    ) -> Result<(Tensor, Tensor)> {
        let n = rows.len() * cols;
        let mut idx = Vec::with_capacity(n);
        let mut mask = Vec::with_capacity(n);
        for i in rows.clone() {
            for j in 0..cols {
                idx.push(i.saturating_sub(j).min(self.max_offset - 1) as u32);
                mask.push(if j <= i { 0f32 } else { MASKED });
            }
        }
        Ok((
            Tensor::from_vec(idx, n, device)?,
            Tensor::from_vec(mask, (rows.len(), cols), device)?,
        ))
    }

    /// `(h, rows, cols)` additive logits: scaled relative-offset bias plus the causal mask.
    fn logit_add(
        &self,
        bias: &Tensor,
        scale: f64,
        rows: std::ops::Range<usize>,
        cols: usize,
    ) -> Result<Tensor> {
        let (idx, mask) = self.offsets(rows.clone(), cols, bias.device())?;
        let h = bias.dim(0)?;
        (bias.index_select(&idx, 1)?.reshape((h, rows.len(), cols))? * scale)?.broadcast_add(&mask)
    }

    fn gcn_out(&self, w: &Linear, y: &Tensor, prev: &Tensor) -> Result<Tensor> {
        let mixed = ((y * self.chain.0)? + (prev * self.chain.1)?)?;
        candle_nn::ops::sigmoid(&w.forward(&mixed)?)
    }

    fn fuse(&self, y: &Tensor, gsa: Option<Tensor>, gcn: Option<Tensor>) -> Result<Tensor> {
        match (gsa, gcn, &self.gate) {
            (Some(gsa), Some(gcn), Some(gate)) => gate.forward(y, &gcn, &gsa),
            (Some(gsa), None, _) => Ok(gsa),
            (None, Some(gcn), _) => Ok(gcn),
            _ => candle_core::bail!("temporal sub-layer without a branch"),
        }
    }

    /// Teacher-forced sub-layer output for `y` of shape `(N, T, d)`, before the residual.
    pub fn forward(&self, y: &Tensor) -> Result<Tensor> {
        let (_, t, _) = y.dims3()?;
        let gsa = match &self.attn {
            Some((attn, bias)) => {
                let add = self.logit_add(bias, attn.scale(self.d), 0..t, t)?;
                Some(attn.forward(y, y, Some(&add))?)
            }
            None => None,
        };
        let gcn = match &self.gcn {
            Some(w) => {
                // y_{t−1}, zero before the first frame.
                let prev = if t > 1 {
                    y.narrow(1, 0, t - 1)?.pad_with_zeros(1, 1, 0)?
                } else {
                    y.zeros_like()?
                };
                Some(self.gcn_out(w, y, &prev)?)
            }
            None => None,
        };
        self.fuse(y, gsa, gcn)
    }

    /// Output for frame `t` alone, `y` of shape `(N, 1, d)`, using and extending `cache`.
    pub fn step(&self, y: &Tensor, t: usize, cache: &mut TemporalCache) -> Result<Tensor> {
        let gsa = match &self.attn {
            Some((attn, bias)) => {
                let q = attn.queries(y)?;
                let (k, v) = attn.keys_values(y)?;
                let (k, v) = cache.kv.append(k, v)?;
                let add = self.logit_add(bias, attn.scale(self.d), t..t + 1, t + 1)?;
                Some(attn.attend(&q, &k, &v, Some(&add))?)
            }
            None => None,
        };
        let gcn = match &self.gcn {
            Some(w) => {
                let prev = match &cache.prev {
                    Some(p) => p.clone(),
                    None => y.zeros_like()?,
                };
                Some(self.gcn_out(w, y, &prev)?)
            }
            None => None,
        };
        cache.prev = Some(y.clone());
        self.fuse(y, gsa, gcn)
    }
}
