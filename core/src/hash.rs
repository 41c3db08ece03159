//! The project's two fixed bit mixers, defined once for every crate: [`Fnv1a`] (checksums of
//! frames and framebuffers, golden hashes, per-item seeds) and [`SplitMix64`] (the seeded generator
//! behind parameter initialisation, training batches, data splits and test inputs).
//!
//! Both are pure integer arithmetic: the same input gives the same bits on every target, which is
//! what goldens, firmware logs and the PyTorch trainer's twin (`train/stgt_train/data.py`) rely on.
//! Neither is cryptographic. No heap, no panic.

/// A word FNV-1a runs in, with its offset basis and prime (Fowler–Noll–Vo, IETF draft
/// `draft-eastlake-fnv`).
pub trait FnvWord: Copy {
    /// Offset basis: the hash of no bytes.
    const OFFSET: Self;
    /// One step: `(h ^ byte) · prime`, wrapping.
    fn mix(self, byte: u8) -> Self;
}

impl FnvWord for u32 {
    const OFFSET: u32 = 0x811c_9dc5;
    fn mix(self, byte: u8) -> u32 {
        (self ^ u32::from(byte)).wrapping_mul(0x0100_0193)
    }
}

impl FnvWord for u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    fn mix(self, byte: u8) -> u64 {
        (self ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    }
}

/// FNV-1a over bytes, or over the little-endian bits of f32 values, in a 32- or 64-bit word.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a<W: FnvWord = u64>(W);

/// 32-bit FNV-1a (the firmware's frame and framebuffer checksums).
pub type Fnv1a32 = Fnv1a<u32>;
/// 64-bit FNV-1a (goldens, per-item seeds).
pub type Fnv1a64 = Fnv1a<u64>;

impl<W: FnvWord> Default for Fnv1a<W> {
    fn default() -> Self {
        Self(W::OFFSET)
    }
}

impl<W: FnvWord> Fnv1a<W> {
    /// The hash of no bytes.
    pub fn new() -> Self {
        Self::default()
    }

    /// Mixes `bytes` in, in order.
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.mix(b);
        }
    }

    /// Mixes in the bits of every value, in order, each as four little-endian bytes.
    pub fn f32s(&mut self, values: impl IntoIterator<Item = f32>) {
        for v in values {
            self.bytes(&v.to_bits().to_le_bytes());
        }
    }

    /// The hash so far.
    pub fn finish(&self) -> W {
        self.0
    }
}

/// SplitMix64 (Steele, Lea & Flood, OOPSLA 2014): a Weyl sequence through a 64-bit finaliser.
/// Tiny and seedable; its statistical quality is far beyond what shuffling a corpus, drawing
/// initial weights or test inputs needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator whose state is `state` (the reference implementation's seeding).
    pub const fn new(state: u64) -> Self {
        Self(state)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), from the top 24 bits (every value exact in f32).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform-ish integer in `0..n` (`next % n`; its bias is below `n / 2^64`); 0 when `n` is 0.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64().checked_rem(n).unwrap_or(0)
    }

    /// Fisher–Yates shuffle, last element first.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            // below(i + 1) <= i < len, so both indices are in bounds.
            let j = self.below(i as u64 + 1) as usize;
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_implementation() {
        // First outputs from state 0 of the reference C code (Vigna's splitmix64.c).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        let mut r = SplitMix64::new(7);
        for _ in 0..1000 {
            assert!((0.0..1.0).contains(&r.unit()));
            assert!(r.below(3) < 3);
        }
        assert_eq!(r.below(0), 0);
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        // draft-eastlake-fnv: "" and "a" and "foobar" in both widths.
        let h32 = |s: &str| {
            let mut h = Fnv1a32::new();
            h.bytes(s.as_bytes());
            h.finish()
        };
        let h64 = |s: &str| {
            let mut h = Fnv1a64::new();
            h.bytes(s.as_bytes());
            h.finish()
        };
        assert_eq!(h32(""), 0x811c_9dc5);
        assert_eq!(h32("a"), 0xe40c_292c);
        assert_eq!(h32("foobar"), 0xbf9c_f968);
        assert_eq!(h64(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(h64("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(h64("foobar"), 0x8594_4171_f739_67e8);
        let mut f = Fnv1a64::new();
        f.f32s([1.0]);
        let mut b = Fnv1a64::new();
        b.bytes(&1.0f32.to_bits().to_le_bytes());
        assert_eq!(f, b);
    }
}
