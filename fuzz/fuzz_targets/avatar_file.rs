//! `AvatarView::parse` on arbitrary bytes must return, never panic; whatever it accepts must keep
//! every promise the accessors make, re-encode to exactly the input (the format is canonical), and
//! go through the device path — IK at the rest anchors, forward kinematics, skinning and raster —
//! without a panic and with finite rotations.
//!
//! Each input is parsed twice: as it is (the envelope checks), and with bytes 14.. resealed under a
//! correct header, so that mutations reach postcard and the validation instead of dying at the CRC.
//! Seeds: `fuzz/corpus/avatar_file/`, written by the host-tools test `writes_the_avatar_fuzz_seeds`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stgt_core::ik::{self, IkState};
use stgt_core::raster::{Camera, Color, Cull, ScreenVertex, Shading, Target, draw_mesh_painted};
use stgt_core::skin::{Mesh, RestPositions, rigid};
use stgt_weights::avatar::{self, AvatarView, INFLUENCES, JOINTS, WEIGHT_SUM};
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
    let n = a.vertex_count();
    assert!(n > 0);
    let _ = a.name();

    let rest: Vec<[f32; 3]> = a.positions().collect();
    assert_eq!(rest.len(), n);
    assert!(rest.iter().flatten().all(|c| c.is_finite()));
    for (v, p) in rest.iter().enumerate() {
        assert_eq!(a.position(v), Some(*p));
    }
    assert_eq!(a.position(n), None);
    let normals: Option<Vec<[f32; 3]>> = a.normals().map(Iterator::collect);
    if let Some(nr) = &normals {
        assert_eq!(nr.len(), n);
        assert!(nr.iter().flatten().all(|c| c.is_finite()));
    }

    assert!(a.lod_count() > 0);
    for l in 0..a.lod_count() {
        let t: Vec<[u16; 3]> = a.triangles(l).collect();
        assert_eq!(t.len(), a.triangle_count(l));
        assert!(!t.is_empty());
        assert!(t.iter().flatten().all(|&i| usize::from(i) < n));
    }
    assert_eq!(a.triangles(a.lod_count()).count(), 0);

    let bones = a.bones();
    assert!(!bones.is_empty());
    for (b, bone) in bones.iter().enumerate() {
        assert!(bone.parent.is_none_or(|p| usize::from(p) < b));
    }
    let (skin_bones, skin_weights): (Vec<[u8; INFLUENCES]>, Vec<[u8; INFLUENCES]>) =
        a.skin().unzip();
    assert_eq!(skin_bones.len(), n);
    for (b, w) in skin_bones.iter().zip(&skin_weights) {
        assert!(b.iter().all(|&i| usize::from(i) < bones.len()));
        assert_eq!(w.iter().map(|&x| u32::from(x)).sum::<u32>(), WEIGHT_SUM);
    }
    assert_eq!(a.joints().len(), JOINTS);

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

    let matrices: Vec<_> = bones
        .iter()
        .zip(global.iter().zip(&head))
        .map(|(b, (g, h))| rigid(*g, b.head, *h))
        .collect();
    let mesh = Mesh::new(
        RestPositions::Float(&rest),
        normals.as_deref(),
        &skin_bones,
        &skin_weights,
    )
    .unwrap();
    let mut posed = vec![[0.0f32; 3]; n];
    let mut posed_n = vec![[0.0f32; 3]; n];
    let out_n = normals.as_ref().map(|_| &mut posed_n[..]);
    mesh.skin(&matrices, &mut posed, out_n).unwrap();

    let (w, h) = (32, 24);
    let (mut color, mut depth) = (vec![0u16; w * h], vec![0u16; w * h]);
    let mut target = Target::new(w, h, Color::Rgb565(&mut color), &mut depth).unwrap();
    target.clear([0, 0, 0]);
    let b = stgt_core::raster::Bounds::of(&posed);
    let camera = Camera::frame(&b, &b, w, h, 0.05);
    let shading = Shading {
        color: [200, 160, 140],
        light: [0.3, 0.5, 1.0],
        ambient: 0.3,
        diffuse: 0.7,
        cull: Cull::Back,
    };
    let tris: Vec<[u16; 3]> = a.triangles(0).collect();
    let mut scratch = vec![ScreenVertex::default(); n];
    let normals_out = normals.as_ref().map(|_| &posed_n[..]);
    // The file's own vertex colours, when it has them (validated to one per vertex).
    let stats = draw_mesh_painted(
        &mut target,
        &camera,
        &posed,
        normals_out,
        a.colors(),
        &tris,
        &shading,
        &mut scratch,
    )
    .unwrap();
    assert_eq!(stats.drawn + stats.culled + stats.skipped, tris.len());
    assert!(stats.pixels <= w * h * tris.len());
}
