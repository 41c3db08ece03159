//! IK against a small synthetic arm whose pose is made by forward kinematics from known rotations:
//! solving must give the rotations back.

use super::*;
use crate::graph::{L_ELBOW, L_HAND, L_SHOULDER, L_WRIST, NECK};
use crate::math::{angle, angle_between, from_rodrigues, normalize_or, qconj, qmul, shortest_arc};
use stgt_weights::avatar::{AvatarRepr, Bone, JointAnchor, Level, write};
use stgt_weights::heapless;

const W: Vec3 = [0.45, 1.15, 0.12];
const E: Vec3 = [0.33, 1.3, 0.0];
const S: Vec3 = [0.17, 1.5, 0.0];

fn off(a: Vec3, d: Vec3) -> Vec3 {
    add(a, d)
}

/// Index, middle, ring, pinky MCP and the index PIP, DIP, tip.
fn hand_points() -> [Vec3; 7] {
    let mcp = off(W, [0.0, -0.08, 0.035]);
    let pip = off(mcp, [0.0, -0.04, 0.005]);
    let dip = off(pip, [0.0, -0.025, 0.003]);
    [
        mcp,
        off(W, [0.015, -0.085, 0.015]),
        off(W, [0.025, -0.08, -0.005]),
        off(W, [0.03, -0.07, -0.022]),
        pip,
        dip,
        off(dip, [0.0, -0.02, 0.002]),
    ]
}

fn sample_avatar() -> Vec<u8> {
    let [mcp, mid, ring, pinky, pip, dip, tip] = hand_points();
    let bone = |name, parent, head, tail, drive| Bone {
        name,
        parent,
        head,
        tail,
        orientation: QUAT_IDENTITY,
        drive,
    };
    let j = |x: usize| x as u8;
    let bones = [
        bone("spine", None, [0.0, 1.0, 0.0], [0.0, 1.5, 0.0], None),
        // The clavicle pivots off the neck anchor's position, as the real rig's does.
        bone(
            "clavicle",
            Some(0),
            [0.02, 1.52, -0.01],
            S,
            Some(Drive::Swing {
                from: j(NECK),
                to: j(L_SHOULDER),
            }),
        ),
        bone(
            "upperarm",
            Some(1),
            S,
            E,
            Some(Drive::Hinge {
                from: j(L_SHOULDER),
                to: j(L_ELBOW),
                bend: j(L_WRIST),
            }),
        ),
        bone(
            "lowerarm",
            Some(2),
            E,
            W,
            Some(Drive::Forearm {
                from: j(L_ELBOW),
                to: j(L_WRIST),
            }),
        ),
        bone(
            "hand",
            Some(3),
            W,
            mid,
            Some(Drive::Palm {
                from: j(L_HAND),
                knuckles: [j(L_HAND + 5), j(L_HAND + 9), j(L_HAND + 13), j(L_HAND + 17)],
            }),
        ),
        bone(
            "index1",
            Some(4),
            mcp,
            pip,
            Some(Drive::Swing {
                from: j(L_HAND + 5),
                to: j(L_HAND + 6),
            }),
        ),
        bone(
            "index2",
            Some(5),
            pip,
            dip,
            Some(Drive::Swing {
                from: j(L_HAND + 6),
                to: j(L_HAND + 7),
            }),
        ),
        bone(
            "index3",
            Some(6),
            dip,
            tip,
            Some(Drive::Swing {
                from: j(L_HAND + 7),
                to: j(L_HAND + 8),
            }),
        ),
    ];
    let mut anchors = [JointAnchor {
        bone: None,
        rest: [0.0; 3],
    }; JOINTS];
    let mut set = |jn: usize, b: u8, rest: Vec3| {
        anchors[jn] = JointAnchor {
            bone: Some(b),
            rest,
        }
    };
    set(NECK, 0, [0.0, 1.5, 0.0]);
    set(crate::graph::R_SHOULDER, 0, [-0.17, 1.5, 0.0]);
    set(L_SHOULDER, 2, S);
    set(L_ELBOW, 3, E);
    set(L_WRIST, 4, W);
    set(L_HAND, 4, W);
    set(L_HAND + 5, 5, mcp);
    set(L_HAND + 9, 4, mid);
    set(L_HAND + 13, 4, ring);
    set(L_HAND + 17, 4, pinky);
    set(L_HAND + 6, 6, pip);
    set(L_HAND + 7, 7, dip);
    set(L_HAND + 8, 7, tip);
    let positions = [0u8; 6];
    let tri = [0u8; 6];
    let skin_bones = [0u8; 4];
    let skin_weights = [255u8, 0, 0, 0];
    let level = Level {
        vertex_count: 1,
        positions: &positions,
        normals: None,
        triangles: &tri,
        skin_bones: &skin_bones,
        skin_weights: &skin_weights,
        colors: None,
    };
    let repr = AvatarRepr {
        name: "synthetic arm",
        position_scale: [1.0; 3],
        position_offset: [0.0; 3],
        levels: heapless::Vec::from_slice(&[level]).unwrap(),
        bones: heapless::Vec::from_slice(&bones).unwrap(),
        joints: heapless::Vec::from_slice(&anchors).unwrap(),
    };
    write(&repr).unwrap()
}

/// Rotations the solver can recover exactly: swings where only swing is observable, an elbow that
/// is a hinge about the rest bend normal, a hand that is a pure swing on top of forearm twist.
fn known_rotations() -> [Quat; 8] {
    let [mcp, _, _, _, pip, dip, tip] = hand_points();
    let d_clav = sub(S, [0.02, 1.52, -0.01]);
    let d_up = sub(E, S);
    let d_fore = sub(W, E);
    let hinge = normalize_or(cross(d_up, d_fore), [0.0, 0.0, 1.0]);
    let swing = |d: Vec3, tilt: Vec3| shortest_arc(d, add(d, tilt));
    [
        QUAT_IDENTITY,
        swing(d_clav, [0.0, 0.03, 0.02]),
        from_rodrigues([0.3, -0.5, 0.8]),
        qmul(
            from_axis_angle(hinge, 0.6),
            from_axis_angle(normalize_or(d_fore, [1.0, 0.0, 0.0]), 0.9),
        ),
        from_axis_angle(
            normalize_or(cross(d_fore, [0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]),
            0.4,
        ),
        swing(sub(pip, mcp), [0.0, 0.0, -0.02]),
        swing(sub(dip, pip), [0.01, 0.0, -0.02]),
        swing(sub(tip, dip), [0.0, 0.005, -0.015]),
    ]
}

fn pose_from(view: &AvatarView<'_>, local: &[Quat]) -> [Vec3; JOINTS] {
    let mut g = [QUAT_IDENTITY; 8];
    let mut h = [[0.0; 3]; 8];
    forward(view, local, &mut g, &mut h).unwrap();
    let mut j = [[f32::NAN; 3]; JOINTS];
    joint_positions(view, &g, &h, &mut j).unwrap();
    // Joints without an avatar counterpart are missing, as in real data.
    for (i, a) in view.joints().iter().enumerate() {
        if a.bone.is_none() {
            j[i] = [f32::NAN; 3];
        }
    }
    j
}

#[test]
fn recovers_known_rotations_of_every_bone() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let truth = known_rotations();
    let joints = pose_from(&view, &truth);
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    solve(&view, &joints, &mut state, &mut local).unwrap();
    for (b, (got, want)) in local.iter().zip(truth.iter()).enumerate() {
        let err = angle(qmul(qconj(*want), *got));
        assert!(
            err < 2e-3,
            "bone {b}: error {err} rad, got {got:?} want {want:?}"
        );
    }
    // And the posed skeleton reproduces every target segment direction.
    let back = pose_from(&view, &local);
    for (a, b) in [
        (NECK, L_SHOULDER),
        (L_SHOULDER, L_ELBOW),
        (L_ELBOW, L_WRIST),
        (L_HAND + 7, L_HAND + 8),
    ] {
        let e = angle_between(sub(back[b], back[a]), sub(joints[b], joints[a]));
        assert!(e < 1e-3, "{a}->{b}: {e}");
    }
}

#[test]
fn straight_elbow_carries_the_previous_twist() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let truth = known_rotations();
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    solve(&view, &pose_from(&view, &truth), &mut state, &mut local).unwrap();
    let twist = state.twist[2];
    assert!(
        twist.abs() > 0.1,
        "the test pose must twist the upper arm: {twist}"
    );
    // Next frame: the wrist moves onto the shoulder–elbow line, so the bend plane is gone.
    let mut joints = pose_from(&view, &truth);
    let up = sub(joints[L_ELBOW], joints[L_SHOULDER]);
    joints[L_WRIST] = add(joints[L_ELBOW], up);
    solve(&view, &joints, &mut state, &mut local).unwrap();
    assert!((state.twist[2] - twist).abs() < 1e-6);
}

#[test]
fn nan_inf_coincident_and_zero_input_stay_finite_and_carry_the_last_frame() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let truth = known_rotations();
    let good = pose_from(&view, &truth);
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    solve(&view, &good, &mut state, &mut local).unwrap();
    let before = local;
    for bad in [
        [f32::NAN; 3],
        [f32::INFINITY, 0.0, f32::NEG_INFINITY],
        [0.0; 3],
        [f32::MAX; 3],
    ] {
        let joints = [bad; JOINTS];
        solve(&view, &joints, &mut state, &mut local).unwrap();
        for (b, q) in local.iter().enumerate() {
            assert!(q.iter().all(|x| x.is_finite()), "{bad:?} bone {b}: {q:?}");
            let n: f32 = q.iter().map(|x| x * x).sum();
            assert!((n - 1.0).abs() < 1e-5);
            assert!(
                angle(qmul(qconj(before[b]), *q)) < 1e-4,
                "{bad:?} bone {b} not carried"
            );
        }
    }
    // One zero-length bone (the elbow on the shoulder) leaves the others solved.
    let mut joints = good;
    joints[L_ELBOW] = joints[L_SHOULDER];
    solve(&view, &joints, &mut state, &mut local).unwrap();
    assert!(local.iter().flatten().all(|x| x.is_finite()));
    assert!(angle(qmul(qconj(truth[6]), local[6])) < 2e-3);
}

#[test]
fn buffers_are_checked_and_rodrigues_matches() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let mut state = IkState::new();
    let mut small = [QUAT_IDENTITY; 7];
    let joints = [[0.0; 3]; JOINTS];
    assert_eq!(
        solve(&view, &joints, &mut state, &mut small),
        Err(Error::CapacityExceeded { needed: 8, max: 7 })
    );
    let mut g = [QUAT_IDENTITY; 8];
    let mut h = [[0.0; 3]; 3];
    assert!(forward(&view, &[QUAT_IDENTITY; 8], &mut g, &mut h).is_err());
    let truth = known_rotations();
    let mut r = [[0.0; 3]; 8];
    rodrigues(&truth, &mut r).unwrap();
    assert!((norm(r[2]) - norm([0.3, -0.5, 0.8])).abs() < 1e-5);
}

#[test]
fn rest_pose_solves_to_identity() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let joints = pose_from(&view, &[QUAT_IDENTITY; 8]);
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    solve(&view, &joints, &mut state, &mut local).unwrap();
    for q in local {
        assert!(angle(q) < 1e-3, "{q:?}");
    }
}

#[test]
fn edge_on_palm_keeps_the_previous_roll_about_the_hand_axis() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let truth = known_rotations();
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    let good = pose_from(&view, &truth);
    solve(&view, &good, &mut state, &mut local).unwrap();
    let before = local;
    // All four knuckles collapse onto the wrist → middle knuckle line: no palm plane.
    let mut joints = good;
    let (w, m) = (joints[L_HAND], joints[L_HAND + 9]);
    for k in [5, 13, 17] {
        let d = norm(sub(joints[L_HAND + k], w));
        joints[L_HAND + k] = add(w, scale(normalize_or(sub(m, w), [1.0, 0.0, 0.0]), d));
    }
    solve(&view, &joints, &mut state, &mut local).unwrap();
    // Same hand and forearm as before: the observed axis did not move, the roll was carried.
    for b in [3, 4] {
        assert!(angle(qmul(qconj(before[b]), local[b])) < 2e-3, "bone {b}");
    }
}

#[test]
fn state_size_is_as_documented() {
    assert_eq!(size_of::<IkState>(), 1280);
}

#[test]
fn random_garbage_frames_always_give_unit_quaternions() {
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; 8];
    let mut s = 0x1234_5678_u32;
    let mut next = || {
        // xorshift32: deterministic, covers specials by picking from a table now and then.
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s
    };
    const SPECIAL: [f32; 6] = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        0.0,
        1e-30,
    ];
    for _ in 0..2000 {
        let mut joints = [[0.0f32; 3]; JOINTS];
        for v in joints.iter_mut().flatten() {
            let r = next();
            *v = if r % 7 == 0 {
                SPECIAL[(r as usize / 7) % SPECIAL.len()]
            } else {
                (r % 2001) as f32 / 1000.0 - 1.0
            };
        }
        solve(&view, &joints, &mut state, &mut local).unwrap();
        for q in &local {
            let n: f32 = q.iter().map(|x| x * x).sum();
            assert!(
                q.iter().all(|x| x.is_finite()) && (n - 1.0).abs() < 1e-4,
                "{q:?}"
            );
        }
        let mut g = [QUAT_IDENTITY; 8];
        let mut h = [[0.0; 3]; 8];
        forward(&view, &local, &mut g, &mut h).unwrap();
        assert!(h.iter().flatten().all(|x| x.is_finite()));
    }
}

#[test]
fn planar_input_gets_depth_from_the_avatar_proportions() {
    use crate::graph::R_SHOULDER;
    let bytes = sample_avatar();
    let view = AvatarView::parse(&bytes).unwrap();
    // A flat recording in pixels (y up): shoulders 200 px apart, the left elbow straight below the
    // shoulder at 2/3 of the avatar's upper-arm length, the forearm raised back up to the shoulder.
    let mut j = [[f32::NAN; 3]; JOINTS];
    j[NECK] = [0.0, 0.0, 5.0];
    j[L_SHOULDER] = [100.0, 0.0, 5.0];
    j[R_SHOULDER] = [-100.0, 0.0, 5.0];
    let px = 200.0 / 0.34; // pixels per avatar metre
    let up_len = norm(sub(E, S));
    j[L_ELBOW] = [100.0, -px * up_len * 2.0 / 3.0, 5.0];
    j[L_WRIST] = [100.0, -10.0, 5.0];
    j[L_HAND] = j[L_WRIST];
    j[L_HAND + 9] = [100.0, 20.0, 5.0];
    let mut out = [[0.0; 3]; JOINTS];
    lift_planar(&view, &j, &mut out);
    // Scaled to the avatar and placed on its neck anchor.
    assert!((norm(sub(out[L_SHOULDER], out[R_SHOULDER])) - 0.34).abs() < 1e-5);
    assert!((out[NECK][1] - 1.5).abs() < 1e-6);
    // The upper arm keeps its avatar length: the missing third is depth towards the viewer.
    assert!((norm(sub(out[L_ELBOW], out[L_SHOULDER])) - up_len).abs() < 1e-4);
    assert!(out[L_ELBOW][2] > 0.1);
    // The hand is in front of the chest, flat, and its screen shape is unchanged.
    assert!(out[L_WRIST][2] >= PLANAR_HAND_FORWARD - 1e-6);
    // An arm drawn at full length on screen, the forearm raised in to the chin: without depth the
    // wrist would sit in the chest, so it is moved forward, and the elbow placed again so that
    // neither segment is stretched (the directional IK would otherwise stop short of the wrist).
    let fore_len = norm(sub(W, E));
    let mut c = j;
    c[L_ELBOW] = [100.0, -px * up_len, 5.0];
    c[L_WRIST] = [
        100.0 - 0.6 * px * fore_len,
        -px * up_len + 0.8 * px * fore_len,
        5.0,
    ];
    c[L_HAND] = c[L_WRIST];
    let mut lifted = [[0.0; 3]; JOINTS];
    lift_planar(&view, &c, &mut lifted);
    assert!(lifted[L_WRIST][2] >= PLANAR_HAND_FORWARD - 1e-6);
    assert!((norm(sub(lifted[L_ELBOW], lifted[L_SHOULDER])) - up_len).abs() < 1e-4);
    assert!((norm(sub(lifted[L_WRIST], lifted[L_ELBOW])) - fore_len).abs() < 1e-4);
    assert_eq!(out[L_HAND + 9][2], out[L_WRIST][2]);
    let d = sub(out[L_HAND + 9], out[L_HAND]);
    assert!(
        d[0].abs() < 1e-6 && (d[1] - 30.0 / px).abs() < 1e-5,
        "{d:?}"
    );
    // Missing stays missing; without shoulders the input is copied.
    assert!(out[L_HAND + 5].iter().all(|x| x.is_nan()));
    let mut k = j;
    k[R_SHOULDER] = [f32::NAN; 3];
    lift_planar(&view, &k, &mut out);
    assert_eq!(out[L_ELBOW], k[L_ELBOW]);
}
