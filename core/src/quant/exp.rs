//! `e^x` for `x ≤ 0`, the only exponentials the decoder takes: softmax after subtracting the row
//! maximum, and the logistic gate written so that its exponent is never positive.
//!
//! `libm::expf` is exact to the last bit but branchy and scalar; it was the largest single cost
//! of a decoded frame (8 % of a `bench decode` profile, most of the device side's softmax). This
//! version is straight-line f32 arithmetic the compiler can vectorise: Cody–Waite reduction
//! `x = n·ln 2 + r` with `|r| ≤ ln 2 / 2`, a degree-6 Taylor polynomial for `e^r` (truncation error
//! below `r⁷/7! ≈ 1.2·10⁻⁷` relative), and `2ⁿ` built from its exponent bits. Plain `+`/`×` with no
//! fused multiply-add, so the result is the same in every build and on every target.
//!
//! Accuracy: within 4·10⁻⁷ relative of `libm::expf` for every `x` in `[−87, 0]` (tested); inputs
//! below −87 (where `e^x` < 1.7·10⁻³⁸ leaves the normal range) give 0, `−∞` gives 0, NaN stays NaN.

/// `log₂ e`.
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// `ln 2` split into a part with trailing zero bits (so `n · LN2_HI` is exact for `|n| ≤ 128`) and
/// the remainder.
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
/// Below this, `e^x` is under the smallest normal f32: the result is 0.
const MIN_ARG: f32 = -87.0;
/// `1.5 · 2²³`: adding it rounds an f32 of magnitude below 2²² to an integer (ties to even).
const ROUND: f32 = 12_582_912.0;

/// `e^x` for `x ≤ 0` (positive inputs are outside the contract and give an unspecified finite
/// value or ∞ for large ones, never a panic).
#[inline]
pub fn exp_nonpositive(x: f32) -> f32 {
    if x.is_nan() {
        return x;
    }
    if x < MIN_ARG {
        return 0.0;
    }
    // n = round(x / ln 2) ∈ [−126, 0]; its bits are read back from the rounded sum.
    let shifted = x * LOG2_E + ROUND;
    let n = shifted - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2ⁿ: n + 127 in the exponent field; n ≥ −126 keeps it normal.
    let bits = shifted.to_bits().wrapping_sub(ROUND.to_bits());
    let two_n = f32::from_bits((bits.wrapping_add(127) & 0xff) << 23);
    p * two_n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_over_the_whole_range() {
        let mut worst = 0.0f64;
        let steps = 200_000;
        for i in 0..=steps {
            let x = MIN_ARG * i as f32 / steps as f32;
            let want = f64::from(libm::expf(x));
            let got = f64::from(exp_nonpositive(x));
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 4e-7, "worst relative error {worst:e}");
    }

    #[test]
    fn edges() {
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert_eq!(exp_nonpositive(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp_nonpositive(-1000.0), 0.0);
        assert!(exp_nonpositive(f32::NAN).is_nan());
        assert!((exp_nonpositive(-1.0) - core::f32::consts::E.recip()).abs() < 1e-7);
        // Half-way points of the reduction round either way without a jump.
        let h = -0.5 * core::f32::consts::LN_2;
        let (a, b) = (exp_nonpositive(h - 1e-6), exp_nonpositive(h + 1e-6));
        assert!(a < b && b - a < 2e-6, "{a} {b}");
    }
}
