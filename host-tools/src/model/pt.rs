//! Frame-token decoder: the Progressive Transformers baseline (Table 2 "Transformer", variant `pt`).
//!
//! One token per frame: `Linear(G·3 → d)` of the previous frame + sinusoidal PE; post-LN blocks of
//! causal self-attention, encoder–decoder attention and FFN; heads `Linear(d → G·3)` and a counter.

use candle_core::{D, Result, Tensor};

use super::attention::{Attention, MASKED};
use super::config::ModelConfig;
use super::ffn::Ffn;
use super::kv_cache::KvCache;
use super::layer_norm::LayerNorm;
use super::linear::Linear;
use super::params::Vb;
use super::pe::sinusoidal;

#[derive(Debug, Clone)]
struct Block {
    self_attn: Attention,
    norm1: LayerNorm,
    cross: Attention,
    norm2: LayerNorm,
    ffn: Ffn,
    norm3: LayerNorm,
}

/// Per-layer decoding state.
#[derive(Debug, Clone)]
pub struct LayerCache {
    kv: KvCache,
    memory_kv: (Tensor, Tensor),
}

/// The frame-token decoder.
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    frame_in: Linear,
    layers: Vec<Block>,
    joint_out: Linear,
    counter_out: Linear,
    joints: usize,
    d: usize,
}

impl FrameDecoder {
    /// A decoder over frames of `joints` joints.
    pub fn new(vb: &Vb, cfg: &ModelConfig, joints: usize) -> Result<Self> {
        let d = cfg.d_model;
        let layers = (0..cfg.decoder_layers)
            .map(|i| {
                let vb = vb.pp("layers").pp(i);
                Ok(Block {
                    self_attn: Attention::new(&vb.pp("self_attn"), d, cfg.heads)?,
                    norm1: LayerNorm::new(&vb.pp("norm1"), d)?,
                    cross: Attention::new(&vb.pp("cross_attn"), d, cfg.heads)?,
                    norm2: LayerNorm::new(&vb.pp("norm2"), d)?,
                    ffn: Ffn::new(&vb.pp("ffn"), d, cfg.ffn)?,
                    norm3: LayerNorm::new(&vb.pp("norm3"), d)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(FrameDecoder {
            frame_in: Linear::new(&vb.pp("frame_in"), joints * 3, d, true)?,
            layers,
            joint_out: Linear::new(&vb.pp("joint_out"), d, joints * 3, true)?,
            counter_out: Linear::new(&vb.pp("counter_out"), d, 1, true)?,
            joints,
            d,
        })
    }

    fn embed(&self, inputs: &Tensor, start: usize) -> Result<Tensor> {
        let (b, t, g, c) = inputs.dims4()?;
        let pe = sinusoidal(start, t, self.d, inputs.device())?;
        self.frame_in
            .forward(&inputs.reshape((b, t, g * c))?)?
            .broadcast_add(&pe)
    }

    fn heads(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        let (b, t, _) = x.dims3()?;
        let joints = self.joint_out.forward(x)?.reshape((b, t, self.joints, 3))?;
        Ok((joints, self.counter_out.forward(x)?.squeeze(D::Minus1)?))
    }

    /// Teacher-forced decoding: joints `(B, T, G, 3)` and counter `(B, T)` for inputs `(B, T, G, 3)`;
    /// each layer's encoder–decoder attention weights go to `alignment` as `(B, h, T, S)`.
    pub fn forward(
        &self,
        memory: &Tensor,
        key_add: &Tensor,
        inputs: &Tensor,
        alignment: &mut Vec<Tensor>,
    ) -> Result<(Tensor, Tensor)> {
        let (_, t, _, _) = inputs.dims4()?;
        let mask: Vec<f32> = (0..t * t)
            .map(|n| if n % t <= n / t { 0.0 } else { MASKED })
            .collect();
        let mask = Tensor::from_vec(mask, (t, t), inputs.device())?;
        let mut x = self.embed(inputs, 0)?;
        for block in &self.layers {
            x = block
                .norm1
                .forward(&(&x + block.self_attn.forward(&x, &x, Some(&mask))?)?)?;
            let (c, w) = block.cross.forward_weights(&x, memory, Some(key_add))?;
            alignment.push(w);
            x = block.norm2.forward(&(&x + c)?)?;
            x = block.norm3.forward(&(&x + block.ffn.forward(&x)?)?)?;
        }
        self.heads(&x)
    }

    /// Fresh decoding state: encoder keys and values per layer.
    pub fn start(&self, memory: &Tensor) -> Result<Vec<LayerCache>> {
        self.layers
            .iter()
            .map(|block| {
                Ok(LayerCache {
                    kv: KvCache::default(),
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
        let mut x = self.embed(&prev.unsqueeze(1)?, t)?; // (B, 1, d)
        for (block, cache) in self.layers.iter().zip(caches.iter_mut()) {
            let q = block.self_attn.queries(&x)?;
            let (k, v) = block.self_attn.keys_values(&x)?;
            let (k, v) = cache.kv.append(k, v)?;
            x = block
                .norm1
                .forward(&(&x + block.self_attn.attend(&q, &k, &v, None)?)?)?;
            let q = block.cross.queries(&x)?;
            let (k, v) = &cache.memory_kv;
            x = block
                .norm2
                .forward(&(&x + block.cross.attend(&q, k, v, Some(key_add))?)?)?;
            x = block.norm3.forward(&(&x + block.ffn.forward(&x)?)?)?;
        }
        let (joints, counter) = self.heads(&x)?;
        Ok((joints.squeeze(1)?, counter.squeeze(1)?))
    }
}
