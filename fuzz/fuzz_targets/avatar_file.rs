//! `AvatarView::parse` on arbitrary bytes must return, never panic; whatever it accepts must keep
//! every promise the accessors make, re-encode to exactly the input (the format is canonical), and
//! go through the device path — IK at the rest anchors, forward kinematics, and core's pipeline
//! skinning and drawing every level in place, whole and in bands (the same pixels) — without a
//! panic and with finite rotations.
//!
//! Each input is parsed twice: as it is (the envelope checks), and with bytes 14.. resealed under a
//! correct header, so that mutations reach postcard and the validation instead of dying at the CRC.
//! Seeds: `fuzz/corpus/avatar_file/`, written by the host-tools test `writes_the_avatar_fuzz_seeds`.
#![no_main]

use host_tools::render::scene;
use libfuzzer_sys::fuzz_target;
use stgt_core::avatar::{Fit, FramePlan, Framing, Pipeline};
use stgt_core::ik::{self, IkState};
use stgt_core::raster::{Color, Target};
use stgt_weights::avatar::{self, AvatarView, INFLUENCES, JOINTS, LevelView, WEIGHT_SUM};
use stgt_weights::envelope::{HEADER_LEN, seal};

fuzz_target!(|data: &[u8]| {
    check(data);
    let resealed = seal(
        avatar::MAGIC,
        avatar::VERSION,
        data.get(HEADER_LEN..).unwrap_or(&[]),
    );
    check(&resealed);
});

fn check(data: &[u8]) {
    let Ok(a) = AvatarView::parse(data) else {
        return;
    };
    let _ = a.name();
    assert!(a.lod_count() > 0);
    assert!(a.level(a.lod_count()).is_none());
    let bones = a.bones();
    assert!(!bones.is_empty());
    for (b, bone) in bones.iter().enumerate() {
        assert!(bone.parent.is_none_or(|p| usize::from(p) < b));
    }
    assert_eq!(a.joints().len(), JOINTS);
    for l in 0..a.lod_count() {
        check_level(&a.level(l).unwrap(), bones.len());
    }
    assert_eq!(avatar::write(a.repr()).as_deref(), Ok(data));

    // The device path: rest anchors as targets, so every drive sees the avatar's own geometry.
    let mut joints = [[0.0f32; 3]; JOINTS];
    for (j, anchor) in joints.iter_mut().zip(a.joints()) {
        *j = if anchor.bone.is_some() {
            anchor.rest
        } else {
            [f32::NAN; 3]
        };
    }
    let nb = bones.len();
    let (mut local, mut global, mut head) =
        (vec![[0.0; 4]; nb], vec![[0.0; 4]; nb], vec![[0.0; 3]; nb]);
    let mut state = IkState::new();
    ik::solve(&a, &joints, &mut state, &mut local).unwrap();
    assert!(local.iter().flatten().all(|c| c.is_finite()));
    ik::forward(&a, &local, &mut global, &mut head).unwrap();
    assert!(global.iter().flatten().all(|c| c.is_finite()));
    let mut lifted = [[0.0f32; 3]; JOINTS];
    ik::lift_planar(&a, &joints, &mut lifted);
    ik::solve(&a, &lifted, &mut state, &mut local).unwrap();
    assert!(local.iter().flatten().all(|c| c.is_finite()));

    // Core's pipeline on every level, reading the file in place: whole, and in bands of 5 rows,
    // which must be the same pixels.
    let (w, h, rows) = (32, 24, 5);
    for l in 0..a.lod_count() {
        let plan = FramePlan::for_avatar(&a, l, w, h).unwrap();
        let mut buffers = scene::avatar_buffers(&plan);
        let mut p = Pipeline::start(&a, l, buffers.buffers()).unwrap();
        p.pose(&joints).unwrap();
        let mut fit = Fit::new(p.landmarks(), Framing::DEVICE);
        p.fit(&mut fit);
        let camera = fit.camera(w, h);
        let (mut whole, mut depth) = (vec![0u16; w * h], vec![0u16; w * h]);
        let stats = {
            let mut t = Target::new(w, h, Color::Rgb565(&mut whole), &mut depth).unwrap();
            p.draw(&camera, &mut t).unwrap()
        };
        assert_eq!(stats.drawn + stats.culled + stats.skipped, p.triangles());
        assert!(stats.pixels <= w * h * p.triangles());
        let (mut band, mut bd) = (vec![0u16; w * rows], vec![0u16; w * rows]);
        let mut joined = vec![0u16; w * h];
        let banded = {
            let mut t = Target::band(w, h, rows, Color::Rgb565(&mut band), &mut bd).unwrap();
            p.draw_banded(&camera, &mut t, |t| {
                let px = t.rgb565().unwrap();
                joined[w * t.top()..][..px.len()].copy_from_slice(px);
            })
            .unwrap()
        };
        assert_eq!(banded, stats);
        assert_eq!(joined, whole);
    }
}

/// Every promise of one level's accessors.
fn check_level(level: &LevelView<'_>, bones: usize) {
    let n = level.vertex_count();
    assert!(n > 0);
    let rest: Vec<[f32; 3]> = level.positions().collect();
    assert_eq!(rest.len(), n);
    assert!(rest.iter().flatten().all(|c| c.is_finite()));
    for (v, p) in rest.iter().enumerate() {
        assert_eq!(level.position(v), Some(*p));
    }
    assert_eq!(level.position(n), None);
    if let Some(nr) = level.normals() {
        let nr: Vec<[f32; 3]> = nr.collect();
        assert_eq!(nr.len(), n);
        assert!(nr.iter().flatten().all(|c| c.is_finite()));
    }
    if let Some(c) = level.colors() {
        assert_eq!(c.len(), n);
    }
    let t: Vec<[u16; 3]> = level.triangles().collect();
    assert_eq!(t.len(), level.triangle_count());
    assert!(!t.is_empty());
    assert!(t.iter().flatten().all(|&i| usize::from(i) < n));
    let skin: Vec<([u8; INFLUENCES], [u8; INFLUENCES])> = level.skin().collect();
    assert_eq!(skin.len(), n);
    for (b, w) in &skin {
        assert!(b.iter().all(|&i| usize::from(i) < bones));
        assert_eq!(w.iter().map(|&x| u32::from(x)).sum::<u32>(), WEIGHT_SUM);
    }
}
