//! IK, `lift_planar`, forward kinematics and skinning of the bundled avatar (`assets/avatar.stga`)
//! on arbitrary joints, through stgt-core's own avatar pipeline (`Pipeline::solve`, `::skin`, as a
//! device runs them): raw little-endian f32 (NaN, ±inf, 3e38, subnormals) and, by a mode byte,
//! all joints coincident or one joint collapsed onto its neighbour. Never a panic, every rotation,
//! skinning matrix, joint anchor and skinned vertex finite (or a typed error from IK), over several
//! frames so the carried twist state is exercised.
//!
//! Speed: the avatar is parsed once and the pipeline runs its lowest level of detail (3,385 of
//! 13,524 vertices), so an input costs its IK and a few thousand vertices rather than a parse and
//! the full mesh per frame. Memory: the level's buffers (`-rss_limit_mb=1024 -malloc_limit_mb=64`).
#![no_main]

use std::sync::OnceLock;

use host_tools::render::scene;
use libfuzzer_sys::fuzz_target;
use stgt_core::avatar::{FramePlan, Pipeline};
use stgt_core::ik;
use stgt_weights::avatar::{AvatarView, JOINTS};

static AVATAR: &[u8] = include_bytes!("../../assets/avatar.stga");

/// The parsed avatar, built on the first input.
static FIXTURE: OnceLock<Option<AvatarView<'static>>> = OnceLock::new();

fn fixture() -> Option<&'static AvatarView<'static>> {
    FIXTURE
        // The avatar format is being extended beside this target: a bundled file the current
        // parser refuses makes the target a no-op rather than a false crash.
        .get_or_init(|| AvatarView::parse(AVATAR).ok())
        .as_ref()
}

fuzz_target!(|data: &[u8]| {
    let Some(a) = fixture() else {
        return;
    };
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let lod = a.lod_count() - 1;
    let plan = FramePlan::for_avatar(a, lod, 16, 12).expect("the bundled avatar plans");
    let mut buffers = scene::avatar_buffers(&plan);
    let mut p = Pipeline::start(a, lod, buffers.buffers()).expect("buffers sized by the plan");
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
        ik::lift_planar(a, &joints, &mut lifted);
        for target in [&joints, &lifted] {
            // docs/DESIGN.md §6: NaN/∞ joints give an `Err` or a defined, finite result.
            if p.solve(target).is_err() {
                continue;
            }
            assert!(p.local().iter().flatten().all(|c| c.is_finite()), "{target:?}");
            let poser = p.poser();
            assert!(poser.matrices().iter().flatten().flatten().all(|c| c.is_finite()));
            assert!(p.anchors().iter().flatten().all(|c| c.is_finite()));
            p.skin().expect("matrices for every bone");
            assert!(p.posed().iter().flatten().all(|c| c.is_finite()));
        }
    }
});
