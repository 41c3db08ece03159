//! The scalar reference kernels: plain loops over `i32`, the twin every SIMD kernel is tested against.
//!
//! `matvec_scalar` computes `y[o] = Σ_j w[o][j] · x[j]` in i32 for each row, then the shared
//! epilogue. No overflow is possible (module bound, `cols ≤ MAX_IN`), so plain `+` and `*` are used;
//! in debug builds the overflow checks would catch a violation of that bound.

use super::kernel::XScale;
use super::{QMatrix, check_len, epilogue::epilogue, matrix::Int8};
use crate::Error;

/// Exact dot product of an int8 row and int8 activations of the same length.
#[inline]
pub(super) fn dot<W: Int8>(w: &[W], x: &[i8]) -> i32 {
    let mut acc = 0i32;
    for (&a, &b) in w.iter().zip(x) {
        acc += i32::from(a.to_i8()) * i32::from(b);
    }
    acc
}

/// Checks the arguments of a matrix product over `tokens` activation rows.
pub(super) fn check_args<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: XScale<'_>,
    bias: Option<&[f32]>,
    out: &[f32],
) -> Result<(), Error> {
    let x_len = tokens.checked_mul(w.cols()).ok_or(Error::SizeOverflow)?;
    check_len(x_len, x.len())?;
    let out_len = tokens.checked_mul(w.rows()).ok_or(Error::SizeOverflow)?;
    check_len(out_len, out.len())?;
    if let Some(b) = bias {
        check_len(w.rows(), b.len())?;
    }
    if let XScale::Token(s) = x_scale {
        check_len(tokens, s.len())?;
    }
    Ok(())
}

/// Reference `out = W x · (w_scale, x_scale) + bias` for one activation vector.
///
/// `x` holds `w.cols()` values quantised with `x_scale`, `bias` (if any) and `out` hold `w.rows()`.
/// Errors: [`Error::LengthMismatch`] on any other length.
pub fn matvec_scalar<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    matmul_scalar(w, x, 1, x_scale, bias, out)
}

/// Reference product for `tokens` activation rows: `x` is `[tokens × cols]`, `out` is
/// `[tokens × rows]`, both row-major; token `t` gets `out[t] = W x[t] + bias`, with one input
/// scale for all tokens or one each ([`XScale`]).
///
/// Errors: [`Error::LengthMismatch`] on any length that does not match the shapes.
pub fn matmul_scalar<'s, W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    let x_scale = x_scale.into();
    check_args(w, x, tokens, x_scale, bias, out)?;
    product(w, x, x_scale, bias, false, out);
    Ok(())
}

/// `out[t] += W x[t]` for `tokens` activation rows (no bias): the scalar product a second pass adds
/// onto a first one (the residual pass of the decoder's coordinate layers). Same exact integer
/// dot products and epilogue rounding as [`matmul_scalar`], then one f32 addition.
///
/// Errors: [`Error::LengthMismatch`] on any length that does not match the shapes.
pub fn matmul_accumulate_scalar<'s, W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    out: &mut [f32],
) -> Result<(), Error> {
    let x_scale = x_scale.into();
    check_args(w, x, tokens, x_scale, None, out)?;
    product(w, x, x_scale, None, true, out);
    Ok(())
}

/// A checked product (`check_args` passed), written or added into `out`.
pub(super) fn product<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    x_scale: XScale<'_>,
    bias: Option<&[f32]>,
    accumulate: bool,
    out: &mut [f32],
) {
    if w.rows() == 0 {
        return;
    }
    for (t, y) in out.chunks_exact_mut(w.rows()).enumerate() {
        let xt = token(x, w.cols(), t);
        let xs = x_scale.at(t);
        for (o, yo) in y.iter_mut().enumerate() {
            let v = epilogue(
                dot(w.row(o), xt),
                w.scale(o),
                xs,
                bias.and_then(|b| b.get(o).copied()),
            );
            *yo = if accumulate { *yo + v } else { v };
        }
    }
}

/// Activation row `t` of a `[tokens × cols]` batch (empty when `cols == 0` or past the end).
#[inline]
pub(super) fn token(x: &[i8], cols: usize, t: usize) -> &[i8] {
    let start = t.saturating_mul(cols);
    x.get(start..start.saturating_add(cols)).unwrap_or(&[])
}
