//! Named parameters with a seeded initialisation.
//!
//! candle cannot seed its CPU generator, so every parameter is drawn here from a fixed-seed SplitMix64
//! stream in construction order: the same config and seed give bit-identical initial weights. Names are
//! PyTorch-style dotted paths (`decoder.layers.0.spatial.attn.q.weight`), listed in docs/TENSORS.md.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::rc::Rc;

use candle_core::{Device, Tensor, Var};

/// SplitMix64: tiny, seedable, good enough for initialisation, batching and noise.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f32 {
        // 24 bits: every value exactly representable in f32.
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform integer in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f32 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            items.swap(i, self.below(i + 1));
        }
    }
}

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
