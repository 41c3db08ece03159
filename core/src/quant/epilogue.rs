//! The f32 epilogue shared by every kernel: `y = acc · (w_scale · x_scale) + bias`.
//!
//! Shared code is what makes the SIMD kernels bit-identical to the scalar reference: they only
//! produce the exact i32 `acc` differently. The order is fixed: the combined scale is rounded once
//! (`w_scale · x_scale`), then `acc as f32` (round to nearest even; exact below 2^24), one multiply,
//! one add. Rust does not contract the multiply and add into an FMA (it never does without an
//! explicit `mul_add`), so the result is the same on every target and in debug and release.

/// Output of one channel from its exact integer dot product.
#[inline(always)]
pub(super) fn epilogue(acc: i32, w_scale: f32, x_scale: f32, bias: Option<f32>) -> f32 {
    #[allow(clippy::cast_precision_loss)] // documented rounding, identical on every path
    let y = acc as f32 * (w_scale * x_scale);
    match bias {
        Some(b) => y + b,
        None => y,
    }
}
