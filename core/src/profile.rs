//! Where a decoded and a drawn frame spend their instructions, per operation, on a Cortex-M.
//!
//! With the `op-profile` feature, `span` reads the SysTick current-value register (present on
//! every Armv6-M/Armv7-M core) before and after each operation of the decoder and the draw and adds
//! the ticks to that operation's total; the caller starts SysTick (reload `2^24 − 1`, free-running)
//! and converts ticks to instructions (`firmware-sim/m7`, `run.sh --ops`). Without the feature, or
//! on any other architecture, `span` is the bare call and [`totals`] stays zero: the normal
//! images and every host build are untouched by it.
//!
//! Spans never nest (each op is timed at one level), so the totals add up; what a frame spends
//! outside every span is the frame's count minus their sum. Each span costs about a dozen
//! instructions of its own (two register reads and the sum), which lands in its op's total.

/// An operation of the decoder or of the draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Op {
    /// Int8 products through the kernels, epilogue included (`quant::matmul`/`matvec`).
    Product,
    /// The second int8 pass over a rounding residual (`refine_product`), its quantising included.
    Refine,
    /// Quantising a Linear's input, a query or a probability row to int8.
    Quantize,
    /// Adding a Linear's bias.
    Bias,
    /// Residual add and LayerNorm.
    Norm,
    /// Attention logits' additive terms, softmax and the zeroed tail of a probability row.
    Softmax,
    /// Quantising keys and values into the KV banks.
    KvStore,
    /// The sinusoidal position encoding.
    Position,
    /// ReLU/GELU/sigmoid.
    Activation,
    /// Inverse kinematics, forward kinematics and the skinning matrices.
    Solve,
    /// Linear blend skinning of positions and normals.
    Skin,
    /// The camera fit over the posed frame.
    Fit,
    /// Clearing the colour and depth buffers.
    Clear,
    /// Projection, shading and triangle raster.
    Raster,
}

/// Number of [`Op`]s.
pub const OPS: usize = 14;

impl Op {
    /// Every op, in [`totals`] order.
    pub const ALL: [Op; OPS] = [
        Op::Product,
        Op::Refine,
        Op::Quantize,
        Op::Bias,
        Op::Norm,
        Op::Softmax,
        Op::KvStore,
        Op::Position,
        Op::Activation,
        Op::Solve,
        Op::Skin,
        Op::Fit,
        Op::Clear,
        Op::Raster,
    ];

    /// A short lower-case name (the key `run.sh --ops` prints).
    pub fn name(self) -> &'static str {
        match self {
            Op::Product => "product",
            Op::Refine => "refine",
            Op::Quantize => "quantize",
            Op::Bias => "bias",
            Op::Norm => "norm",
            Op::Softmax => "softmax",
            Op::KvStore => "kv_store",
            Op::Position => "position",
            Op::Activation => "activation",
            Op::Solve => "solve",
            Op::Skin => "skin",
            Op::Fit => "fit",
            Op::Clear => "clear",
            Op::Raster => "raster",
        }
    }
}

#[cfg(all(feature = "op-profile", target_arch = "arm"))]
mod counter {
    #![allow(unsafe_code)]

    use core::sync::atomic::{AtomicU32, Ordering};

    use super::OPS;

    const SYST_CVR: *const u32 = 0xE000_E018 as *const u32;

    pub static TOTALS: [AtomicU32; OPS] = [const { AtomicU32::new(0) }; OPS];

    #[inline(always)]
    pub fn now() -> u32 {
        // SAFETY: the SysTick current value register exists on every M-profile core and a read
        // has no side effect; this module is only built for the profiling images.
        unsafe { SYST_CVR.read_volatile() }
    }

    #[inline(always)]
    pub fn add(op: usize, then: u32, now: u32) {
        // SysTick counts down through 24 bits.
        let ticks = then.wrapping_sub(now) & 0x00FF_FFFF;
        if let Some(t) = TOTALS.get(op) {
            // One thread measures; load + store also works where fetch_add does not exist.
            t.store(
                t.load(Ordering::Relaxed).wrapping_add(ticks),
                Ordering::Relaxed,
            );
        }
    }
}

/// Runs `f`, adding its SysTick ticks to `op`'s total when profiling.
#[inline(always)]
pub(crate) fn span<R>(op: Op, f: impl FnOnce() -> R) -> R {
    #[cfg(all(feature = "op-profile", target_arch = "arm"))]
    {
        let then = counter::now();
        let r = f();
        counter::add(op as usize, then, counter::now());
        r
    }
    #[cfg(not(all(feature = "op-profile", target_arch = "arm")))]
    {
        let _ = op;
        f()
    }
}

/// SysTick ticks spent in each op since the last [`reset`], in [`Op::ALL`] order (all zero
/// without the `op-profile` feature on an Arm core).
pub fn totals() -> [u32; OPS] {
    #[cfg(all(feature = "op-profile", target_arch = "arm"))]
    {
        core::array::from_fn(|i| {
            counter::TOTALS
                .get(i)
                .map_or(0, |t| t.load(core::sync::atomic::Ordering::Relaxed))
        })
    }
    #[cfg(not(all(feature = "op-profile", target_arch = "arm")))]
    {
        [0; OPS]
    }
}

/// Sets every total to zero.
pub fn reset() {
    #[cfg(all(feature = "op-profile", target_arch = "arm"))]
    for t in &counter::TOTALS {
        t.store(0, core::sync::atomic::Ordering::Relaxed);
    }
}
