//! Keys and values of the frames decoded so far, appended along the sequence axis.

use candle_core::{Result, Tensor};

/// Cache of split keys and values, `(N, h, t, d_k)` each.
#[derive(Debug, Clone, Default)]
pub struct KvCache {
    kv: Option<(Tensor, Tensor)>,
}

impl KvCache {
    /// Appends one step's keys and values and returns everything cached.
    pub fn append(&mut self, k: Tensor, v: Tensor) -> Result<(Tensor, Tensor)> {
        let kv = match self.kv.take() {
            None => (k, v),
            Some((ck, cv)) => (Tensor::cat(&[&ck, &k], 2)?, Tensor::cat(&[&cv, &v], 2)?),
        };
        self.kv = Some(kv.clone());
        Ok(kv)
    }
}
