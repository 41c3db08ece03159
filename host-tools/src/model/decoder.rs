//! Joint-token decoder (paper §III-C): every joint of every frame is a token.
//!
//! Input per frame is the previous frame's `G × 3` joints: token = shared `Linear(3 → d)` of the joint,
//! plus a projection of its Laplacian eigenvector PE, plus the frame's sinusoidal PE (eq. 4). A block is
//! spatial sub-layer → temporal sub-layer → encoder–decoder attention → FFN, each post-LN with a
//! residual. Heads: `Linear(d → 3)` per joint token; the counter from the mean of a frame's tokens.
//!
//! Layouts: the spatial sub-layer sees `(B·T, G, d)`, the temporal one `(B·G, T, d)`; cross-attention
//! and FFN are per token and run in whichever layout is current.

use candle_core::{D, Result, Tensor};

use super::attention::Attention;
use super::config::ModelConfig;
use super::ffn::Ffn;
use super::layer_norm::LayerNorm;
use super::linear::Linear;
use super::params::Vb;
use super::pe::sinusoidal;
use super::spatial::Spatial;
use super::temporal::{Temporal, TemporalCache};

#[derive(Debug, Clone)]
struct Block {
    spatial: Spatial,
    norm_s: LayerNorm,
    temporal: Temporal,
    norm_t: LayerNorm,
    cross: Attention,
    norm_c: LayerNorm,
    ffn: Ffn,
    norm_f: LayerNorm,
}

/// Per-layer decoding state.
#[derive(Debug, Clone)]
pub struct LayerCache {
    temporal: TemporalCache,
    memory_kv: (Tensor, Tensor),
}

/// The joint-token decoder of the STGT variants.
#[derive(Debug, Clone)]
pub struct JointDecoder {
    joint_in: Linear,
    pe_proj: Linear,
    laplacian_pe: Tensor,
    layers: Vec<Block>,
    joint_out: Linear,
    counter_out: Linear,
    d: usize,
}

impl JointDecoder {
    /// `lsym` (G × G) and `laplacian_pe` (G × k) are fixed buffers; `chain` the temporal Laplacian row.
    pub fn new(
        vb: &Vb,
        cfg: &ModelConfig,
        lsym: &Tensor,
        laplacian_pe: &Tensor,
        chain: &[f32],
    ) -> Result<Self> {
        let d = cfg.d_model;
        let (spatial, temporal) = match (cfg.variant.spatial(), cfg.variant.temporal()) {
            (Some(s), Some(t)) => ((s.attention, s.gcn), (t.attention, t.gcn)),
            _ => candle_core::bail!("variant {:?} has no joint-token decoder", cfg.variant),
        };
        let k = laplacian_pe.dim(1)?;
        let layers = (0..cfg.decoder_layers)
            .map(|i| {
                let vb = vb.pp("layers").pp(i);
                Ok(Block {
                    spatial: Spatial::new(
                        &vb.pp("spatial"),
                        d,
                        cfg.heads,
                        spatial,
                        lsym,
                        cfg.bias_init,
                    )?,
                    norm_s: LayerNorm::new(&vb.pp("norm_s"), d)?,
                    temporal: Temporal::new(
                        &vb.pp("temporal"),
                        d,
                        cfg.heads,
                        temporal,
                        chain,
                        cfg.bias_init,
                    )?,
                    norm_t: LayerNorm::new(&vb.pp("norm_t"), d)?,
                    cross: Attention::new(&vb.pp("cross_attn"), d, cfg.heads)?,
                    norm_c: LayerNorm::new(&vb.pp("norm_c"), d)?,
                    ffn: Ffn::new(&vb.pp("ffn"), d, cfg.ffn)?,
                    norm_f: LayerNorm::new(&vb.pp("norm_f"), d)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(JointDecoder {
            joint_in: Linear::new(&vb.pp("joint_in"), 3, d, true)?,
            pe_proj: Linear::new(&vb.pp("pe_proj"), k, d, false)?,
            laplacian_pe: laplacian_pe.clone(),
            layers,
            joint_out: Linear::new(&vb.pp("joint_out"), d, 3, true)?,
            counter_out: Linear::new(&vb.pp("counter_out"), d, 1, true)?,
            d,
        })
    }

    /// Tokens `(B, T, G, d)` for input frames `(B, T, G, 3)` starting at frame index `start`.
    fn embed(&self, inputs: &Tensor, start: usize) -> Result<Tensor> {
        let (_, t, _, _) = inputs.dims4()?;
        let spatial = self.pe_proj.forward(&self.laplacian_pe)?; // (G, d)
        let temporal = sinusoidal(start, t, self.d, inputs.device())?.unsqueeze(1)?; // (T, 1, d)
        self.joint_in
            .forward(inputs)?
            .broadcast_add(&spatial)?
            .broadcast_add(&temporal)
    }

    fn heads(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        // x: (B, T, G, d)
        let joints = self.joint_out.forward(x)?;
        let counter = self.counter_out.forward(&x.mean(2)?)?.squeeze(D::Minus1)?;
        Ok((joints, counter))
    }

    /// Teacher-forced decoding: joints `(B, T, G, 3)` and counter `(B, T)` for inputs `(B, T, G, 3)`;
    /// each layer's encoder–decoder attention weights go to `alignment` as `(B, h·G, T, S)`.
    pub fn forward(
        &self,
        memory: &Tensor,
        key_add: &Tensor,
        inputs: &Tensor,
        alignment: &mut Vec<Tensor>,
    ) -> Result<(Tensor, Tensor)> {
        let (b, t, g, _) = inputs.dims4()?;
        let d = self.d;
        let mut x = self.embed(inputs, 0)?.reshape((b * t, g, d))?; // (B·T, G, d)
        for block in &self.layers {
            let y = block.norm_s.forward(&(&x + block.spatial.forward(&x)?)?)?;
            let y = y
                .reshape((b, t, g, d))?
                .transpose(1, 2)?
                .contiguous()?
                .reshape((b * g, t, d))?;
            let y = block.norm_t.forward(&(&y + block.temporal.forward(&y)?)?)?;
            let y = y.reshape((b, g * t, d))?;
            let (c, w) = block.cross.forward_weights(&y, memory, Some(key_add))?;
            let (_, h, _, s) = w.dims4()?;
            alignment.push(w.reshape((b, h * g, t, s))?);
            let y = block.norm_c.forward(&(&y + c)?)?;
            let y = block.norm_f.forward(&(&y + block.ffn.forward(&y)?)?)?;
            x = y
                .reshape((b, g, t, d))?
                .transpose(1, 2)?
                .contiguous()?
                .reshape((b * t, g, d))?;
        }
        self.heads(&x.reshape((b, t, g, d))?)
    }

    /// Fresh decoding state: encoder keys and values per layer.
    pub fn start(&self, memory: &Tensor) -> Result<Vec<LayerCache>> {
        self.layers
            .iter()
            .map(|block| {
                Ok(LayerCache {
                    temporal: TemporalCache::default(),
                    memory_kv: block.cross.keys_values(memory)?,
                })
            })
            .collect()
    }

    /// Decodes frame `t` from the previous frame `(B, G, 3)`: joints `(B, G, 3)`, counter `(B)`.
    pub fn step(
        &self,
        key_add: &Tensor,
        prev: &Tensor,
        t: usize,
        caches: &mut [LayerCache],
    ) -> Result<(Tensor, Tensor)> {
        let (b, g, _) = prev.dims3()?;
        let d = self.d;
        let mut x = self.embed(&prev.unsqueeze(1)?, t)?.reshape((b, g, d))?;
        for (block, cache) in self.layers.iter().zip(caches.iter_mut()) {
            let y = block.norm_s.forward(&(&x + block.spatial.forward(&x)?)?)?;
            let y = y.reshape((b * g, 1, d))?;
            let y = block
                .norm_t
                .forward(&(&y + block.temporal.step(&y, t, &mut cache.temporal)?)?)?;
            let y = y.reshape((b, g, d))?;
            let q = block.cross.queries(&y)?;
            let (k, v) = &cache.memory_kv;
            let y = block
                .norm_c
                .forward(&(&y + block.cross.attend(&q, k, v, Some(key_add))?)?)?;
            x = block.norm_f.forward(&(&y + block.ffn.forward(&y)?)?)?;
        }
        let (joints, counter) = self.heads(&x.unsqueeze(1)?)?;
        Ok((joints.squeeze(1)?, counter.squeeze(1)?))
    }
}
