//! Logistic sigmoid `σ(x) = 1 / (1 + e^{−x})`, the gate of the fusion (paper eq. 9–10).
//!
//! Written as `1 / (1 + e^{−x})` for `x ≥ 0` and `e^x / (1 + e^x)` below, so the exponent is never
//! positive ([`super::exp_nonpositive`]) and nothing overflows: every finite or infinite input
//! gives a value in `[0, 1]` (±∞ give exactly 1 and 0); NaN stays NaN.

use crate::profile::{Op, span};

/// σ of one value.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + super::exp_nonpositive(-x))
    } else {
        let e = super::exp_nonpositive(x);
        e / (1.0 + e)
    }
}

/// Applies σ to every element of `x`.
pub fn sigmoid_in_place(x: &mut [f32]) {
    span(Op::Activation, || {
        for v in x {
            *v = sigmoid(*v);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values() {
        assert_eq!(sigmoid(0.0), 0.5);
        assert_eq!(sigmoid(-200.0), 0.0);
        assert_eq!(sigmoid(200.0), 1.0);
        assert_eq!(sigmoid(f32::NEG_INFINITY), 0.0);
        assert_eq!(sigmoid(f32::INFINITY), 1.0);
        assert!(sigmoid(f32::NAN).is_nan());
        // Symmetric: σ(−x) = 1 − σ(x).
        for x in [0.1f32, 1.0, 3.7, 12.0] {
            assert!((sigmoid(-x) - (1.0 - sigmoid(x))).abs() < 1e-7, "{x}");
        }
        // σ(ln 3) = 3/4.
        assert!((sigmoid(3f32.ln()) - 0.75).abs() < 1e-7);
        let mut x = [0.0, 0.0];
        sigmoid_in_place(&mut x);
        assert_eq!(x, [0.5, 0.5]);
    }
}
