//! Adam with decoupled weight decay (AdamW), with its moments exposed so training can resume exactly.
//!
//! candle-nn's `AdamW` keeps its moments private, which makes a resumed run diverge from an
//! uninterrupted one; this is the same update with named, savable state.

use std::collections::HashMap;

use candle_core::{Result, Tensor, Var, backprop::GradStore};

/// AdamW over named parameters.
#[derive(Debug)]
pub struct AdamW {
    params: Vec<(String, Var, Var, Var)>,
    /// Updates applied so far (the bias correction uses it).
    pub t: usize,
    beta1: f64,
    beta2: f64,
    eps: f64,
    weight_decay: f64,
}

impl AdamW {
    /// Zero moments for `vars`; β = (0.9, 0.999), ε = 1e-8.
    pub fn new(vars: Vec<(String, Var)>, weight_decay: f64) -> Result<Self> {
        let params = vars
            .into_iter()
            .map(|(name, var)| {
                let m = Var::zeros(var.shape(), var.dtype(), var.device())?;
                let v = Var::zeros(var.shape(), var.dtype(), var.device())?;
                Ok((name, var, m, v))
            })
            .collect::<Result<_>>()?;
        Ok(AdamW {
            params,
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
        })
    }

    /// One update with learning rate `lr`.
    pub fn step(&mut self, grads: &GradStore, lr: f64) -> Result<()> {
        self.t += 1;
        let c1 = 1.0 / (1.0 - self.beta1.powi(self.t as i32));
        let c2 = 1.0 / (1.0 - self.beta2.powi(self.t as i32));
        for (_, theta, m, v) in &self.params {
            let Some(g) = grads.get(theta) else { continue };
            let m_next = ((m.as_tensor() * self.beta1)? + (g * (1.0 - self.beta1))?)?;
            let v_next = ((v.as_tensor() * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?;
            let update = ((&m_next * c1)? / ((&v_next * c2)?.sqrt()? + self.eps)?)?;
            let decayed = (theta.as_tensor() * (1.0 - lr * self.weight_decay))?;
            theta.set(&(decayed - (update * lr)?)?)?;
            m.set(&m_next)?;
            v.set(&v_next)?;
        }
        Ok(())
    }

    /// Moments by name (`m.<param>`, `v.<param>`).
    pub fn state(&self) -> Vec<(String, Tensor)> {
        self.params
            .iter()
            .flat_map(|(name, _, m, v)| {
                [
                    (format!("m.{name}"), m.as_tensor().clone()),
                    (format!("v.{name}"), v.as_tensor().clone()),
                ]
            })
            .collect()
    }

    /// Restores moments saved by [`AdamW::state`]; every parameter must be present with its shape.
    pub fn load_state(&mut self, state: &HashMap<String, Tensor>, t: usize) -> Result<()> {
        for (name, theta, m, v) in &self.params {
            for (key, var) in [(format!("m.{name}"), m), (format!("v.{name}"), v)] {
                let Some(saved) = state.get(&key) else {
                    candle_core::bail!("optimizer state lacks {key}")
                };
                if saved.shape() != theta.shape() {
                    candle_core::bail!(
                        "optimizer state {key} has shape {:?}, expected {:?}",
                        saved.shape(),
                        theta.shape()
                    );
                }
                var.set(saved)?;
            }
        }
        self.t = t;
        Ok(())
    }
}
