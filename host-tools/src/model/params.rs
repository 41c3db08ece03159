//! Named parameters with a seeded initialisation.
//!
//! candle cannot seed its CPU generator, so every parameter is drawn here from a fixed-seed
//! [`Rng`] stream in construction order: the same config and seed give bit-identical initial weights. Names are
//! PyTorch-style dotted paths (`decoder.layers.0.spatial.attn.q.weight`), listed in docs/TENSORS.md.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::rc::Rc;

use candle_core::{Device, Tensor, Var};

use crate::rng::Rng;

#[derive(Debug)]
struct Inner {
    vars: BTreeMap<String, Var>,
    rng: Rng,
}

/// All trainable parameters of one model, by name.
#[derive(Debug, Clone)]
pub struct Store {
    inner: Rc<RefCell<Inner>>,
    device: Device,
}

/// A view of a [`Store`] under a name prefix.
#[derive(Debug, Clone)]
pub struct Vb {
    store: Store,
    prefix: String,
}

impl Store {
    /// An empty store whose initial values come from `seed`.
    pub fn new(seed: u64, device: &Device) -> Self {
        Store {
            inner: Rc::new(RefCell::new(Inner {
                vars: BTreeMap::new(),
                rng: Rng::new(seed),
            })),
            device: device.clone(),
        }
    }

    /// The root view.
    pub fn root(&self) -> Vb {
        Vb {
            store: self.clone(),
            prefix: String::new(),
        }
    }

    /// Every parameter, sorted by name.
    pub fn vars(&self) -> Vec<(String, Var)> {
        self.inner
            .borrow()
            .vars
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }

    /// Number of scalar parameters.
    pub fn count(&self) -> usize {
        self.inner
            .borrow()
            .vars
            .values()
            .map(|v| v.elem_count())
            .sum()
    }
}

impl Vb {
    /// The view one level down.
    pub fn pp(&self, name: impl std::fmt::Display) -> Vb {
        let prefix = if self.prefix.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.prefix)
        };
        Vb {
            store: self.store.clone(),
            prefix,
        }
    }

    /// Device of the parameters.
    pub fn device(&self) -> &Device {
        &self.store.device
    }

    fn full(&self, name: &str) -> String {
        if self.prefix.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.prefix)
        }
    }

    /// Registers a parameter with the given initial values.
    pub fn from_values(
        &self,
        name: &str,
        dims: &[usize],
        values: Vec<f32>,
    ) -> candle_core::Result<Tensor> {
        let var = Var::from_vec(values, dims, &self.store.device)?;
        let t = var.as_tensor().clone();
        let full = self.full(name);
        let mut inner = self.store.inner.borrow_mut();
        if inner.vars.insert(full.clone(), var).is_some() {
            candle_core::bail!("parameter {full} registered twice");
        }
        Ok(t)
    }

    /// Registers a parameter drawn uniformly from [-bound, bound].
    pub fn uniform(&self, name: &str, dims: &[usize], bound: f32) -> candle_core::Result<Tensor> {
        let n = dims.iter().product();
        let values = {
            let mut inner = self.store.inner.borrow_mut();
            (0..n)
                .map(|_| (inner.rng.uniform() * 2.0 - 1.0) * bound)
                .collect()
        };
        self.from_values(name, dims, values)
    }

    /// Registers a parameter drawn from N(0, std²).
    pub fn normal(&self, name: &str, dims: &[usize], std: f32) -> candle_core::Result<Tensor> {
        let n = dims.iter().product();
        let values = {
            let mut inner = self.store.inner.borrow_mut();
            (0..n).map(|_| inner.rng.normal() * std).collect()
        };
        self.from_values(name, dims, values)
    }

    /// Registers a constant parameter.
    pub fn constant(&self, name: &str, dims: &[usize], value: f32) -> candle_core::Result<Tensor> {
        self.from_values(name, dims, vec![value; dims.iter().product()])
    }
}
