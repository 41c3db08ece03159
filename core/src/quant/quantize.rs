//! Symmetric per-tensor int8 quantisation of activations and its inverse.
//!
//! `q = clamp(round(x / scale), −127, 127)`, real value `x ≈ q · scale`.
//! - Rounding is half away from zero (`libm::roundf`, C's `round`): `0.5 → 1`, `−2.5 → −3`. It is
//!   the one rule for weights and activations, on host and device (the host calls these functions
//!   through stgt-core), so calibration and the device see the same grid. (PyTorch's `torch.round`
//!   is half-to-even; a float reference that fake-quantises must use this function instead.)
//! - Saturation to `[−127, 127]` (never −128, see [`Q_MAX`]); ±∞ saturate; NaN maps to 0, so a NaN
//!   never crosses a matmul.
//! - `x / scale` is one correctly rounded IEEE division, not a multiply by a stored reciprocal, so
//!   the result does not depend on how a caller precomputed `1/scale`.

use super::{Q_MAX, check_len};
use crate::Error;

/// Quantises one value with a scale already known to be positive and finite.
///
/// Equal to `clamp(libm::roundf(x / scale), −127, 127)` with NaN → 0 for every input (the tests
/// check both forms below against that one). Two bit-identical forms, one per kind of core:
/// `quantize_one_int` on Armv7E-M, where float compares are costly and the saturating
/// conversion is one instruction, `quantize_one_magic` elsewhere, whose select-only form
/// vectorises on x86-64.
#[inline]
pub fn quantize_one(x: f32, scale: f32) -> i8 {
    if cfg!(stgt_armv7em) {
        quantize_one_int(x, scale)
    } else {
        quantize_one_magic(x, scale)
    }
}

/// `1.5 · 2^23`: adding it to `|v| < 2^22` leaves an f32 whose unit in the last place is 1, so the
/// sum is `v` rounded to the nearest integer (ties to even, the IEEE default Rust guarantees) and
/// its bit pattern is `bits(MAGIC) + n`.
const MAGIC: f32 = 12_582_912.0;

/// [`quantize_one`] with float selects: after the clamp `|v| ≤ 127`; `n` is `v` rounded
/// half-to-even through [`MAGIC`]; `d = v − n` is exact, and an exact half (`d = ±0.5`) is moved
/// away from zero.
#[inline]
fn quantize_one_magic(x: f32, scale: f32) -> i8 {
    let max = f32::from(Q_MAX);
    let v = (x / scale).clamp(-max, max);
    // NaN survives `clamp`; make it 0 with a select.
    let v = if v.is_nan() { 0.0 } else { v };
    let s = v + MAGIC;
    let n = s.to_bits().wrapping_sub(MAGIC.to_bits()).cast_signed();
    let d = v - (s - MAGIC);
    let r = n + i32::from(d == 0.5 && v > 0.0) - i32::from(d == -0.5 && v < 0.0);
    // r ∈ [−127, 127] because v is, and ±127 are integers (no tie to move).
    #[allow(clippy::cast_possible_truncation)]
    let q = r as i8;
    q
}

/// [`quantize_one`] in integer steps: `k = trunc(2v)` is exact (doubling is exact; the cast
/// truncates, saturates ±∞ and maps NaN to 0), and for `k ≤ 2v < k + 1` the half-away-from-zero
/// rounding of `v` is `(k + 1) / 2` for `v ≥ 0` and `(k − 1) / 2` below (division truncating): a
/// tie `v = m + ½` has `k = 2m + 1` and goes to `m + 1`. `k` is first limited to ±255, whose
/// halves then saturate to ±127.
#[inline]
fn quantize_one_int(x: f32, scale: f32) -> i8 {
    #[allow(clippy::cast_possible_truncation)] // saturating by definition of `as`
    let k = ((x / scale) * 2.0) as i32;
    let k = k.clamp(-255, 255);
    // `k >> 31` is −1 below zero: `k + 1 − 2 = k − 1` there.
    let r = (k + 1 + ((k >> 31) << 1)) / 2;
    #[allow(clippy::cast_possible_truncation)]
    let q = r.clamp(-i32::from(Q_MAX), i32::from(Q_MAX)) as i8;
    q
}

/// `Ok` when `scale` is positive and finite (subnormals included), else [`Error::InvalidScale`].
pub(super) fn check_scale(scale: f32) -> Result<(), Error> {
    if scale > 0.0 && scale.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidScale)
    }
}

/// Quantises `x` (a vector, or a matrix flattened row-major) with one static `scale` into `out`.
///
/// Errors: [`Error::InvalidScale`] unless `scale` is positive and finite;
/// [`Error::LengthMismatch`] unless `out.len() == x.len()`.
pub fn quantize(x: &[f32], scale: f32, out: &mut [i8]) -> Result<(), Error> {
    check_scale(scale)?;
    check_len(x.len(), out.len())?;
    for (o, &v) in out.iter_mut().zip(x) {
        *o = quantize_one(v, scale);
    }
    Ok(())
}

/// The scale that maps `x`'s largest magnitude onto ±127, the finest grid on which nothing of
/// `x` saturates: `max|x_i| / 127`. `None` when that is zero or not finite (an all-zero row, or
/// one holding ±∞; NaN entries are skipped), where a caller falls back to a static scale.
pub fn row_scale(x: &[f32]) -> Option<f32> {
    // A compare and select, not `f32::max`: Armv7E-M's FPv4 has no VMAXNM, and `max` became a
    // call there. NaN compares false and is skipped either way. (Eight running maxima, which
    // x86-64 could compare side by side, cost the Cortex-M7 image 1 % more a frame.)
    let mut max = 0.0f32;
    for v in x {
        let a = v.abs();
        if a > max {
            max = a;
        }
    }
    let scale = max / f32::from(Q_MAX);
    (scale > 0.0 && scale.is_finite()).then_some(scale)
}

/// `out[i] = q[i] · scale` (exact for every int8 when `scale` is a power of two; otherwise one rounding).
///
/// Errors: [`Error::LengthMismatch`] unless `out.len() == q.len()`. The scale is not checked: any
/// value gives a defined IEEE result.
pub fn dequantize(q: &[i8], scale: f32, out: &mut [f32]) -> Result<(), Error> {
    check_len(q.len(), out.len())?;
    for (o, &v) in out.iter_mut().zip(q) {
        *o = f32::from(v) * scale;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_scale_puts_the_largest_magnitude_on_127() {
        let x = [0.5, -2.54, f32::NAN, 1.0];
        let s = row_scale(&x).unwrap();
        assert_eq!(s, 2.54 / 127.0);
        let mut q = [0i8; 4];
        quantize(&x, s, &mut q).unwrap();
        assert_eq!(q, [25, -127, 0, 50]);
        assert_eq!(row_scale(&[0.0, -0.0]), None);
        assert_eq!(row_scale(&[]), None);
        assert_eq!(row_scale(&[1.0, f32::NEG_INFINITY]), None);
    }

    #[test]
    fn rounds_half_away_from_zero_and_saturates() {
        let x = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.49,
            2.5,
            -2.5,
            126.5,
            127.4,
            200.0,
            -128.0,
            -1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut q = [0i8; 15];
        quantize(&x, 1.0, &mut q).unwrap();
        assert_eq!(
            q,
            [
                0, 0, 1, -1, 1, 3, -3, 127, 127, 127, -127, -127, 127, -127, 0
            ]
        );
    }

    /// The reference form of the rule: libm's `roundf`, then saturate, NaN → 0.
    fn reference(x: f32, scale: f32) -> i8 {
        let q = libm::roundf(x / scale);
        if q.is_nan() {
            0
        } else {
            q.clamp(-127.0, 127.0) as i8
        }
    }

    #[test]
    fn matches_roundf_on_halves_their_neighbours_and_random_bits() {
        for k in -600i32..=600 {
            let h = k as f32 * 0.25;
            for v in [
                h,
                f32::from_bits(h.to_bits() + 1),
                f32::from_bits(h.to_bits().wrapping_sub(1)),
            ] {
                for f in [quantize_one_int, quantize_one_magic] {
                    assert_eq!(f(v, 1.0), reference(v, 1.0), "{v}");
                }
            }
        }
        let mut s = 0x5167_0005u64;
        for _ in 0..1_000_000 {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let x = f32::from_bits((s >> 32) as u32);
            let scale = f32::from_bits(0x3c00_0000 + ((s >> 8) as u32 & 0x00ff_ffff)); // ~[0.008, 0.016)
            for f in [quantize_one_int, quantize_one_magic] {
                assert_eq!(f(x, scale), reference(x, scale), "{x} / {scale}");
            }
            // Also values inside the grid, where rounding matters.
            let y = (s as u32 as f32 / u32::MAX as f32 - 0.5) * 300.0;
            for f in [quantize_one_int, quantize_one_magic] {
                assert_eq!(f(y, 1.0), reference(y, 1.0), "{y}");
            }
        }
    }

    #[test]
    fn scale_divides() {
        let mut q = [0i8; 3];
        quantize(&[0.3, -0.25, 10.0], 0.1, &mut q).unwrap();
        // 0.3 / 0.1 = 2.9999998 in f32, −0.25 / 0.1 = −2.5 → −3 (half away from zero).
        assert_eq!(q, [3, -3, 100]);
        let mut back = [0f32; 3];
        dequantize(&q, 0.5, &mut back).unwrap();
        assert_eq!(back, [1.5, -1.5, 50.0]);
    }

    #[test]
    fn errors() {
        let mut q = [0i8; 2];
        for s in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(quantize(&[1.0, 2.0], s, &mut q), Err(Error::InvalidScale));
        }
        assert_eq!(
            quantize(&[1.0], 1.0, &mut q),
            Err(Error::LengthMismatch {
                expected: 1,
                actual: 2
            })
        );
        let mut f = [0f32; 1];
        assert_eq!(
            dequantize(&q, 1.0, &mut f),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 1
            })
        );
    }
}
