//! Layer normalisation over the last dimension, differentiable.
//!
//! candle-nn's fused `LayerNorm` has no backward pass (`apply_op3_no_bwd`), so training through it
//! would silently stop every gradient; this one is built from differentiable ops.

use candle_core::{D, Result, Tensor};

use super::params::Vb;

/// Matches PyTorch's default.
const EPS: f64 = 1e-5;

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
        let mean = x.mean_keepdim(D::Minus1)?;
        let centred = x.broadcast_sub(&mean)?;
        let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
        let inv = (var + EPS)?.sqrt()?.recip()?;
        centred
            .broadcast_mul(&inv)?
            .broadcast_mul(&self.weight)?
            .broadcast_add(&self.bias)
    }
}
