//! Gated fusion of a local (GCN) and a global (GSA) branch, eq. 9–10:
//! `gate = σ(W¹ Y + W² GCN + W³ GSA + b)`, `out = (1 − gate) ⊙ GCN + gate ⊙ GSA`.

use candle_core::{Result, Tensor};

use super::linear::Linear;
use super::params::Vb;

/// The three projections of eq. 9; only `w1` carries the bias `b`.
#[derive(Debug, Clone)]
pub struct Gate {
    w1: Linear,
    w2: Linear,
    w3: Linear,
}

impl Gate {
    /// Gate over width `d`.
    pub fn new(vb: &Vb, d: usize) -> Result<Self> {
        Ok(Gate {
            w1: Linear::new(&vb.pp("w1"), d, d, true)?,
            w2: Linear::new(&vb.pp("w2"), d, d, false)?,
            w3: Linear::new(&vb.pp("w3"), d, d, false)?,
        })
    }

    /// Fuses `gcn` and `gsa` under the control of the sub-layer input `y`.
    pub fn forward(&self, y: &Tensor, gcn: &Tensor, gsa: &Tensor) -> Result<Tensor> {
        let pre = ((self.w1.forward(y)? + self.w2.forward(gcn)?)? + self.w3.forward(gsa)?)?;
        let gate = candle_nn::ops::sigmoid(&pre)?;
        // (1 − g)·gcn + g·gsa = gcn + g·(gsa − gcn): one fewer full-size tensor.
        gcn + gate.mul(&(gsa - gcn)?)?
    }
}
