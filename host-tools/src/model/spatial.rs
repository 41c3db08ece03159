//! Spatial sub-layer of a decoder block: S-GSA (eq. 6) ‖ spatial GCN (eq. 7), fused by the gate
//! (eq. 9–10) when both are present. Works on `(N, G, d)`: every frame of every sequence is one of the
//! N rows, so a whole batch is one large product per projection.

use candle_core::{Result, Tensor};

use super::attention::Attention;
use super::config::BiasInit;
use super::gate::Gate;
use super::linear::Linear;
use super::params::Vb;

/// S-GSA and/or spatial GCN.
#[derive(Debug, Clone)]
pub struct Spatial {
    attn: Option<(Attention, Tensor)>,
    gcn: Option<Linear>,
    gate: Option<Gate>,
    lsym: Tensor,
    d: usize,
}

impl Spatial {
    /// `lsym` is the fixed `G × G` `L_sym` of eq. 3 (GCN operator and bias initialisation).
    pub fn new(
        vb: &Vb,
        d: usize,
        heads: usize,
        (with_attn, with_gcn): (bool, bool),
        lsym: &Tensor,
        init: BiasInit,
    ) -> Result<Self> {
        let g = lsym.dim(0)?;
        let attn = if with_attn {
            let l = lsym.flatten_all()?.to_vec1::<f32>()?;
            let one: Vec<f32> = match init {
                BiasInit::Lsym => l,
                BiasInit::Adjacency => (0..g * g)
                    .map(|i| if i / g == i % g { 0.0 } else { -l[i] })
                    .collect(),
                BiasInit::Zero => vec![0.0; g * g],
            };
            let values = one.iter().copied().cycle().take(heads * g * g).collect();
            let bias = vb.from_values("bias", &[heads, g, g], values)?;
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
        Ok(Spatial {
            attn,
            gcn,
            gate,
            lsym: lsym.clone(),
            d,
        })
    }

    /// Sub-layer output for `y` of shape `(N, G, d)`, before the residual.
    pub fn forward(&self, y: &Tensor) -> Result<Tensor> {
        let gsa = match &self.attn {
            Some((attn, bias)) => Some(attn.forward(y, y, Some(&(bias * attn.scale(self.d))?))?),
            None => None,
        };
        let gcn = match &self.gcn {
            Some(w) => Some(candle_nn::ops::sigmoid(&w.forward(&self.propagate(y)?)?)?),
            None => None,
        };
        match (gsa, gcn, &self.gate) {
            (Some(gsa), Some(gcn), Some(gate)) => gate.forward(y, &gcn, &gsa),
            (Some(gsa), None, _) => Ok(gsa),
            (None, Some(gcn), _) => Ok(gcn),
            _ => candle_core::bail!("spatial sub-layer without a branch"),
        }
    }

    /// `L_sym · Y_t` for every frame as one `G × G` by `G × (N·d)` product.
    fn propagate(&self, y: &Tensor) -> Result<Tensor> {
        let (n, g, d) = y.dims3()?;
        let cols = y.transpose(0, 1)?.contiguous()?.reshape((g, n * d))?;
        self.lsym
            .matmul(&cols)?
            .reshape((g, n, d))?
            .transpose(0, 1)?
            .contiguous()
    }
}
