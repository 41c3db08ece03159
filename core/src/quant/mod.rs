//! Int8 kernels and f32 glue of the device decoder (docs/DESIGN.md §5, the numeric contract).
//!
//! W8A8: weights are int8, symmetric, with one f32 scale per output channel
//! ([`quantize_per_channel`]); activations are int8 ([`quantize`]) with a scale per tensor or per
//! token ([`XScale`]; the decoder takes each row's own, [`row_scale`], and quantises
//! attention's probabilities as [`softmax_numerators`]);
//! products accumulate exactly in i32; the epilogue `acc · (w_scale · x_scale) + bias` is f32.
//! The glue between matmuls (LayerNorm, softmax, sigmoid, ReLU/GELU) is f32 through `libm`.
//!
//! Contract, for every function here:
//! - no heap and no panic: every length is checked against the shape and a mismatch is an
//!   [`Error::LengthMismatch`]; a reduction longer than [`MAX_IN`] is an [`Error::CapacityExceeded`];
//! - bit-for-bit reproducible: integer sums are exact, float sums run in one fixed order (index
//!   ascending), nothing is fused — Rust never contracts `a * b + c` into an FMA unless `mul_add` is
//!   written, and nothing here writes it;
//! - the SIMD kernels ([`Kernel::Avx2`], [`Kernel::Avx512Vnni`]) give results bit-identical to the
//!   scalar reference ([`matvec_scalar`], [`matmul_scalar`]): they differ only in how the exact i32
//!   dot products are formed and share the f32 epilogue. They are chosen at run time by `cpuid`
//!   ([`Kernel::best`]); all `unsafe` lives in the private `x86` module.
//!
//! Layouts: a weight matrix is `[out × in]` row-major ([`QMatrix`]); a batch of activations is
//! `[tokens × in]` row-major and its output `[tokens × out]` row-major, so each token is one
//! matrix-vector product `y = W x + b` (PyTorch's `Linear`).
//!
//! Bound: with every weight and activation in `[-128, 127]`, one product is at most `2^14` in
//! magnitude, so a dot product over `in ≤ 2^16` terms stays within `2^30` and can never overflow the
//! i32 accumulator. `in` above [`MAX_IN`] is refused rather than wrapped.

mod activation;
mod dsp;
mod epilogue;
mod exp;
mod kernel;
mod layer_norm;
mod matrix;
mod quantize;
mod scalar;
mod sigmoid;
mod softmax;
#[cfg(test)]
mod tests;
mod weights;
#[cfg(all(target_arch = "x86_64", not(miri)))]
mod x86;

use crate::Error;

pub use activation::{gelu, gelu_in_place, relu, relu_in_place};
pub use exp::exp_nonpositive;
pub use kernel::{
    Kernel, XScale, matmul, matmul_accumulate, matmul_accumulate_with, matmul_with, matvec,
    matvec_with,
};
pub use layer_norm::{LAYER_NORM_EPS, layer_norm};
pub use matrix::{Int8, QMatrix, Scales};
pub use quantize::{dequantize, quantize, quantize_one, row_scale};
pub use scalar::{matmul_accumulate_scalar, matmul_scalar, matvec_scalar};
pub use sigmoid::{sigmoid, sigmoid_in_place};
pub use softmax::{softmax_in_place, softmax_numerators};
pub use weights::quantize_per_channel;

/// Largest reduction length (`in`, the matrix columns) any kernel accepts: `2^16`, so that
/// `in · 128 · 128 = 2^30 < 2^31` and the i32 accumulator cannot overflow.
pub const MAX_IN: usize = 1 << 16;

/// Largest magnitude of a quantised value: symmetric int8 never uses −128, so that negation is
/// closed and the grid is the same on both sides of zero.
pub const Q_MAX: i8 = 127;

const _: () = assert!((MAX_IN as u64) * 128 * 128 <= i32::MAX as u64);

/// `Ok` when `actual == expected`, else [`Error::LengthMismatch`].
fn check_len(expected: usize, actual: usize) -> Result<(), Error> {
    if expected == actual {
        Ok(())
    } else {
        Err(Error::LengthMismatch { expected, actual })
    }
}
