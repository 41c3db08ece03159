//! Inverse kinematics (50 pose joints → local bone rotations) and forward kinematics (rotations →
//! posed bones and joints) for the avatar of `stgt_weights::avatar` (docs/DESIGN.md §8,
//! paper §III-D).
//!
//! Conventions. Every rotation is expressed in the avatar's rest axes (SMPL style): the local rotation
//! `q_b` of bone `b` turns it about its head relative to its parent, the global rotation is
//! `G_b = G_parent · q_b`, and a rest point `p` carried by `b` lands at `head′_b + G_b (p − head_b)`.
//! So `G_b` and `head′_b` are exactly what linear blend skinning needs. Joints come in avatar axes
//! (metres or any unit: only directions matter; y up, +z towards the viewer, +x the signer's left):
//! [`from_image_axes`] converts the usual image convention.
//!
//! How each bone is solved is stored in the avatar file ([`Drive`]):
//! - `Swing`: the shortest arc that puts the bone's `to` anchor on the target ray `from → to` (exact
//!   also when the bone pivots away from the `from` anchor, as a clavicle does about the sternum).
//! - `Hinge` (upper arm): swing, then the twist about the bone that puts the avatar's bend plane on the
//!   target's shoulder–elbow–wrist plane.
//! - `Forearm`: swing, then the twist of the palm frame about the forearm axis (pronation).
//! - `Palm` (hand): the global rotation best aligning wrist → knuckle directions (Kabsch, solved with
//!   Horn's quaternion method by power iteration, no SVD), stored as `G_parentᵀ · G_hand`
//!   (FrankMocap's copy-and-paste). Fingers are `Swing`: no twist.
//!
//! Planar input (no usable depth) should go through [`lift_planar`] first.
//!
//! Missing evidence. A joint that is not finite is missing. A bone whose target is missing or
//! degenerate (coincident joints, straight elbow, collinear palm) keeps what [`IkState`] carried from
//! the previous frame: the whole local rotation, or only the unobservable twist. Output is always
//! finite unit quaternions. No heap, no panic; the only buffers are the caller's ([`solve`] keeps
//! about 3 KiB of partial forward kinematics on its stack; [`IkState`] is 1,280 bytes).

use crate::Error;
use crate::graph::JOINTS;
use crate::math::{
    QUAT_IDENTITY, Quat, Vec3, add, cross, dot, from_axis_angle, is_finite3, norm, qconj, qmul,
    qnormalize, rotate, scale, shortest_arc, sub, to_rodrigues, try_normalize, twist_angle,
    wrap_angle,
};
use stgt_weights::avatar::{AvatarView, Drive, MAX_BONES};

mod palm;
mod planar;

pub use palm::horn_rotation;
pub use planar::{PLANAR_HAND_FORWARD, lift_planar};

/// A bend whose sine is below this carries the previous twist; above [`TWIST_FULL`] the evidence is
/// used alone; between, the two are blended so the twist never jumps as an elbow straightens.
/// sin 6° ≈ 0.10: below that, pose noise of a few millimetres swings the plane by tens of degrees.
pub const TWIST_NONE: f32 = 0.10;
/// See [`TWIST_NONE`]; sin 15° ≈ 0.26.
pub const TWIST_FULL: f32 = 0.26;
/// Palm evidence: the sine of the angle between the wrist → index and wrist → pinky knuckle
/// directions, as a fraction of the avatar's own. Below [`PALM_NONE`] (a palm seen edge-on, its
/// knuckles nearly in line) the rotation about the hand's long axis is noise and the previous
/// frame's is kept; above [`PALM_FULL`] the Kabsch fit is used alone; between, the two are blended.
/// Measured on the fixture clips: a palm facing the camera gives 0.6–1.3 of the avatar's span, edge-on
/// frames 0.15–0.3.
pub const PALM_NONE: f32 = 0.3;
/// See [`PALM_NONE`].
pub const PALM_FULL: f32 = 0.6;

/// What IK carries from one frame to the next: the last local rotation and the last twist of each
/// bone. Caller-owned, a firmware can keep it in a `static`.
#[derive(Debug, Clone)]
pub struct IkState {
    local: [Quat; MAX_BONES],
    twist: [f32; MAX_BONES],
}

impl Default for IkState {
    fn default() -> Self {
        Self::new()
    }
}

impl IkState {
    /// Rest pose, no twist.
    pub const fn new() -> Self {
        IkState {
            local: [QUAT_IDENTITY; MAX_BONES],
            twist: [0.0; MAX_BONES],
        }
    }

    /// The local rotations of the last solved frame (identity for bones never solved).
    pub fn local(&self) -> &[Quat; MAX_BONES] {
        &self.local
    }
}

/// Image axes (x right, y down, z away from the camera, a signer facing the camera) → avatar axes.
pub fn from_image_axes(j: Vec3) -> Vec3 {
    // Image right is the signer's left (+x); flipping y and z keeps the frame right-handed.
    [j[0], -j[1], -j[2]]
}

/// Check the caller's buffers hold `n` bones.
fn need(n: usize, have: usize) -> Result<(), Error> {
    if have < n {
        return Err(Error::CapacityExceeded {
            needed: n,
            max: have,
        });
    }
    Ok(())
}

fn joint(joints: &[Vec3; JOINTS], j: u8) -> Option<Vec3> {
    joints
        .get(usize::from(j))
        .copied()
        .filter(|v| is_finite3(*v))
}

/// The direction from a bone's posed head `pivot` that puts a point `len` away on the ray
/// `from + s·t` (`t` unit): the bone then points at the target segment even when it pivots
/// elsewhere than the segment's start. Falls back to `t` when the ray misses the sphere ahead.
fn aim(pivot: Vec3, from: Vec3, t: Vec3, len: f32) -> Vec3 {
    let m = sub(from, pivot);
    let b = dot(t, m);
    let disc = b * b - (dot(m, m) - len * len);
    if disc >= 0.0 {
        let s = -b + crate::math::sqrt(disc);
        if s > 0.0 {
            return sub(add(from, scale(t, s)), pivot);
        }
    }
    t
}

/// Linear ramp from 0 at [`TWIST_NONE`] to 1 at [`TWIST_FULL`].
fn evidence(sine: f32) -> f32 {
    let w = (sine - TWIST_NONE) / (TWIST_FULL - TWIST_NONE);
    if w.is_finite() {
        w.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Signed angle about the unit `axis` from `u` to `v`, and the smaller of the two sines of their
/// angles to the axis (how well the angle is observed).
fn angle_about(axis: Vec3, u: Vec3, v: Vec3) -> (f32, f32) {
    let pu = sub(u, scale(axis, dot(u, axis)));
    let pv = sub(v, scale(axis, dot(v, axis)));
    let (nu, nv) = (norm(u), norm(v));
    let sine = if nu > 0.0 && nv > 0.0 {
        libm::fminf(norm(pu) / nu, norm(pv) / nv)
    } else {
        0.0
    };
    let psi = libm::atan2f(dot(axis, cross(pu, pv)), dot(pu, pv));
    if psi.is_finite() && sine.is_finite() {
        (psi, sine)
    } else {
        (0.0, 0.0)
    }
}

/// Partial forward kinematics while solving: bones `0..b` are final.
struct Posed<'v, 'a> {
    avatar: &'v AvatarView<'a>,
    global: [Quat; MAX_BONES],
    head: [Vec3; MAX_BONES],
}

impl Posed<'_, '_> {
    /// Parent global rotation, parent posed head and parent rest head of bone `b`.
    fn parent(&self, b: usize) -> (Quat, Vec3, Vec3) {
        let bones = self.avatar.bones();
        match bones.get(b).and_then(|x| x.parent).map(usize::from) {
            Some(p) => (
                self.global.get(p).copied().unwrap_or(QUAT_IDENTITY),
                self.head.get(p).copied().unwrap_or([0.0; 3]),
                bones.get(p).map_or([0.0; 3], |x| x.head),
            ),
            None => (QUAT_IDENTITY, [0.0; 3], [0.0; 3]),
        }
    }

    /// Posed position of joint `j`'s anchor while bone `b` is being solved: anchors on bones already
    /// solved move with them; anchors on `b` or later bones move with `b`'s parent (exact for an
    /// anchor at `b`'s head, the only kind a drive's `from` uses).
    fn anchor(&self, j: u8, b: usize) -> Vec3 {
        let Some(a) = self.avatar.joints().get(usize::from(j)) else {
            return [0.0; 3];
        };
        let bones = self.avatar.bones();
        match a.bone.map(usize::from) {
            Some(k) if k < b => {
                let g = self.global.get(k).copied().unwrap_or(QUAT_IDENTITY);
                let h = self.head.get(k).copied().unwrap_or([0.0; 3]);
                let rh = bones.get(k).map_or([0.0; 3], |x| x.head);
                add(h, rotate(g, sub(a.rest, rh)))
            }
            _ => {
                let (g, h, rh) = self.parent(b);
                add(h, rotate(g, sub(a.rest, rh)))
            }
        }
    }

    fn rest(&self, j: u8) -> Vec3 {
        self.avatar
            .joints()
            .get(usize::from(j))
            .map_or([0.0; 3], |a| a.rest)
    }
}

/// The palm's target global rotation: rest wrist → knuckle directions onto the target's (Kabsch),
/// blended towards `guess` turned onto the observed wrist → middle knuckle direction as the palm
/// turns edge-on (see [`PALM_NONE`]). `None` when a palm joint is missing or coincident.
fn palm_global(
    posed: &Posed<'_, '_>,
    joints: &[Vec3; JOINTS],
    from: u8,
    knuckles: [u8; 4],
    guess: Quat,
) -> Option<Quat> {
    let wrist = joint(joints, from)?;
    let rest_wrist = posed.rest(from);
    let mut rest = [[0.0f32; 3]; 4];
    let mut target = [[0.0f32; 3]; 4];
    for ((r, t), &k) in rest.iter_mut().zip(target.iter_mut()).zip(knuckles.iter()) {
        // Unit vectors: every knuckle counts the same whatever the hand's size.
        *t = try_normalize(sub(joint(joints, k)?, wrist))?;
        *r = try_normalize(sub(posed.rest(k), rest_wrist))?;
    }
    let [t0, t1, _, t3] = target;
    let [r0, r1, _, r3] = rest;
    let span = norm(cross(t0, t3)) / norm(cross(r0, r3));
    let w = (span - PALM_NONE) / (PALM_FULL - PALM_NONE);
    let w = if w.is_finite() {
        w.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let guess = qnormalize(guess);
    // Only the hand's long axis is observed: keep the previous roll about it.
    let carried = qnormalize(qmul(shortest_arc(rotate(guess, r1), t1), guess));
    if w <= 0.0 {
        return Some(carried);
    }
    let fit = horn_rotation(&rest, &target, carried);
    Some(nlerp(carried, fit, w))
}

/// Normalised linear blend of two rotations along the shorter way (`t` in [0, 1]).
fn nlerp(a: Quat, b: Quat, t: f32) -> Quat {
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    let s = if d < 0.0 { -t } else { t };
    qnormalize(core::array::from_fn(|i| {
        a.get(i).copied().unwrap_or(0.0) * (1.0 - t) + b.get(i).copied().unwrap_or(0.0) * s
    }))
}

/// Solve one frame: `joints` (avatar axes) → local rotations of every bone into `local`, which must
/// hold at least as many entries as the avatar has bones. `state` carries the previous frame.
pub fn solve(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    state: &mut IkState,
    local: &mut [Quat],
) -> Result<(), Error> {
    let bones = avatar.bones();
    need(bones.len(), local.len())?;
    let mut posed = Posed {
        avatar,
        global: [QUAT_IDENTITY; MAX_BONES],
        head: [[0.0; 3]; MAX_BONES],
    };
    // Palm rotations found while solving a forearm, kept for the hand bone that follows.
    let mut palm: [Option<Quat>; MAX_BONES] = [None; MAX_BONES];
    let n = bones.len().min(MAX_BONES);
    for b in 0..n {
        let Some(bone) = bones.get(b) else { break };
        let (gp, hp, rhp) = posed.parent(b);
        let head = add(hp, rotate(gp, sub(bone.head, rhp)));
        let prev = state.local.get(b).copied().unwrap_or(QUAT_IDENTITY);
        let prev_twist = state.twist.get(b).copied().unwrap_or(0.0);
        let mut twist = prev_twist;

        // Swing of a segment drive: local rotation putting the `to` anchor on the target ray.
        let swing = |from: u8, to: u8| -> Option<(Quat, Vec3)> {
            let t = try_normalize(sub(joint(joints, to)?, joint(joints, from)?))?;
            let d = sub(posed.rest(to), bone.head);
            let len = norm(d);
            let w = aim(head, posed.anchor(from, b), t, len);
            let q = shortest_arc(d, rotate(qconj(gp), w));
            Some((q, try_normalize(d)?))
        };

        let q = match bone.drive {
            None => QUAT_IDENTITY,
            Some(Drive::Swing { from, to }) => swing(from, to).map_or(prev, |(q, _)| q),
            Some(Drive::Hinge { from, to, bend }) => match swing(from, to) {
                None => prev,
                Some((qs, axis)) => {
                    let g1 = qmul(gp, qs);
                    let observed = joint(joints, bend).zip(joint(joints, to)).map(|(w, e)| {
                        // Both forearm directions in the bone's rest frame.
                        let cur = sub(posed.rest(bend), posed.rest(to));
                        let tgt = rotate(qconj(g1), sub(w, e));
                        angle_about(axis, cur, tgt)
                    });
                    let (psi, sine) = observed.unwrap_or((0.0, 0.0));
                    twist = wrap_angle(prev_twist + evidence(sine) * wrap_angle(psi - prev_twist));
                    qmul(qs, from_axis_angle(axis, twist))
                }
            },
            Some(Drive::Forearm { from, to }) => match swing(from, to) {
                None => prev,
                Some((qs, axis)) => {
                    let g1 = qmul(gp, qs);
                    // The hand this forearm carries, if it is palm-driven.
                    let child = bones.iter().enumerate().skip(b + 1).find_map(|(c, x)| {
                        match (x.parent.map(usize::from), x.drive) {
                            (Some(p), Some(Drive::Palm { from, knuckles })) if p == b => {
                                Some((c, from, knuckles))
                            }
                            _ => None,
                        }
                    });
                    if let Some((c, pf, pk)) = child {
                        let guess = qmul(
                            qmul(g1, from_axis_angle(axis, prev_twist)),
                            state.local.get(c).copied().unwrap_or(QUAT_IDENTITY),
                        );
                        let h = palm_global(&posed, joints, pf, pk, guess);
                        if let Some(h) = h {
                            twist = twist_angle(qmul(qconj(g1), h), axis);
                        }
                        if let Some(slot) = palm.get_mut(c) {
                            *slot = h;
                        }
                    }
                    qmul(qs, from_axis_angle(axis, twist))
                }
            },
            Some(Drive::Palm { from, knuckles }) => {
                let h = match palm.get(b).copied().flatten() {
                    Some(h) => Some(h),
                    None => palm_global(&posed, joints, from, knuckles, qmul(gp, prev)),
                };
                // Copy-and-paste: the hand keeps its global rotation whatever the arm did.
                h.map_or(prev, |h| qmul(qconj(gp), h))
            }
        };
        let q = qnormalize(q);
        if let Some(s) = local.get_mut(b) {
            *s = q;
        }
        if let Some(s) = state.local.get_mut(b) {
            *s = q;
        }
        if let Some(s) = state.twist.get_mut(b) {
            *s = twist;
        }
        if let Some(s) = posed.global.get_mut(b) {
            *s = qnormalize(qmul(gp, q));
        }
        if let Some(s) = posed.head.get_mut(b) {
            *s = head;
        }
    }
    Ok(())
}

/// Forward kinematics: local rotations → global rotations and posed heads of every bone (the inputs
/// of skinning). Each buffer must hold the avatar's bone count.
pub fn forward(
    avatar: &AvatarView<'_>,
    local: &[Quat],
    global: &mut [Quat],
    head: &mut [Vec3],
) -> Result<(), Error> {
    let bones = avatar.bones();
    let n = bones.len();
    need(n, local.len())?;
    need(n, global.len())?;
    need(n, head.len())?;
    for (b, bone) in bones.iter().enumerate() {
        let (gp, hp, rhp) = match bone.parent.map(usize::from) {
            Some(p) => (
                global.get(p).copied().unwrap_or(QUAT_IDENTITY),
                head.get(p).copied().unwrap_or([0.0; 3]),
                bones.get(p).map_or([0.0; 3], |x| x.head),
            ),
            None => (QUAT_IDENTITY, [0.0; 3], [0.0; 3]),
        };
        let q = qnormalize(local.get(b).copied().unwrap_or(QUAT_IDENTITY));
        let h = add(hp, rotate(gp, sub(bone.head, rhp)));
        if let Some(s) = global.get_mut(b) {
            *s = qnormalize(qmul(gp, q));
        }
        if let Some(s) = head.get_mut(b) {
            *s = if is_finite3(h) { h } else { bone.head };
        }
    }
    Ok(())
}

/// Posed positions of the 50 joints' anchors after [`forward`]; a joint without an avatar
/// counterpart stays at its rest position.
pub fn joint_positions(
    avatar: &AvatarView<'_>,
    global: &[Quat],
    head: &[Vec3],
    out: &mut [Vec3; JOINTS],
) -> Result<(), Error> {
    let bones = avatar.bones();
    need(bones.len(), global.len())?;
    need(bones.len(), head.len())?;
    for (o, a) in out.iter_mut().zip(avatar.joints().iter()) {
        *o = match a.bone.map(usize::from) {
            Some(k) => {
                let g = global.get(k).copied().unwrap_or(QUAT_IDENTITY);
                let h = head.get(k).copied().unwrap_or([0.0; 3]);
                let rh = bones.get(k).map_or([0.0; 3], |x| x.head);
                add(h, rotate(g, sub(a.rest, rh)))
            }
            None => a.rest,
        };
    }
    Ok(())
}

/// Rodrigues vectors (axis · angle, the θ of paper eq. 11) of `local` into `out`.
pub fn rodrigues(local: &[Quat], out: &mut [Vec3]) -> Result<(), Error> {
    need(local.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(local.iter()) {
        *o = to_rodrigues(*q);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
