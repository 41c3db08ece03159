//! The host's one seeded generator: [`SplitMix64`] (`stgt_core::hash`) with the draws that
//! parameter initialisation, training batches and noise, and corpus splits and jitter take.
//!
//! Every stream is a pure function of its seed: that is what makes a training run repeatable and
//! resumable, and what lets the PyTorch trainer's twin (`train/stgt_train/data.py`, `SplitMix64`)
//! draw the same batches bit for bit. Changing a draw here changes every checkpoint and corpus built
//! after it; the goldens and `train/tests` hold it.

use stgt_core::hash::{Fnv1a64, SplitMix64};

/// A seeded SplitMix64 stream.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// The stream of `seed` for training (initial weights, batches, noise): the state is the seed
    /// XOR a fixed constant, as the Python twin seeds it.
    pub fn new(seed: u64) -> Self {
        Self::from_state(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// The stream whose state is `state` itself (corpus splits; the reference seeding).
    pub fn from_state(state: u64) -> Self {
        Rng(SplitMix64::new(state))
    }

    /// A stream for one item of a list: `seed` mixed with the 64-bit FNV-1a of `key`, so an
    /// item's draws do not depend on which other items are in the list.
    pub fn for_key(seed: u64, key: &str) -> Self {
        let mut h = Fnv1a64::new();
        h.bytes(key.as_bytes());
        let mut r = Self::from_state(seed ^ h.finish());
        r.next_u64();
        r
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1), from the top 24 bits (exact in f32).
    pub fn uniform(&mut self) -> f32 {
        self.0.unit()
    }

    /// Uniform integer in 0..n (n > 0; 0 when n is 0).
    pub fn below(&mut self, n: usize) -> usize {
        self.0.below(n as u64) as usize
    }

    /// Standard normal (Box–Muller, one value per two draws).
    pub fn normal(&mut self) -> f32 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }

    /// Uniform in [1 − x, 1 + x]; exactly 1 for x = 0 (and then draws nothing).
    pub fn around_one(&mut self, x: f32) -> f32 {
        if x == 0.0 {
            1.0
        } else {
            1.0 + x * (2.0 * self.uniform() - 1.0)
        }
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        self.0.shuffle(items);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_the_ones_checkpoints_and_corpora_were_built_with() {
        // Seeded as before the generators were merged: the training stream XORs its seed, the
        // corpus stream takes it as the state (SplitMix64's reference values from state 0).
        let mut r = Rng::from_state(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        let mut t = Rng::new(0x5DEE_CE66_D1CE_4E5B);
        assert_eq!(t.next_u64(), 0xe220_a839_7b1d_cdaf);
        let mut v = vec![0, 1, 2, 3, 4, 5, 6, 7];
        Rng::new(42).shuffle(&mut v);
        let mut w = vec![0, 1, 2, 3, 4, 5, 6, 7];
        let mut s = Rng::new(42);
        for i in (1..w.len()).rev() {
            let j = (s.next_u64() % (i as u64 + 1)) as usize;
            w.swap(i, j);
        }
        assert_eq!(v, w);
    }

    #[test]
    fn uniform_range_and_around_one() {
        let mut r = Rng::from_state(7);
        for _ in 0..1000 {
            assert!((0.0..1.0).contains(&r.uniform()));
            let a = r.around_one(0.1);
            assert!((0.9..=1.1).contains(&a));
            assert!(r.normal().is_finite());
        }
        assert_eq!(r.around_one(0.0), 1.0);
    }
}
