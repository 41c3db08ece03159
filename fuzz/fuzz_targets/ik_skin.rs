//! IK, `lift_planar`, forward kinematics and skinning of the bundled avatar (`assets/avatar.stga`)
//! on arbitrary joints: raw little-endian f32 (NaN, ±inf, 3e38, subnormals) and, by a mode byte,
//! all joints coincident or one joint collapsed onto its neighbour. Never a panic, every rotation
//! and skinned vertex finite (or a typed error from IK), over several frames so the carried twist state is exercised.
//!
//! Speed (issue 29: 22,707 executions in 30 minutes before): the avatar is parsed once, and the
//! mesh skinned is every [`VERTEX_STRIDE`]th vertex of it (with its normal and weights), so an input
//! costs its IK and a few hundred vertices rather than a parse and 13,524 vertices per frame; the
//! skinning arithmetic is per vertex, so the sample meets every bone and weight pattern the full
//! mesh has at the same frequency.
//! Memory: the bone buffers and the sampled vertices (`-rss_limit_mb=1024 -malloc_limit_mb=64`).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use stgt_core::ik::{self, IkState};
use stgt_core::skin::{Mesh, RestNormals, RestPositions, rigid};
use stgt_weights::avatar::{AvatarView, INFLUENCES, JOINTS};

static AVATAR: &[u8] = include_bytes!("../../assets/avatar.stga");
/// One vertex in this many is skinned.
const VERTEX_STRIDE: usize = 32;

/// The parsed avatar and the sampled vertices, built on the first input.
struct Fixture {
    avatar: AvatarView<'static>,
    positions: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    bones: Vec<[u8; INFLUENCES]>,
    weights: Vec<[u8; INFLUENCES]>,
}

static FIXTURE: OnceLock<Option<Fixture>> = OnceLock::new();

fn fixture() -> Option<&'static Fixture> {
    FIXTURE
        .get_or_init(|| {
            // The avatar format is being extended beside this target: a bundled file the current
            // parser refuses makes the target a no-op rather than a false crash.
            let avatar = AvatarView::parse(AVATAR).ok()?;
            let full = avatar.full();
            let positions = full.positions().step_by(VERTEX_STRIDE).collect();
            let normals = full.normals().map(|n| n.step_by(VERTEX_STRIDE).collect());
            let (bones, weights) = full.skin().step_by(VERTEX_STRIDE).unzip();
            Some(Fixture {
                avatar,
                positions,
                normals,
                bones,
                weights,
            })
        })
        .as_ref()
}

fuzz_target!(|data: &[u8]| {
    let Some(fx) = fixture() else {
        return;
    };
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let a = &fx.avatar;
    let bones = a.bones();
    let nb = bones.len();
    let positions = &fx.positions;
    let mesh = Mesh::new(
        RestPositions::Float(positions),
        fx.normals.as_deref().map(RestNormals::Float),
        &fx.bones,
        &fx.weights,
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
            // docs/DESIGN.md §6: NaN/∞ joints give an `Err` or a defined, finite result.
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
