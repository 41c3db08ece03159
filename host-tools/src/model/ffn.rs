//! Position-wise feed-forward network `W₂ ReLU(W₁ x)` (paper §III-B).

use candle_core::{Result, Tensor};

use super::linear::Linear;
use super::params::Vb;

/// Two linear layers with a ReLU between.
#[derive(Debug, Clone)]
pub struct Ffn {
    fc1: Linear,
    fc2: Linear,
}

impl Ffn {
    /// `d → hidden → d`.
    pub fn new(vb: &Vb, d: usize, hidden: usize) -> Result<Self> {
        Ok(Ffn {
            fc1: Linear::new(&vb.pp("fc1"), d, hidden, true)?,
            fc2: Linear::new(&vb.pp("fc2"), hidden, d, true)?,
        })
    }

    /// Applies the network per token.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.fc2.forward(&self.fc1.forward(x)?.relu()?)
    }
}
