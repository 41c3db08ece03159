//! Layer normalisation over the last dimension, differentiable.
//!
//! candle-nn's fused `LayerNorm` has no backward pass (`apply_op3_no_bwd`), so training through it
//! would silently stop every gradient; this one uses [`super::rows::normalize`], which has one.

use candle_core::{Result, Tensor};

use super::params::Vb;

/// LayerNorm with affine `weight` (ones) and `bias` (zeros).
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    /// Normalises vectors of length `dim`.
    pub fn new(vb: &Vb, dim: usize) -> Result<Self> {
        Ok(LayerNorm {
            weight: vb.constant("weight", &[dim], 1.0)?,
            bias: vb.constant("bias", &[dim], 0.0)?,
        })
    }

    /// Applies the normalisation.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        super::rows::normalize(x)?
            .broadcast_mul(&self.weight)?
            .broadcast_add(&self.bias)
    }
}
