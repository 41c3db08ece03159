//! Fully connected layer `y = x Wᵀ + b`, PyTorch layout (`weight` is out × in).
//!
//! Any leading dimensions are flattened into one matrix product: small batched matmuls are
//! overhead-bound in candle (docs/DESIGN.md §10), one large one is not.

use candle_core::{Result, Tensor};

use super::params::Vb;

/// Linear layer.
#[derive(Debug, Clone)]
pub struct Linear {
    weight: Tensor,
    bias: Option<Tensor>,
}

impl Linear {
    /// `in_dim → out_dim`, initialised as PyTorch does: U(±1/√in).
    pub fn new(vb: &Vb, in_dim: usize, out_dim: usize, bias: bool) -> Result<Self> {
        let bound = 1.0 / (in_dim as f32).sqrt();
        let weight = vb.uniform("weight", &[out_dim, in_dim], bound)?;
        let bias = if bias {
            Some(vb.uniform("bias", &[out_dim], bound)?)
        } else {
            None
        };
        Ok(Linear { weight, bias })
    }

    /// Applies the layer over the last dimension.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims();
        let in_dim = dims[dims.len() - 1];
        let rows = x.elem_count() / in_dim;
        let y = x.reshape((rows, in_dim))?.matmul(&self.weight.t()?)?;
        let y = match &self.bias {
            Some(b) => y.broadcast_add(b)?,
            None => y,
        };
        let mut out = dims.to_vec();
        let last = out.len() - 1;
        out[last] = self.weight.dim(0)?;
        y.reshape(out)
    }
}
