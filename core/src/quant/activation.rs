//! FFN non-linearities. The float model (host-tools `model/ffn.rs`, `W₂ ReLU(W₁ x)`) uses ReLU;
//! GELU (the exact erf form, PyTorch's default `gelu`, not the tanh approximation) is here for a
//! config that chooses it.
//!
//! ReLU maps NaN and −0.0 to +0.0, so its output is always a finite non-negative number for finite
//! input and never NaN.

use crate::profile::{Op, span};

/// `max(x, 0)`; NaN → 0.
#[inline]
pub fn relu(x: f32) -> f32 {
    if x > 0.0 { x } else { 0.0 }
}

/// Applies [`relu`] to every element.
pub fn relu_in_place(x: &mut [f32]) {
    span(Op::Activation, || {
        for v in x {
            *v = relu(*v);
        }
    });
}

/// `x · Φ(x) = x/2 · (1 + erf(x / √2))`.
#[inline]
pub fn gelu(x: f32) -> f32 {
    0.5 * x * (1.0 + libm::erff(x * core::f32::consts::FRAC_1_SQRT_2))
}

/// Applies [`gelu`] to every element.
pub fn gelu_in_place(x: &mut [f32]) {
    span(Op::Activation, || {
        for v in x {
            *v = gelu(*v);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relu_values() {
        let mut x = [-1.0, -0.0, 0.0, 2.5, f32::NAN, f32::INFINITY];
        relu_in_place(&mut x);
        assert_eq!(x, [0.0, 0.0, 0.0, 2.5, 0.0, f32::INFINITY]);
        assert!(relu(-0.0).is_sign_positive());
    }

    #[test]
    fn gelu_values() {
        assert_eq!(gelu(0.0), 0.0);
        // Φ(1) = 0.841344746..., Φ(−1) = 0.158655254... (standard normal CDF).
        assert!((gelu(1.0) - 0.841_344_7).abs() < 1e-6);
        assert!((gelu(-1.0) + 0.158_655_25).abs() < 1e-6);
        assert_eq!(gelu(-20.0), -0.0);
        assert_eq!(gelu(20.0), 20.0);
        let mut x = [0.0, 1.0];
        gelu_in_place(&mut x);
        assert_eq!(x[0], 0.0);
    }
}
