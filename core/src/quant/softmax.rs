//! Numerically safe softmax over one vector, in place: `y_i = exp(x_i − max) / Σ_j exp(x_j − max)`.
//!
//! Subtracting the maximum keeps every `exp` in `(0, 1]`, so nothing overflows and the largest
//! term is exactly 1 (the sum is at least 1). The sum runs in index order. Masked logits may be
//! −∞ (they get weight 0); a vector that is empty or entirely −∞ becomes all zeros — a defined
//! result for an attention row with nothing to attend to. NaN logits give NaN weights.

/// Replaces `x` by its softmax.
pub fn softmax_in_place(x: &mut [f32]) {
    let mut max = f32::NEG_INFINITY;
    for &v in x.iter() {
        if v > max {
            max = v;
        }
    }
    if max == f32::NEG_INFINITY {
        x.fill(0.0);
        return;
    }
    let mut sum = 0.0f32;
    for v in x.iter_mut() {
        *v = super::exp_nonpositive(*v - max);
        sum += *v;
    }
    for v in x.iter_mut() {
        *v /= sum;
    }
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
}
