//! DTW-MJE, the motion metric of every row.

use stgt_core::graph::JOINTS;

use super::Frame;

/// DTW mean joint error, in shoulder widths (the data are normalised to unit shoulder width).
///
/// With prediction frames `pᵢ` (i = 1..n) and ground-truth frames `tⱼ` (j = 1..m):
///
/// - frame cost `c(i, j) = (1/|Vⱼ|) Σ_{k ∈ Vⱼ} ‖pᵢₖ − tⱼₖ‖₂`, the mean Euclidean distance over the joints
///   `Vⱼ = {k : truth_conf[j][k] > 0}` observed in truth frame j. Truth frames with no observed joint
///   (or without a confidence row) are dropped before alignment: they carry no evidence, and keeping
///   them at cost 0 would let a prediction park frames on them for free;
/// - alignment: classic DTW, `D(i, j) = c(i, j) + min(D(i−1, j−1), D(i−1, j), D(i, j−1))`, `D(0, 0) = 0`,
///   `D(i, 0) = D(0, j) = ∞`, i.e. steps (1,1), (1,0), (0,1), no window, no slope weights;
/// - result `D(n, m) / K`, where K is the number of cells on the optimal path
///   (`max(n, m) ≤ K ≤ n + m − 1`; on equal cost the diagonal step is preferred), so the score is the
///   mean joint error per aligned frame pair.
///
/// Returns NaN if either sequence is empty after dropping unobserved frames, or if any coordinate is
/// NaN; [`evaluate_split`](super::evaluate_split) turns that into an error naming the sample.
///
/// How this differs from Progressive Transformers (verified in its code, BenSaunders27/
/// ProgressiveTransformersSLP `helpers.py::calculate_dtw` with `dtw.py`, commit b2cc229): PT's frame cost
/// is `Σ |x − y|` over all 150 coordinates (an L1 sum, not a per-joint Euclidean mean, and no masking),
/// its DTW is the same three-step recursion, and it divides the accumulated cost by the number of
/// *reference* frames (`acc_cost_matrix.shape[0]`), not by the path length. For an error of the same
/// size δ in every coordinate PT reports `150·δ·K/m` against our `√3·δ`, about 87 times ours when the
/// path does not stretch, more when it does. PT also cuts both sequences at the maximum of the counter
/// channel and drops the hypothesis's first frame before aligning.
pub fn dtw_mje(pred: &[Frame], truth: &[Frame], truth_conf: &[[f32; JOINTS]]) -> f32 {
    let observed: Vec<(&Frame, &[f32; JOINTS])> = truth
        .iter()
        .zip(truth_conf)
        .filter(|(_, c)| c.iter().any(|&x| x > 0.0))
        .collect();
    let m = observed.len();
    if pred.is_empty() || m == 0 {
        return f32::NAN;
    }
    let cost = |p: &Frame, (t, c): (&Frame, &[f32; JOINTS])| -> f64 {
        let (mut sum, mut k) = (0.0f64, 0u32);
        for ((pj, tj), &cj) in p.iter().zip(t).zip(c) {
            if cj > 0.0 {
                let d2: f64 = pj
                    .iter()
                    .zip(tj)
                    .map(|(&a, &b)| (f64::from(a) - f64::from(b)).powi(2))
                    .sum();
                sum += d2.sqrt();
                k += 1;
            }
        }
        sum / f64::from(k)
    };
    // Two rolling rows of (accumulated cost, path length).
    let mut prev = vec![(f64::INFINITY, 0u64); m + 1];
    let mut cur = prev.clone();
    prev[0] = (0.0, 0);
    for p in pred {
        cur[0] = (f64::INFINITY, 0);
        for (j, &t) in observed.iter().enumerate() {
            let (diag, up, left) = (prev[j], prev[j + 1], cur[j]);
            let mut best = diag;
            for cand in [up, left] {
                if cand.0 < best.0 {
                    best = cand;
                }
            }
            let c = cost(p, t);
            cur[j + 1] = (best.0 + c, best.1 + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
        prev[0] = (f64::INFINITY, 0);
    }
    let (total, len) = prev[m];
    if len == 0 {
        return f32::NAN;
    }
    (total / len as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::tests::{TOL, all_conf, scalar};

    /// A frame whose joint k sits at (k·0.1 + t, sin k, t²·0.01), distinct per frame t.
    fn frame(t: f32) -> Frame {
        let mut f = [[0.0; 3]; JOINTS];
        for (k, j) in f.iter_mut().enumerate() {
            *j = [k as f32 * 0.1 + t, (k as f32).sin(), t * t * 0.01];
        }
        f
    }

    fn seq(n: usize) -> Vec<Frame> {
        (0..n).map(|t| frame(t as f32)).collect()
    }

    fn only_joint0(n: usize) -> Vec<[f32; JOINTS]> {
        let mut c = [0.0; JOINTS];
        c[0] = 1.0;
        vec![c; n]
    }

    #[test]
    fn identical_is_zero() {
        let s = seq(7);
        assert_eq!(dtw_mje(&s, &s, &all_conf(7)), 0.0);
    }

    #[test]
    fn time_stretched_copy_is_zero() {
        let s = seq(6);
        let stretched: Vec<Frame> = s.iter().flat_map(|&f| [f, f]).collect();
        assert_eq!(dtw_mje(&stretched, &s, &all_conf(6)), 0.0);
        assert_eq!(dtw_mje(&s, &stretched, &all_conf(12)), 0.0);
    }

    #[test]
    fn constant_offset_of_one_is_one() {
        let s = seq(5);
        let shifted: Vec<Frame> = s
            .iter()
            .map(|f| f.map(|[x, y, z]| [x, y + 1.0, z]))
            .collect();
        let e = dtw_mje(&shifted, &s, &all_conf(5));
        assert!((e - 1.0).abs() < TOL, "{e}");
        // A 3-4-5 offset is 0.5 shoulder widths, whatever the warping.
        let off: Vec<Frame> = s
            .iter()
            .map(|f| f.map(|[x, y, z]| [x + 0.3, y + 0.4, z]))
            .collect();
        let e = dtw_mje(&off, &s, &all_conf(5));
        assert!((e - 0.5).abs() < TOL, "{e}");
    }

    #[test]
    fn masked_joint_is_ignored() {
        let s = seq(4);
        let mut bad = s.clone();
        for f in &mut bad {
            f[9] = [100.0, -100.0, 5.0];
        }
        let mut conf = all_conf(4);
        for c in &mut conf {
            c[9] = 0.0;
        }
        assert_eq!(dtw_mje(&bad, &s, &conf), 0.0);
        // Unmasked, the same joint dominates.
        assert!(dtw_mje(&bad, &s, &all_conf(4)) > 1.0);
    }

    #[test]
    fn hand_computed_alignment() {
        // pred x = 0, 1, 2; truth x = 0, 2 (one joint observed). Costs |pᵢ − tⱼ|:
        //   [[0, 2], [1, 1], [2, 0]]. Best paths (0,0)(1,0)(2,1) or (0,0)(1,1)(2,1): total 1 over 3 cells.
        let pred = [scalar(0.0), scalar(1.0), scalar(2.0)];
        let truth = [scalar(0.0), scalar(2.0)];
        let e = dtw_mje(&pred, &truth, &only_joint0(2));
        assert!((e - 1.0 / 3.0).abs() < TOL, "{e}");
        // A single prediction frame against truth 0, 2: both cells on the path, (0 + 2)/2.
        let e = dtw_mje(&[scalar(0.0)], &truth, &only_joint0(2));
        assert!((e - 1.0).abs() < TOL, "{e}");
    }

    #[test]
    fn unobserved_truth_frames_are_dropped() {
        let truth = [scalar(0.0), scalar(50.0), scalar(2.0)];
        let mut conf = only_joint0(3);
        conf[1] = [0.0; JOINTS];
        let pred = [scalar(0.0), scalar(2.0)];
        assert_eq!(dtw_mje(&pred, &truth, &conf), 0.0);
    }

    #[test]
    fn undefined_cases_are_nan() {
        let s = seq(3);
        assert!(dtw_mje(&[], &s, &all_conf(3)).is_nan());
        assert!(dtw_mje(&s, &[], &[]).is_nan());
        assert!(dtw_mje(&s, &s, &[[0.0; JOINTS]; 3]).is_nan());
        let mut nan = s.clone();
        nan[1][0][0] = f32::NAN;
        assert!(dtw_mje(&nan, &s, &all_conf(3)).is_nan());
    }
}
