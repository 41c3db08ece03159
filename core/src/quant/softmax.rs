//! Numerically safe softmax over one vector, in place: `y_i = exp(x_i − max) / Σ_j exp(x_j − max)`.
//!
//! Subtracting the maximum keeps every `exp` in `(0, 1]`, so nothing overflows and the largest
//! term is exactly 1 (the sum is at least 1). The sum runs in index order. Masked logits may be
//! −∞ (they get weight 0); a vector that is empty or entirely −∞ becomes all zeros — a defined
//! result for an attention row with nothing to attend to. NaN logits give NaN weights.

/// Replaces `x` by its softmax.
pub fn softmax_in_place(x: &mut [f32]) {
    let sum = softmax_numerators(x);
    if sum == 0.0 {
        return;
    }
    for v in x.iter_mut() {
        *v /= sum;
    }
}

/// The softmax without its division: replaces `x` by `exp(x_i − max)` (each in `[0, 1]`, the
/// largest exactly 1) and returns their sum `Σ`, so that `softmax = x / Σ`. The int8 attention
/// quantises these numerators on the fixed grid `1/127` and folds `1/Σ` into the product's scale,
/// which gives the probabilities of every row the whole int8 range (a flat row over 100 keys would
/// otherwise round to one or two steps of a static scale) and saves a division per key.
/// An empty or all −∞ `x` becomes zeros with `Σ = 0`; NaN logits give NaN.
pub fn softmax_numerators(x: &mut [f32]) -> f32 {
    let mut max = f32::NEG_INFINITY;
    for &v in x.iter() {
        if v > max {
            max = v;
        }
    }
    if max == f32::NEG_INFINITY {
        x.fill(0.0);
        return 0.0;
    }
    let mut sum = 0.0f32;
    for v in x.iter_mut() {
        *v = super::exp_nonpositive(*v - max);
        sum += *v;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_hand() {
        let mut x = [0.0, 0.0];
        softmax_in_place(&mut x);
        assert_eq!(x, [0.5, 0.5]);
        // [ln 1, ln 3] → [1/4, 3/4].
        let mut x = [0.0, 3f32.ln()];
        softmax_in_place(&mut x);
        assert!((x[0] - 0.25).abs() < 1e-7 && (x[1] - 0.75).abs() < 1e-7);
    }

    #[test]
    fn large_logits_and_masks() {
        // exp(1000) overflows f32; max-subtraction makes it exp(0) = 1.
        let mut x = [1000.0, 1000.0, f32::NEG_INFINITY, 1000.0];
        softmax_in_place(&mut x);
        let third = 1.0 / 3.0;
        assert_eq!(x, [third, third, 0.0, third]);
        let mut x = [f32::NEG_INFINITY; 3];
        softmax_in_place(&mut x);
        assert_eq!(x, [0.0; 3]);
        softmax_in_place(&mut []);
    }

    #[test]
    fn numerators_are_the_softmax_times_its_sum() {
        let mut x = [0.0, 3f32.ln(), f32::NEG_INFINITY];
        let sum = softmax_numerators(&mut x);
        // [ln 1, ln 3, −∞] → [1/3, 1, 0], Σ = 4/3.
        assert_eq!(x[1], 1.0);
        assert!((x[0] - 1.0 / 3.0).abs() < 1e-7 && x[2] == 0.0 && (sum - 4.0 / 3.0).abs() < 1e-6);
        // The largest numerator is exactly 1, whatever the logits' offset.
        let mut x = [-900.0, -1000.0];
        assert!(softmax_numerators(&mut x) >= 1.0 && x[0] == 1.0);
        let mut x = [f32::NEG_INFINITY; 2];
        assert_eq!((softmax_numerators(&mut x), x), (0.0, [0.0; 2]));
        assert_eq!(softmax_numerators(&mut []), 0.0);
    }
}
