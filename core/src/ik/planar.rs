//! Depth for planar input: recordings whose z carries no information (the fixture clips' z spans
//! under 1 % of their x extent) put every arm in the image plane, which folds a raised forearm back
//! onto the shoulder and hides the hand inside the avatar's chest. [`lift_planar`] rebuilds z from the
//! avatar's own proportions before IK: the target is scaled to the avatar by shoulder width, each arm
//! segment shorter on screen than on the avatar gets the missing length as depth towards the viewer
//! (a foreshortened segment points at the camera: signing happens in front of the body), and the
//! wrist is kept at least [`PLANAR_HAND_FORWARD`] in front of the neck anchor (the elbow then placed
//! again so both arm segments keep the avatar's lengths). Hands stay flat (palm facing the camera),
//! their image-plane shape unchanged. Missing joints stay missing.

use super::joint;
use crate::graph::{
    HAND_POINTS, JOINTS, L_ELBOW, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE, R_ELBOW, R_HAND,
    R_SHOULDER, R_WRIST,
};
use crate::math::{Vec3, add, dot, norm, scale, sub, try_normalize};
use stgt_weights::avatar::AvatarView;

/// How far in front of the neck anchor (mid-shoulder, metres) a lifted wrist is kept at least. The
/// avatar's chest surface is 0.10–0.14 m in front of the neck anchor between shoulder and breast
/// height (measured on the MakeHuman body); 0.20 m leaves room for the hand itself.
pub const PLANAR_HAND_FORWARD: f32 = 0.20;

/// The elbow `upper` from the shoulder `s` and `fore` from the wrist `w`, nearest the guess `e`
/// (on the circle where the two spheres meet); the arm straight towards `w` when it cannot reach,
/// folded at the shoulder when `w` is nearer than the two lengths allow.
fn elbow_between(s: Vec3, w: Vec3, upper: f32, fore: f32, e: Vec3) -> Vec3 {
    let sw = sub(w, s);
    let d = norm(sw);
    let Some(n) = try_normalize(sw) else {
        return e;
    };
    if d >= upper + fore || d <= libm::fabsf(upper - fore) {
        let towards = if d >= upper + fore { n } else { scale(n, -1.0) };
        return add(s, scale(towards, upper));
    }
    // Centre and radius of the circle, and the guess's direction from it in the circle's plane.
    let a = (d * d + upper * upper - fore * fore) / (2.0 * d);
    let r = crate::math::sqrt(libm::fmaxf(upper * upper - a * a, 0.0));
    let c = add(s, scale(n, a));
    let off = sub(e, c);
    let radial = sub(off, scale(n, dot(off, n)));
    // A guess on the axis says nothing: let the elbow hang (−y is down in avatar axes).
    let dir = try_normalize(radial)
        .or_else(|| {
            let down = [0.0, -1.0, 0.0];
            try_normalize(sub(down, scale(n, dot(down, n))))
        })
        .unwrap_or([1.0, 0.0, 0.0]);
    add(c, scale(dir, r))
}

fn xy(v: Vec3) -> Vec3 {
    [v[0], v[1], 0.0]
}

/// `joints` (avatar axes, any unit, z ignored) → `out`, in the avatar's metres with depth rebuilt.
/// Without both shoulders and the neck's avatar anchors, or with coincident shoulders, `out` is a
/// copy of `joints` (nothing to scale by).
pub fn lift_planar(avatar: &AvatarView<'_>, joints: &[Vec3; JOINTS], out: &mut [Vec3; JOINTS]) {
    *out = *joints;
    let a = avatar.joints();
    let rest = |j: usize| a.get(j).filter(|x| x.bone.is_some()).map(|x| x.rest);
    let (Some(ra_l), Some(ra_r), Some(ra_n)) = (rest(L_SHOULDER), rest(R_SHOULDER), rest(NECK))
    else {
        return;
    };
    let (Some(l), Some(r)) = (
        joint(joints, L_SHOULDER as u8),
        joint(joints, R_SHOULDER as u8),
    ) else {
        return;
    };
    let s = norm(sub(ra_l, ra_r)) / norm(xy(sub(l, r)));
    if !(s.is_finite() && s > 0.0) {
        return;
    }
    let origin = joint(joints, NECK as u8).unwrap_or(scale(add(l, r), 0.5));
    // Image-plane position on the avatar's scale, at the depth `z`.
    let map = |j: usize, z: f32| -> Vec3 {
        match joint(joints, j as u8) {
            Some(p) => {
                let q = add(ra_n, scale(xy(sub(p, origin)), s));
                [q[0], q[1], z]
            }
            None => [f32::NAN; 3],
        }
    };
    for j in [NOSE, NECK, L_SHOULDER, R_SHOULDER] {
        if let (Some(o), Some(ar)) = (out.get_mut(j), rest(j)) {
            *o = map(j, ar[2]);
        }
    }
    let front = ra_n[2] + PLANAR_HAND_FORWARD;
    for (sh, el, wr, hand) in [
        (L_SHOULDER, L_ELBOW, L_WRIST, L_HAND),
        (R_SHOULDER, R_ELBOW, R_WRIST, R_HAND),
    ] {
        let (Some(ras), Some(rae), Some(raw)) = (rest(sh), rest(el), rest(wr)) else {
            continue;
        };
        let sp = map(sh, ras[2]);
        // Depth of a segment `len` long whose screen part runs `from → to`.
        let depth = |from: Vec3, to: Vec3, len: f32| {
            let d = norm(xy(sub(to, from)));
            crate::math::sqrt(libm::fmaxf(len * len - d * d, 0.0))
        };
        let mut ep = map(el, 0.0);
        ep[2] = sp[2] + depth(sp, ep, norm(sub(rae, ras)));
        let mut wp = map(wr, 0.0);
        let (upper, fore) = (norm(sub(rae, ras)), norm(sub(raw, rae)));
        let z = ep[2] + depth(ep, wp, fore);
        // An unobserved elbow leaves the wrist's depth to the clearance alone.
        wp[2] = if z.is_finite() {
            libm::fmaxf(z, front)
        } else {
            front
        };
        if z.is_finite() && z < front {
            // The clearance moved the wrist forward, which would stretch the target forearm past
            // the avatar's: the IK (directions only) would then stop short of the wrist, inside
            // the chest. Place the elbow again so that both segments keep the avatar's lengths.
            ep = elbow_between(sp, wp, upper, fore, ep);
        }
        let hw = map(hand, wp[2]);
        for k in 0..HAND_POINTS {
            if let Some(o) = out.get_mut(hand + k) {
                *o = map(hand + k, wp[2]);
            }
        }
        if let Some(o) = out.get_mut(hand) {
            *o = hw;
        }
        for (j, p) in [(sh, sp), (el, ep), (wr, wp)] {
            if let Some(o) = out.get_mut(j) {
                *o = p;
            }
        }
    }
}
