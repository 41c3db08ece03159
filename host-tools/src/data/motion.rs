//! Motion in the 50-joint layout and the steps that turn a recorded clip into training frames:
//! gap filling, normalisation, resampling, limb-scale jitter and blended joining.
//!
//! Confidence is binary here: 1 where a joint was observed or interpolated between observations,
//! 0 where it was never observed in the clip (the packager zeroed the left hand and left body wrist
//! of every gsg/ase/sgg clip). Such joints are parked on their parent joint's position so that
//! every value is finite and plausible, but they keep confidence 0: losses and metrics must mask
//! them; they are never positions to learn.

use crate::pose::{Pose, layout::Mapping};
use anyhow::{Result, ensure};
use stgt_core::graph::{
    HAND_POINTS, JOINTS, L_ELBOW, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE, R_ELBOW, R_HAND,
    R_SHOULDER, R_WRIST,
};

/// Joint positions of one frame.
pub use stgt_core::graph::Frame;

/// A joint sequence with per-frame, per-joint confidence (1 known, 0 unknown).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Motion {
    /// Positions.
    pub frames: Vec<Frame>,
    /// Confidence, same length as `frames`.
    pub conf: Vec<[f32; JOINTS]>,
}

/// `normalised = (raw − origin) / shoulder_width`, so `raw = normalised · shoulder_width + origin`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Transform {
    /// Mean neck position of the clip, in source units (pixels).
    pub origin: [f32; 3],
    /// Mean shoulder width of the clip, in source units.
    pub shoulder_width: f32,
}

/// The parent of each joint in the connectivity tree (the neck is the root).
pub fn parent(j: usize) -> Option<usize> {
    let hand = |base: usize, wrist: usize| {
        let k = j - base;
        Some(if k == 0 {
            wrist
        } else if k % 4 == 1 {
            base
        } else {
            j - 1
        })
    };
    match j {
        NECK => None,
        NOSE | R_SHOULDER | L_SHOULDER => Some(NECK),
        R_ELBOW => Some(R_SHOULDER),
        R_WRIST => Some(R_ELBOW),
        L_ELBOW => Some(L_SHOULDER),
        L_WRIST => Some(L_ELBOW),
        _ if (L_HAND..L_HAND + HAND_POINTS).contains(&j) => hand(L_HAND, L_WRIST),
        _ => hand(R_HAND, R_WRIST),
    }
}

/// Joints in an order where every parent comes before its children.
fn tree_order() -> impl Iterator<Item = usize> {
    [NECK, NOSE]
        .into_iter()
        .chain((0..JOINTS).filter(|&j| j != NECK && j != NOSE))
}

impl Motion {
    /// Frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// No frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The first person of a recording, mapped to 50 joints. Any confidence > 0 with finite
    /// coordinates counts as observed (1); everything else is unknown (0).
    pub fn from_pose(pose: &Pose, mapping: &Mapping) -> Motion {
        let mut m = Motion::default();
        for f in 0..pose.frames {
            let (xyz, c) = mapping.frame(pose, f, 0);
            let mut conf = [0.0; JOINTS];
            for j in 0..JOINTS {
                conf[j] = if c[j] > 0.0 && xyz[j].iter().all(|v| v.is_finite()) {
                    1.0
                } else {
                    0.0
                };
            }
            m.frames.push(xyz);
            m.conf.push(conf);
        }
        m
    }

    /// Fill gaps per joint (paper §IV-A): linear interpolation between the nearest observed frames,
    /// the nearest observation held before the first and after the last one; both become
    /// confidence 1. A joint never observed is parked on its parent and stays at confidence 0.
    pub fn fill_missing(&mut self) {
        let n = self.len();
        for j in tree_order() {
            let seen: Vec<usize> = (0..n).filter(|&f| self.conf[f][j] > 0.0).collect();
            let (Some(&first), Some(&last)) = (seen.first(), seen.last()) else {
                for f in 0..n {
                    self.frames[f][j] = parent(j).map_or([0.0; 3], |p| self.frames[f][p]);
                }
                continue;
            };
            for f in 0..first {
                self.frames[f][j] = self.frames[first][j];
            }
            for f in last + 1..n {
                self.frames[f][j] = self.frames[last][j];
            }
            for w in seen.windows(2) {
                let (a, b) = (w[0], w[1]);
                for f in a + 1..b {
                    let t = (f - a) as f32 / (b - a) as f32;
                    self.frames[f][j] = lerp(self.frames[a][j], self.frames[b][j], t);
                }
            }
            for f in 0..n {
                self.conf[f][j] = 1.0;
            }
        }
    }

    /// Move the clip's mean neck to the origin and scale to unit mean shoulder width. Call after
    /// [`Motion::fill_missing`]; fails when the shoulders were never observed.
    pub fn normalise(&mut self) -> Result<Transform> {
        ensure!(!self.is_empty(), "empty clip");
        ensure!(
            self.conf
                .iter()
                .all(|c| c[L_SHOULDER] > 0.0 && c[R_SHOULDER] > 0.0),
            "the shoulders are never observed, so the clip cannot be normalised"
        );
        let n = self.len() as f64;
        let mut origin = [0.0f64; 3];
        let mut width = 0.0f64;
        for fr in &self.frames {
            for (o, v) in origin.iter_mut().zip(fr[NECK]) {
                *o += f64::from(v) / n;
            }
            width += f64::from(dist(fr[L_SHOULDER], fr[R_SHOULDER])) / n;
        }
        ensure!(
            width.is_finite() && width > 1e-6,
            "mean shoulder width {width} is degenerate"
        );
        let t = Transform {
            origin: origin.map(|v| v as f32),
            shoulder_width: width as f32,
        };
        for fr in &mut self.frames {
            for p in fr.iter_mut() {
                for (v, o) in p.iter_mut().zip(t.origin) {
                    *v = (*v - o) / t.shoulder_width;
                }
            }
        }
        Ok(t)
    }

    /// Treat implausible points as tracking failures: confidence 0, so that
    /// [`Motion::fill_missing`] interpolates them from the frames around. Implausible (after
    /// [`Motion::normalise`], in shoulder widths): farther than `reach` from the neck, or a hand
    /// point farther than `hand` from its wrist. Returns how many points were dropped. (Two letters
    /// of the Greek lexicon, Ο and Φ, have the right hand 4 to 5 widths from the wrist in most
    /// frames; in every other clip of the lexicon a hand point stays within 1.3 of it.)
    pub fn drop_outliers(&mut self, reach: f32, hand: f32) -> usize {
        let mut dropped = 0;
        for (fr, c) in self.frames.iter().zip(self.conf.iter_mut()) {
            for j in 0..JOINTS {
                let wrist = match j {
                    _ if (L_HAND..L_HAND + HAND_POINTS).contains(&j) => Some(L_WRIST),
                    _ if (R_HAND..R_HAND + HAND_POINTS).contains(&j) => Some(R_WRIST),
                    _ => None,
                };
                let off_hand = wrist.is_some_and(|w| c[w] > 0.0 && dist(fr[j], fr[w]) > hand);
                if c[j] > 0.0 && (dist(fr[j], fr[NECK]) > reach || off_hand) {
                    c[j] = 0.0;
                    dropped += 1;
                }
            }
        }
        dropped
    }

    /// Resample from `src_fps` to `dst_fps`, played `speed` times faster, by linear interpolation in
    /// time. Output frame k shows source time `k · speed / dst_fps`; the last source frame bounds it.
    pub fn resample(&self, src_fps: f32, dst_fps: f32, speed: f32) -> Motion {
        if self.len() < 2 {
            return self.clone();
        }
        let step = f64::from(src_fps) * f64::from(speed) / f64::from(dst_fps);
        let span = (self.len() - 1) as f64;
        let n_out = (span / step + 1e-9).floor() as usize + 1;
        let mut out = Motion::default();
        for k in 0..n_out {
            let t = (k as f64 * step).min(span);
            let i = (t.floor() as usize).min(self.len() - 2);
            let a = (t - i as f64) as f32;
            let mut fr = [[0.0; 3]; JOINTS];
            let mut c = [0.0; JOINTS];
            for j in 0..JOINTS {
                fr[j] = lerp(self.frames[i][j], self.frames[i + 1][j], a);
                c[j] = if a == 0.0 {
                    self.conf[i][j]
                } else if a == 1.0 {
                    self.conf[i + 1][j]
                } else {
                    self.conf[i][j].min(self.conf[i + 1][j])
                };
            }
            out.frames.push(fr);
            out.conf.push(c);
        }
        out
    }

    /// Signer-proportion jitter: arms and hands scaled by `s` about their shoulder, the nose about
    /// the neck. Shoulder width stays 1, so the normalisation still holds while limb lengths vary
    /// as between signers.
    pub fn scale_limbs(&mut self, s: f32) {
        for fr in &mut self.frames {
            let (neck, ls, rs) = (fr[NECK], fr[L_SHOULDER], fr[R_SHOULDER]);
            fr[NOSE] = lerp(neck, fr[NOSE], s);
            for j in [R_ELBOW, R_WRIST]
                .into_iter()
                .chain(R_HAND..R_HAND + HAND_POINTS)
            {
                fr[j] = lerp(rs, fr[j], s);
            }
            for j in [L_ELBOW, L_WRIST]
                .into_iter()
                .chain(L_HAND..L_HAND + HAND_POINTS)
            {
                fr[j] = lerp(ls, fr[j], s);
            }
        }
    }
}

/// Join clips with a cosine cross-fade over `blend` frames at each seam (fewer where a clip is
/// shorter): the last frames of one clip fade into the first frames of the next with weight
/// `w = (1 − cos(π (k + 1) / (b + 1))) / 2`, which starts and ends with zero slope, so the seam has
/// no velocity jump beyond the clips' own. Confidence in a blend is the smaller of the two.
/// Returns the motion and, per clip, the frame range it contributes to (ranges overlap in blends).
pub fn join(clips: &[Motion], blend: usize) -> (Motion, Vec<(usize, usize)>) {
    let mut out = Motion::default();
    let mut ranges = Vec::with_capacity(clips.len());
    for (ci, clip) in clips.iter().enumerate() {
        let b = if ci == 0 {
            0
        } else {
            blend
                .min(clip.len().saturating_sub(1))
                .min(out.len().saturating_sub(1))
        };
        let start = out.len() - b;
        for k in 0..b {
            let w = 0.5 - 0.5 * (std::f32::consts::PI * (k + 1) as f32 / (b + 1) as f32).cos();
            let o = start + k;
            for j in 0..JOINTS {
                out.frames[o][j] = lerp(out.frames[o][j], clip.frames[k][j], w);
                out.conf[o][j] = out.conf[o][j].min(clip.conf[k][j]);
            }
        }
        out.frames.extend_from_slice(&clip.frames[b..]);
        out.conf.extend_from_slice(&clip.conf[b..]);
        ranges.push((start, out.len()));
    }
    (out, ranges)
}

fn lerp(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn constant(n: usize, v: f32) -> Motion {
        Motion {
            frames: vec![[[v; 3]; JOINTS]; n],
            conf: vec![[1.0; JOINTS]; n],
        }
    }

    #[test]
    fn parents_precede_children_and_form_one_tree() {
        let order: Vec<usize> = tree_order().collect();
        assert_eq!(order.len(), JOINTS);
        for (i, &j) in order.iter().enumerate() {
            if let Some(p) = parent(j) {
                assert!(order[..i].contains(&p), "joint {j} before its parent {p}");
            }
        }
        assert_eq!(parent(L_HAND), Some(L_WRIST));
        assert_eq!(parent(L_HAND + 5), Some(L_HAND)); // index MCP hangs off the hand's wrist
        assert_eq!(parent(R_HAND + 8), Some(R_HAND + 7)); // index tip after index DIP
    }

    #[test]
    fn far_points_are_dropped_and_filled_from_their_neighbours() {
        let mut m = constant(5, 0.1);
        m.frames[2][R_WRIST] = [30.0, 0.0, 0.0];
        m.frames[3][R_HAND + 5] = [2.1, 0.1, 0.1];
        assert_eq!(m.drop_outliers(4.0, 1.5), 2);
        assert_eq!((m.conf[2][R_WRIST], m.conf[3][R_HAND + 5]), (0.0, 0.0));
        m.fill_missing();
        assert_eq!(m.frames[2][R_WRIST], m.frames[1][R_WRIST]);
        assert_eq!(m.frames[3][R_HAND + 5], m.frames[2][R_HAND + 5]);
        assert_eq!(m.conf[2][R_WRIST], 1.0);
        assert_eq!(m.drop_outliers(4.0, 1.5), 0);
    }

    #[test]
    fn gaps_are_interpolated_and_never_seen_joints_parked_at_confidence_zero() {
        let mut m = constant(5, 0.0);
        for f in 0..5 {
            m.frames[f][R_WRIST] = [f as f32 * 10.0, 0.0, 0.0];
            m.frames[f][R_ELBOW] = [7.0, 8.0, 9.0];
            m.conf[f][L_WRIST] = 0.0;
        }
        // Observed at frames 1 and 4 only: frame 0 holds 10, frames 2 and 3 interpolate 20, 30.
        for f in [0, 2, 3] {
            m.conf[f][R_WRIST] = 0.0;
            m.frames[f][R_WRIST] = [f32::NAN; 3];
        }
        m.fill_missing();
        let xs: Vec<f32> = m.frames.iter().map(|f| f[R_WRIST][0]).collect();
        assert_eq!(xs, [10.0, 10.0, 20.0, 30.0, 40.0]);
        assert!(m.conf.iter().all(|c| c[R_WRIST] == 1.0));
        // L_WRIST never seen: parked on L_ELBOW (all zeros here), confidence stays 0.
        assert!(m.conf.iter().all(|c| c[L_WRIST] == 0.0));
        assert!(m.frames.iter().all(|f| f[L_WRIST] == f[L_ELBOW]));
    }

    #[test]
    fn normalise_puts_the_mean_neck_at_the_origin_with_unit_shoulders() {
        let mut m = constant(2, 0.0);
        m.frames[0][NECK] = [100.0, 50.0, 0.0];
        m.frames[1][NECK] = [102.0, 50.0, 0.0];
        for (f, x) in [(0, 100.0), (1, 102.0)] {
            m.frames[f][L_SHOULDER] = [x + 40.0, 50.0, 0.0];
            m.frames[f][R_SHOULDER] = [x - 40.0, 50.0, 0.0];
        }
        let t = m.normalise().unwrap();
        assert_eq!(
            t,
            Transform {
                origin: [101.0, 50.0, 0.0],
                shoulder_width: 80.0
            }
        );
        assert_eq!(m.frames[0][NECK], [-1.0 / 80.0, 0.0, 0.0]);
        assert_eq!(m.frames[1][L_SHOULDER], [41.0 / 80.0, 0.0, 0.0]);
    }

    #[test]
    fn resample_30_to_25_fps() {
        let mut m = constant(7, 0.0);
        for f in 0..7 {
            m.frames[f][NOSE] = [f as f32, 0.0, 0.0];
        }
        // 6 source intervals of 1/30 s = 0.2 s = 5 intervals at 25 fps: source times 0, 1.2, …, 6.
        let r = m.resample(30.0, 25.0, 1.0);
        let xs: Vec<f32> = r.frames.iter().map(|f| f[NOSE][0]).collect();
        assert_eq!(xs.len(), 6);
        for (x, want) in xs.iter().zip([0.0, 1.2, 2.4, 3.6, 4.8, 6.0]) {
            assert!((x - want).abs() < 1e-5, "{xs:?}");
        }
        // Twice as fast: half the frames.
        assert_eq!(m.resample(25.0, 25.0, 2.0).len(), 4);
    }

    #[test]
    fn join_cross_fades_with_zero_slope_weights() {
        let (m, ranges) = join(&[constant(4, 0.0), constant(4, 1.0)], 3);
        // 4 + 4 − 3 overlapping frames.
        assert_eq!(m.len(), 5);
        assert_eq!(ranges, [(0, 4), (1, 5)]);
        let xs: Vec<f32> = m.frames.iter().map(|f| f[0][0]).collect();
        // Weights (1 − cos(π k/4))/2 for k = 1, 2, 3: 0.1464…, 0.5, 0.8535….
        let want = [0.0, 0.146_446_6, 0.5, 0.853_553_4, 1.0];
        for (x, w) in xs.iter().zip(want) {
            assert!((x - w).abs() < 1e-6, "{xs:?}");
        }
    }

    #[test]
    fn scale_limbs_keeps_shoulders() {
        let mut m = constant(1, 0.0);
        m.frames[0][L_SHOULDER] = [0.5, 0.0, 0.0];
        m.frames[0][L_ELBOW] = [0.5, 1.0, 0.0];
        m.frames[0][R_SHOULDER] = [-0.5, 0.0, 0.0];
        m.scale_limbs(1.1);
        assert_eq!(m.frames[0][L_ELBOW], [0.5, 1.1, 0.0]);
        assert_eq!(m.frames[0][L_SHOULDER], [0.5, 0.0, 0.0]);
        // R_WRIST at the origin scales about R_SHOULDER (−0.5, 0, 0).
        assert!((m.frames[0][R_WRIST][0] - 0.05).abs() < 1e-6);
    }
}
