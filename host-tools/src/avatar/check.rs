//! Measurements of the imported avatar: what keeping four skin influences costs, and how well IK +
//! forward kinematics reproduce target bone directions.

use anyhow::{Context, Result, bail};
use std::fmt;
use std::path::Path;

use stgt_core::graph::JOINTS;
use stgt_core::ik::{self, IkState};
use stgt_core::math::{self, QUAT_IDENTITY, Quat, Vec3};
use stgt_weights::avatar::{AvatarView, Drive, MAX_BONES};

use super::convert::Imported;

/// The bar on the mean angle between target and avatar bone directions, degrees: the avatar must
/// point its bones where the pose does, well inside what a viewer reads as the same hand shape.
pub const BAR_MEAN_DEG: f64 = 3.0;
/// The bar on the 95th percentile of that angle, degrees.
pub const BAR_P95_DEG: f64 = 10.0;

/// One pose frame in avatar axes; a missing joint is NaN.
pub use stgt_core::graph::Frame;

/// The test pose for the top-4 measurement: every bone turned 0.44 rad (25°) about one fixed axis,
/// a strong, reproducible deformation of every joint at once.
pub const TEST_POSE_RODRIGUES: Vec3 = [0.25, 0.2, -0.3];

/// Vertex displacement between skinning with all source influences and with the file's top-4,
/// 8-bit weights, in the test pose.
#[derive(Debug, Clone, Copy)]
pub struct Top4Cost {
    /// Largest displacement, metres.
    pub max_m: f32,
    /// Mean over vertices that had more than four influences, metres.
    pub mean_affected_m: f32,
    /// Mean over all vertices, metres.
    pub mean_all_m: f32,
    /// Largest displacement from dropping influences alone (top 4 renormalised in f32, no 8-bit
    /// rounding), metres.
    pub truncation_max_m: f32,
    /// Largest displacement from the 8-bit rounding alone (top-4 f32 vs the file's u8), metres.
    pub rounding_max_m: f32,
}

fn pose_bones(view: &AvatarView<'_>, local: &[Quat]) -> Result<(Vec<Quat>, Vec<Vec3>)> {
    let n = view.bones().len();
    let mut g = vec![QUAT_IDENTITY; n];
    let mut h = vec![[0.0; 3]; n];
    ik::forward(view, local, &mut g, &mut h)
        .map_err(|e| anyhow::anyhow!("forward kinematics: {e}"))?;
    Ok((g, h))
}

fn skin_point(
    p: Vec3,
    inf: impl Iterator<Item = (usize, f32)>,
    g: &[Quat],
    h: &[Vec3],
    view: &AvatarView<'_>,
) -> Vec3 {
    let mut out = [0.0f32; 3];
    for (b, w) in inf {
        let rest_head = view.bones()[b].head;
        let x = math::add(h[b], math::rotate(g[b], math::sub(p, rest_head)));
        out = math::add(out, math::scale(x, w));
    }
    out
}

/// Skin the test pose both ways and compare.
pub fn top4_cost(imported: &Imported, view: &AvatarView<'_>) -> Result<Top4Cost> {
    let n = view.bones().len();
    let local = vec![math::from_rodrigues(TEST_POSE_RODRIGUES); n];
    let (g, h) = pose_bones(view, &local)?;
    let (mut max, mut sum_aff, mut n_aff, mut sum_all) = (0.0f32, 0.0f64, 0usize, 0.0f64);
    let (mut trunc, mut round) = (0.0f32, 0.0f32);
    for ((p, inf), (bi, wi)) in imported
        .positions
        .iter()
        .zip(&imported.influences)
        .zip(view.full().skin())
    {
        let total: f32 = inf.iter().map(|x| x.1).sum();
        let full = skin_point(
            *p,
            inf.iter().map(|&(b, w)| (usize::from(b), w / total)),
            &g,
            &h,
            view,
        );
        let four = skin_point(
            *p,
            bi.iter()
                .zip(wi.iter())
                .map(|(&b, &w)| (usize::from(b), f32::from(w) / 255.0)),
            &g,
            &h,
            view,
        );
        let top: f32 = inf.iter().take(4).map(|x| x.1).sum();
        let four_f = skin_point(
            *p,
            inf.iter().take(4).map(|&(b, w)| (usize::from(b), w / top)),
            &g,
            &h,
            view,
        );
        trunc = trunc.max(math::norm(math::sub(full, four_f)));
        round = round.max(math::norm(math::sub(four_f, four)));
        let d = math::norm(math::sub(full, four));
        max = max.max(d);
        sum_all += f64::from(d);
        if inf.len() > 4 {
            sum_aff += f64::from(d);
            n_aff += 1;
        }
    }
    Ok(Top4Cost {
        max_m: max,
        mean_affected_m: if n_aff > 0 {
            (sum_aff / n_aff as f64) as f32
        } else {
            0.0
        },
        mean_all_m: (sum_all / imported.positions.len().max(1) as f64) as f32,
        truncation_max_m: trunc,
        rounding_max_m: round,
    })
}

/// Angles between target and avatar bone directions after IK + FK.
#[derive(Debug, Clone, Default)]
pub struct Alignment {
    /// Frames solved.
    pub frames: usize,
    /// Angles (degrees) over bones with a single child, every observed frame.
    pub single_child: Vec<f64>,
    /// Angles (degrees) over every segment-driven bone (adds the finger tips).
    pub all: Vec<f64>,
    /// Per-bone mean (degrees) over the single-child set: `(name, mean, samples)`.
    pub per_bone: Vec<(String, f64, usize)>,
    /// Palm fit (not part of the bar: the hand has five children): angles (degrees) between each
    /// target wrist → knuckle direction and the avatar's after the Kabsch rotation. Non-zero where
    /// the signer's palm shape differs from the avatar's.
    pub palm: Vec<f64>,
    /// Largest change of a driven bone's global rotation between consecutive frames (degrees),
    /// `(name, degrees)`, largest first: a twist flip would show here.
    pub jumps: Vec<(String, f64)>,
}

fn summary(v: &[f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let mean = s.iter().sum::<f64>() / s.len() as f64;
    // Nearest-rank 95th percentile.
    let k = ((0.95 * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    (mean, s[k], s[s.len() - 1])
}

impl Alignment {
    /// Mean, 95th percentile and maximum over the single-child bones, degrees.
    pub fn stats(&self) -> (f64, f64, f64) {
        summary(&self.single_child)
    }

    /// Whether both bars ([`BAR_MEAN_DEG`], [`BAR_P95_DEG`]) are met.
    pub fn passes(&self) -> bool {
        let (mean, p95, _) = self.stats();
        !self.single_child.is_empty() && mean <= BAR_MEAN_DEG && p95 <= BAR_P95_DEG
    }
}

impl fmt::Display for Alignment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (m, p, x) = self.stats();
        let (am, ap, ax) = summary(&self.all);
        writeln!(f, "frames {}", self.frames)?;
        writeln!(
            f,
            "single-child bones: {} angles, mean {m:.4}°, p95 {p:.4}°, max {x:.4}° (bar: mean ≤ {BAR_MEAN_DEG}°, p95 ≤ {BAR_P95_DEG}°) {}",
            self.single_child.len(),
            if self.passes() { "PASS" } else { "FAIL" }
        )?;
        writeln!(
            f,
            "all driven segments: {} angles, mean {am:.4}°, p95 {ap:.4}°, max {ax:.4}°",
            self.all.len()
        )?;
        let mut worst = self.per_bone.clone();
        worst.sort_by(|a, b| b.1.total_cmp(&a.1));
        writeln!(f, "worst bones (mean °):")?;
        for (n, m, c) in worst.iter().take(5) {
            write!(f, " {n} {m:.4} (n={c})")?;
        }
        let (pm, pp, px) = summary(&self.palm);
        writeln!(f)?;
        writeln!(
            f,
            "palm knuckle directions (Kabsch fit, not in the bar): {} angles, mean {pm:.2}°, p95 {pp:.2}°, max {px:.2}°",
            self.palm.len()
        )?;
        write!(f, "largest frame-to-frame rotation change (°):")?;
        for (n, d) in self.jumps.iter().take(5) {
            write!(f, " {n} {d:.1}")?;
        }
        Ok(())
    }
}

/// Segment joints of a drive whose direction is a target bone direction.
fn segment(d: Drive) -> Option<(usize, usize)> {
    match d {
        Drive::Swing { from, to } | Drive::Hinge { from, to, .. } | Drive::Forearm { from, to } => {
            Some((usize::from(from), usize::from(to)))
        }
        Drive::Palm { .. } => None,
    }
}

/// Solve every frame in order (twist carried between frames), pose the avatar and measure.
pub fn ik_alignment(view: &AvatarView<'_>, frames: &[Frame]) -> Result<Alignment> {
    let bones = view.bones();
    let n = bones.len();
    let children: Vec<usize> = (0..n)
        .map(|b| {
            bones
                .iter()
                .filter(|x| x.parent.map(usize::from) == Some(b))
                .count()
        })
        .collect();
    let mut state = IkState::new();
    let mut local = vec![QUAT_IDENTITY; n];
    let mut out = Alignment {
        frames: frames.len(),
        ..Default::default()
    };
    let mut per: Vec<(f64, usize)> = vec![(0.0, 0); n];
    let mut jump = vec![0.0f64; n];
    let mut last: Option<Vec<Quat>> = None;
    for frame in frames {
        ik::solve(view, frame, &mut state, &mut local).map_err(|e| anyhow::anyhow!("IK: {e}"))?;
        let (g, h) = pose_bones(view, &local)?;
        let mut posed = [[0.0f32; 3]; JOINTS];
        ik::joint_positions(view, &g, &h, &mut posed)
            .map_err(|e| anyhow::anyhow!("joint positions: {e}"))?;
        if let Some(prev) = &last {
            for (b, (p, q)) in prev.iter().zip(&g).enumerate() {
                let d = f64::from(math::angle(math::qmul(math::qconj(*p), *q))).to_degrees();
                jump[b] = jump[b].max(d);
            }
        }
        for bone in bones {
            if let Some(Drive::Palm { from, knuckles }) = bone.drive {
                let w = usize::from(from);
                for k in knuckles.map(usize::from) {
                    let t = math::sub(frame[k], frame[w]);
                    if math::try_normalize(t).is_some() {
                        let a = math::angle_between(t, math::sub(posed[k], posed[w]));
                        out.palm.push(f64::from(a).to_degrees());
                    }
                }
            }
        }
        last = Some(g);
        for (b, bone) in bones.iter().enumerate() {
            let Some((a, c)) = bone.drive.and_then(segment) else {
                continue;
            };
            let t = math::sub(frame[c], frame[a]);
            // Unobserved targets are not measured: there is no direction to match.
            if math::try_normalize(t).is_none() {
                continue;
            }
            let deg = f64::from(math::angle_between(t, math::sub(posed[c], posed[a]))).to_degrees();
            out.all.push(deg);
            if children[b] == 1 {
                out.single_child.push(deg);
                per[b].0 += deg;
                per[b].1 += 1;
            }
        }
    }
    out.per_bone = per
        .iter()
        .enumerate()
        .filter(|(_, p)| p.1 > 0)
        .map(|(b, p)| (bones[b].name.to_string(), p.0 / p.1 as f64, p.1))
        .collect();
    out.jumps = bones
        .iter()
        .zip(&jump)
        .filter(|(b, _)| b.drive.is_some())
        .map(|(b, &d)| (b.name.to_string(), d))
        .collect();
    out.jumps.sort_by(|a, b| b.1.total_cmp(&a.1));
    Ok(out)
}

/// Random poses of the avatar's own skeleton: every driven bone turned up to 0.8 rad about a random
/// axis, posed by forward kinematics; the joints are the posed anchors.
pub fn synthetic_frames(view: &AvatarView<'_>, count: usize, seed: u64) -> Result<Vec<Frame>> {
    let n = view.bones().len();
    if n > MAX_BONES {
        bail!("avatar has {n} bones, more than {MAX_BONES}");
    }
    let mut rng = crate::rng::Rng::from_state(seed);
    let mut frames = Vec::with_capacity(count);
    for _ in 0..count {
        let local: Vec<Quat> = view
            .bones()
            .iter()
            .map(|b| {
                let r: Vec3 = [0, 1, 2].map(|_| rng.uniform() * 2.0 - 1.0);
                let a = rng.uniform() * 0.8;
                if b.drive.is_some() {
                    math::from_axis_angle(math::normalize_or(r, [1.0, 0.0, 0.0]), a)
                } else {
                    QUAT_IDENTITY
                }
            })
            .collect();
        let (g, h) = pose_bones(view, &local)?;
        let mut j = [[f32::NAN; 3]; JOINTS];
        ik::joint_positions(view, &g, &h, &mut j)
            .map_err(|e| anyhow::anyhow!("joint positions: {e}"))?;
        for (k, a) in view.joints().iter().enumerate() {
            if a.bone.is_none() {
                j[k] = [f32::NAN; 3];
            }
        }
        frames.push(j);
    }
    Ok(frames)
}

/// Every frame of a `.pose` clip (first person) in avatar axes, missing joints NaN.
pub fn read_clip(path: &Path) -> Result<Vec<Frame>> {
    let pose = crate::pose::read(path)?;
    let map = crate::pose::layout::Mapping::for_header(&pose.header)
        .with_context(|| format!("{}: mapping to 50 joints", path.display()))?;
    if pose.people == 0 {
        bail!("{}: no person in the recording", path.display());
    }
    Ok((0..pose.frames)
        .map(|f| {
            let (xyz, conf) = map.frame(&pose, f, 0);
            // Pixels, y down, MediaPipe z away from the camera: only directions matter to IK.
            core::array::from_fn(|j| {
                if conf[j] > 0.0 {
                    ik::from_image_axes(xyz[j])
                } else {
                    [f32::NAN; 3]
                }
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use stgt_core::graph::{L_SHOULDER, NECK, NOSE, R_HAND, R_SHOULDER};

    fn root() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    fn avatar() -> Vec<u8> {
        std::fs::read(root().join("assets/avatar.stga")).unwrap()
    }

    #[test]
    fn committed_avatar_has_the_documented_counts_and_anchors() {
        let bytes = avatar();
        let v = AvatarView::parse(&bytes).unwrap();
        // The body's 13,380 vertices and the two eyeballs' 72 each.
        let full = v.full();
        assert_eq!(full.vertex_count(), 13_524);
        assert_eq!(full.triangle_count(), 27_036);
        // Clothed in the default look (measured: shirt 16 %, trousers 10 %, skin 53 % of the vertices,
        // the face and the hands being the most finely meshed parts).
        let look = super::super::look::Look::default();
        let colors = full.colors().expect("the committed avatar is painted");
        let share = |c: [u8; 3]| colors.iter().filter(|&&x| x == c).count() as f32 / 13_524.0;
        let (shirt, trousers, skin) = (share(look.shirt), share(look.trousers), share(look.skin));
        assert!(
            shirt > 0.12 && trousers > 0.05 && skin > 0.1,
            "{shirt} {trousers} {skin}"
        );
        assert!(share(look.hair) > 0.01 && share(look.iris) > 0.0);
        assert_eq!(v.lod_count(), 3);
        assert_eq!(v.bones().len(), 53);
        assert!(
            full.skin()
                .all(|(_, w)| w.iter().map(|&x| u32::from(x)).sum::<u32>() == 255)
        );
        // Each lower level has its own vertex set, within issue 22's targets (LOD 1 ≤ 7,000,
        // LOD 2 ≤ 3,500 vertices), and every one of its vertices is a full-mesh vertex carried
        // over whole: position, normal, skin and colour.
        let counts: Vec<usize> = (0..3).map(|l| v.level(l).unwrap().vertex_count()).collect();
        assert!(counts[1] <= 7_000 && counts[2] <= 3_500, "{counts:?}");
        let record = |l: &stgt_weights::avatar::LevelView<'_>, k: usize| {
            let r = l.repr();
            let at = |b: &[u8], per: usize| b[k * per..(k + 1) * per].to_vec();
            [
                at(r.positions, 6),
                at(r.normals.unwrap(), 3),
                at(r.skin_bones, 4),
                at(r.skin_weights, 4),
                at(r.colors.unwrap(), 3),
            ]
            .concat()
        };
        let whole: std::collections::HashSet<Vec<u8>> =
            (0..full.vertex_count()).map(|k| record(&full, k)).collect();
        for l in 1..3 {
            let level = v.level(l).unwrap();
            assert!(
                (0..level.vertex_count()).all(|k| whole.contains(&record(&level, k))),
                "level {l} has a vertex the full mesh lacks"
            );
            // Every vertex of the level is used by one of its triangles.
            let mut used = vec![false; level.vertex_count()];
            level
                .triangles()
                .flatten()
                .for_each(|i| used[usize::from(i)] = true);
            assert!(
                used.iter().all(|&u| u),
                "level {l} carries an unused vertex"
            );
        }
        // Signer's left is the avatar's +x; the nose is in front of and above the neck.
        let j = v.joints();
        assert!(j[L_SHOULDER].rest[0] > 0.1 && j[R_SHOULDER].rest[0] < -0.1);
        assert!(j[NOSE].rest[1] > j[NECK].rest[1] + 0.1 && j[NOSE].rest[2] > j[NECK].rest[2]);
        // The right hand's wrist anchor is the hand bone's head.
        let b = j[R_HAND].bone.unwrap() as usize;
        assert_eq!(v.bones()[b].name, "hand_r");
        assert_eq!(j[R_HAND].rest, v.bones()[b].head);
    }

    #[test]
    fn committed_avatar_rejects_sampled_truncations_and_bit_flips() {
        let bytes = avatar();
        for k in 0..200usize {
            let len = k * 2_561 % bytes.len();
            assert!(AvatarView::parse(&bytes[..len]).is_err(), "len {len}");
        }
        for k in 0..500usize {
            let bit = k * 2_048_507 % (bytes.len() * 8);
            let mut b = bytes.clone();
            b[bit / 8] ^= 1 << (bit % 8);
            assert!(AvatarView::parse(&b).is_err(), "bit {bit}");
        }
    }

    #[test]
    fn synthetic_poses_of_the_avatar_align_exactly() {
        let bytes = avatar();
        let v = AvatarView::parse(&bytes).unwrap();
        let frames = synthetic_frames(&v, 20, 7).unwrap();
        let a = ik_alignment(&v, &frames).unwrap();
        let (mean, p95, max) = a.stats();
        assert_eq!(a.single_child.len(), 20 * 26);
        assert!(max < 0.01 && mean < 0.01 && p95 < 0.01, "{a}");
        // The synthetic palms are the avatar's own, so the Kabsch fit is exact too.
        assert!(summary(&a.palm).2 < 0.05, "{a}");
    }

    #[test]
    fn real_fixture_clip_meets_the_bar() {
        let bytes = avatar();
        let v = AvatarView::parse(&bytes).unwrap();
        // Czech B: both hands tracked in every frame.
        let clip =
            root().join("tests/fixtures/lexicon/cse/fs-stsdafad7fc279aada048e3402108d3c33f.pose");
        let frames = read_clip(&clip).unwrap();
        assert_eq!(frames.len(), 24);
        let a = ik_alignment(&v, &frames).unwrap();
        assert!(a.passes(), "{a}");
        assert_eq!(a.single_child.len(), 24 * 26);
    }
}
