//! LayerNorm over one vector: `y = (x − μ) · (1 / √(σ² + ε)) · γ + β`.
//!
//! Two passes in index order — `μ = Σx / n`, then `σ² = Σ(x − μ)² / n` (biased, as PyTorch and the
//! float model) — rather than the one-pass `E[x²] − μ²`, which cancels catastrophically when
//! `|μ| ≫ σ` (the residual stream after many blocks). The operation order matches the float model
//! (`centred · inv · weight + bias`, `inv = recip(sqrt(var + eps))`), each step one f32 rounding.

use super::check_len;
use crate::Error;

/// ε of the float model's LayerNorm (PyTorch's default).
pub const LAYER_NORM_EPS: f32 = 1e-5;

/// Normalises `x` with affine `gamma`, `beta` into `out` (all the same length).
///
/// An empty vector is a no-op. NaN or ±∞ inputs propagate as NaN (the next quantiser maps them to
/// 0). Errors: [`Error::LengthMismatch`] unless `gamma`, `beta` and `out` have `x.len()` values.
pub fn layer_norm(
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    eps: f32,
    out: &mut [f32],
) -> Result<(), Error> {
    let n = x.len();
    check_len(n, gamma.len())?;
    check_len(n, beta.len())?;
    check_len(n, out.len())?;
    if n == 0 {
        return Ok(());
    }
    #[allow(clippy::cast_precision_loss)] // n is a model dimension, far below 2^24
    let nf = n as f32;
    let mut sum = 0.0f32;
    for &v in x {
        sum += v;
    }
    let mean = sum / nf;
    let mut sq = 0.0f32;
    for &v in x {
        let c = v - mean;
        sq += c * c;
    }
    let var = sq / nf;
    let inv = 1.0 / crate::math::sqrt(var + eps);
    for (((y, &v), &g), &b) in out.iter_mut().zip(x).zip(gamma).zip(beta) {
        *y = (v - mean) * inv * g + b;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_by_hand() {
        // x = [1, 2, 3]: μ = 2, σ² = 2/3, y = (x − 2) / √(2/3 + ε).
        let mut y = [0f32; 3];
        layer_norm(&[1.0, 2.0, 3.0], &[1.0; 3], &[0.0; 3], 0.0, &mut y).unwrap();
        let s = (1.5f32).sqrt();
        assert!((y[0] + s).abs() < 1e-6 && y[1] == 0.0 && (y[2] - s).abs() < 1e-6);
        // Affine: γ scales, β shifts.
        layer_norm(&[1.0, 2.0, 3.0], &[2.0; 3], &[1.0; 3], 0.0, &mut y).unwrap();
        assert!((y[0] - (1.0 - 2.0 * s)).abs() < 1e-6 && y[1] == 1.0);
    }

    #[test]
    fn constant_vector_gives_beta() {
        // σ² = 0: ε keeps the division finite and the centred values are exactly zero.
        let mut y = [9f32; 4];
        layer_norm(&[5.0; 4], &[3.0; 4], &[0.25; 4], LAYER_NORM_EPS, &mut y).unwrap();
        assert_eq!(y, [0.25; 4]);
    }

    #[test]
    fn two_pass_survives_a_large_mean() {
        // μ = 1e4, σ = 1: one-pass E[x²] − μ² would lose all digits in f32 (1e8 ± 1).
        let x = [1e4 - 1.0, 1e4 + 1.0, 1e4 - 1.0, 1e4 + 1.0];
        let mut y = [0f32; 4];
        layer_norm(&x, &[1.0; 4], &[0.0; 4], 0.0, &mut y).unwrap();
        assert_eq!(y, [-1.0, 1.0, -1.0, 1.0]);
    }

    #[test]
    fn lengths_checked() {
        let mut y = [0f32; 2];
        assert_eq!(
            layer_norm(&[1.0, 2.0], &[1.0], &[0.0; 2], 0.0, &mut y),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 1
            })
        );
        assert_eq!(layer_norm(&[], &[], &[], 0.0, &mut []), Ok(()));
    }
}
