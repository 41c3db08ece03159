//! IK, `lift_planar`, forward kinematics and skinning of the bundled avatar (`assets/avatar.stga`)
//! on arbitrary joints: raw little-endian f32 (NaN, ±inf, 3e38, subnormals) and, by a mode byte,
//! all joints coincident or one joint collapsed onto its neighbour. Never a panic, every rotation
//! and skinned vertex finite (or a typed error from IK), over several frames so the carried twist state is exercised.
//! Memory: the avatar's vertex and bone buffers, allocated per input (`-rss_limit_mb=1024
//! -malloc_limit_mb=64`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use stgt_core::ik::{self, IkState};
use stgt_core::skin::{Mesh, RestPositions, rigid};
use stgt_weights::avatar::{AvatarView, INFLUENCES, JOINTS};

static AVATAR: &[u8] = include_bytes!("../../assets/avatar.stga");

fuzz_target!(|data: &[u8]| {
    // The avatar format is being extended beside this target: a bundled file the current parser
    // refuses makes the target a no-op rather than a false crash.
    let Ok(a) = AvatarView::parse(AVATAR) else {
        return;
    };
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let bones = a.bones();
    let nb = bones.len();
    let positions: Vec<[f32; 3]> = a.positions().collect();
    let normals: Option<Vec<[f32; 3]>> = a.normals().map(Iterator::collect);
    let (skin_bones, skin_weights): (Vec<[u8; INFLUENCES]>, Vec<[u8; INFLUENCES]>) =
        a.skin().unzip();
    let mesh = Mesh::new(
        RestPositions::Float(&positions),
        normals.as_deref(),
        &skin_bones,
        &skin_weights,
    )
    .expect("the bundled avatar skins");
    let (mut local, mut global, mut head) =
        (vec![[0.0; 4]; nb], vec![[0.0; 4]; nb], vec![[0.0; 3]; nb]);
    let mut posed = vec![[0.0f32; 3]; positions.len()];
    let mut state = IkState::new();
    for frame in rest.chunks(JOINTS * 12).take(4) {
        let mut joints = [[0.0f32; 3]; JOINTS];
        for (k, c) in frame.chunks_exact(4).enumerate().take(JOINTS * 3) {
            joints[k / 3][k % 3] = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        let j = usize::from(mode >> 2) % JOINTS;
        match mode & 3 {
            1 => joints = [joints[j]; JOINTS],
            2 => joints[j] = joints[(j + 1) % JOINTS],
            _ => {}
        }
        let mut lifted = [[0.0f32; 3]; JOINTS];
        ik::lift_planar(&a, &joints, &mut lifted);
        for target in [&joints, &lifted] {
            // DESIGN §6: NaN/∞ joints give an `Err` or a defined, finite result.
            if ik::solve(&a, target, &mut state, &mut local).is_err() {
                continue;
            }
            assert!(local.iter().flatten().all(|c| c.is_finite()), "{target:?}");
            ik::forward(&a, &local, &mut global, &mut head).expect("buffers sized from the avatar");
            assert!(global.iter().flatten().all(|c| c.is_finite()));
            assert!(head.iter().flatten().all(|c| c.is_finite()));
            let matrices: Vec<_> = bones
                .iter()
                .zip(global.iter().zip(&head))
                .map(|(b, (g, h))| rigid(*g, b.head, *h))
                .collect();
            mesh.skin(&matrices, &mut posed, None)
                .expect("matrices for every bone");
            assert!(posed.iter().flatten().all(|c| c.is_finite()));
        }
    }
});
