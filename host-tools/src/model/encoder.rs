//! Gloss encoder (paper §III-B): embedding · √d + sinusoidal PE (eq. 4), then post-LN transformer
//! blocks of self-attention (eq. 5) and FFN, each with a residual connection.

use candle_core::{Result, Tensor};

use super::attention::Attention;
use super::ffn::Ffn;
use super::layer_norm::LayerNorm;
use super::params::Vb;
use super::pe::sinusoidal;

/// One encoder block.
#[derive(Debug, Clone)]
struct Block {
    attn: Attention,
    norm1: LayerNorm,
    ffn: Ffn,
    norm2: LayerNorm,
}

/// The gloss encoder.
#[derive(Debug, Clone)]
pub struct Encoder {
    embed: Tensor,
    layers: Vec<Block>,
    d: usize,
}

impl Encoder {
    /// `vocab` tokens (index 0 is padding), `layers` blocks.
    pub fn new(
        vb: &Vb,
        vocab: usize,
        d: usize,
        heads: usize,
        ffn: usize,
        layers: usize,
    ) -> Result<Self> {
        let embed = vb
            .pp("embed")
            .normal("weight", &[vocab, d], (1.0 / d as f32).sqrt())?;
        let layers = (0..layers)
            .map(|i| {
                let vb = vb.pp("layers").pp(i);
                Ok(Block {
                    attn: Attention::new(&vb.pp("self_attn"), d, heads)?,
                    norm1: LayerNorm::new(&vb.pp("norm1"), d)?,
                    ffn: Ffn::new(&vb.pp("ffn"), d, ffn)?,
                    norm2: LayerNorm::new(&vb.pp("norm2"), d)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Encoder { embed, layers, d })
    }

    /// Encodes `tokens` (B × S, u32) into memory `B × S × d`; `key_add` (B × 1 × 1 × S) masks padding.
    pub fn forward(&self, tokens: &Tensor, key_add: &Tensor) -> Result<Tensor> {
        let (b, s) = tokens.dims2()?;
        let emb = self
            .embed
            .index_select(&tokens.flatten_all()?, 0)?
            .reshape((b, s, self.d))?;
        let pe = sinusoidal(0, s, self.d, tokens.device())?;
        let mut x = (emb * (self.d as f64).sqrt())?.broadcast_add(&pe)?;
        for block in &self.layers {
            x = block
                .norm1
                .forward(&(&x + block.attn.forward(&x, &x, Some(key_add))?)?)?;
            x = block.norm2.forward(&(&x + block.ffn.forward(&x)?)?)?;
        }
        Ok(x)
    }
}
