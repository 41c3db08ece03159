//! The pipeline over the bundled avatar and the pose both firmware builds embed, against the
//! stages assembled by hand from `ik`, `skin` and `raster`.

use super::*;
use crate::ik::{self, IkState};
use crate::math::QUAT_IDENTITY;
use crate::raster::{Bounds, Color};
use crate::skin::{self, Mat3x4};
use stgt_weights::avatar::{AvatarRepr, MAX_BONES, write};

static AVATAR: &[u8] = include_bytes!("../../../assets/avatar.stga");
/// Frame 12 of the German fingerspelled B, planar, in avatar axes.
static FRAME: [Vec3; JOINTS] = include!("../../../firmware-sim/frame_gsg_b.rs");

const W: usize = 320;
const H: usize = 240;

/// Heap storage of a plan's sizes, `short` naming one buffer to cut by one entry.
struct Owned {
    rest_normals: Vec<Vec3>,
    posed: Vec<Vec3>,
    posed_normals: Vec<Vec3>,
    scratch: Vec<ScreenVertex>,
    chunk_rows: Vec<[i16; 2]>,
    poser: Box<Poser>,
}

impl Owned {
    fn new(plan: &FramePlan, short: Option<usize>) -> Owned {
        let len = |k: usize, n: usize| if short == Some(k) { n - 1 } else { n };
        let v = plan.vertices;
        Owned {
            rest_normals: vec![[0.0; 3]; len(0, plan.derived_normals)],
            posed: vec![[0.0; 3]; len(1, v)],
            posed_normals: vec![[0.0; 3]; len(2, v)],
            scratch: vec![ScreenVertex::default(); len(3, v)],
            chunk_rows: vec![[0; 2]; len(4, plan.chunks)],
            poser: Box::new(Poser::new()),
        }
    }

    fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest_normals: &mut self.rest_normals,
            posed: &mut self.posed,
            posed_normals: &mut self.posed_normals,
            scratch: &mut self.scratch,
            chunk_rows: &mut self.chunk_rows,
            poser: &mut self.poser,
        }
    }
}

fn lifted() -> [Vec3; JOINTS] {
    let view = AvatarView::parse(AVATAR).unwrap();
    let mut out = [[0.0; 3]; JOINTS];
    ik::lift_planar(&view, &FRAME, &mut out);
    out
}

#[test]
fn the_plan_is_the_bundled_avatars_size() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let plan = FramePlan::for_avatar(&view, 0, W, H).unwrap();
    assert_eq!(
        plan,
        FramePlan {
            vertices: 13_524,
            chunks: 1_690,
            derived_normals: 0,
            width: W,
            height: H,
        }
    );
    // Posed position and normal, projected vertex, and the band index's rows per 16 triangles:
    // nothing of the rest mesh is copied.
    assert_eq!(plan.mesh_bytes(), 13_524 * 44 + 1_690 * 4);
    assert_eq!(plan.pixels(), W * H);
    // A band of 48 rows: RGB565 and depth, 61,440 bytes.
    assert_eq!(plan.band_bytes(48), 61_440);
    assert_eq!(plan.band_rows(64 * 1024), 51);
    // Each lower level skins its own, smaller vertex set.
    let counts: Vec<usize> = (0..view.lod_count())
        .map(|l| FramePlan::for_avatar(&view, l, W, H).unwrap().vertices)
        .collect();
    assert!(counts.windows(2).all(|w| w[1] < w[0]), "{counts:?}");
    let lods = view.lod_count();
    assert_eq!(
        FramePlan::for_avatar(&view, lods, W, H),
        Err(Error::CapacityExceeded {
            needed: lods + 1,
            max: lods
        })
    );
    assert_eq!(
        FramePlan::for_avatar(&view, 0, 0, H),
        Err(Error::FramebufferSize {
            width: 0,
            height: H
        })
    );
    // The owning storage holds exactly the plan's bytes and the poser.
    assert_eq!(
        size_of::<StaticStorage<13_524, 1_690, 0>>(),
        plan.mesh_bytes() + size_of::<Poser>()
    );
}

#[test]
fn every_short_buffer_is_a_typed_error_before_anything_is_written() {
    let view = AvatarView::parse(AVATAR).unwrap();
    for lod in 0..view.lod_count() {
        let plan = FramePlan::for_avatar(&view, lod, W, H).unwrap();
        let v = plan.vertices;
        let needs = [plan.derived_normals, v, v, v, plan.chunks];
        for (k, needed) in needs.into_iter().enumerate() {
            if needed == 0 {
                continue;
            }
            let mut b = Owned::new(&plan, Some(k));
            let r = Pipeline::start(&view, lod, b.buffers()).map(|_| ());
            assert_eq!(
                r,
                Err(Error::CapacityExceeded {
                    needed,
                    max: needed - 1
                }),
                "lod {lod} buffer {k}"
            );
            assert!(b.posed.iter().all(|p| *p == [0.0; 3]), "buffer {k}");
        }
    }
}

/// The pipeline computes exactly what the stages called one by one compute, with the rest mesh
/// dequantised to f32 first (as the host once held it): the quantised skinning path is bit for bit
/// the float one, and the pixels are the same.
#[test]
fn the_pipeline_is_the_stages_bit_for_bit() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let joints = lifted();
    let plan = FramePlan::for_avatar(&view, 1, W, H).unwrap();
    let mut b = Owned::new(&plan, None);
    let mut p = Pipeline::start(&view, 1, b.buffers()).unwrap();
    p.pose(&joints).unwrap();
    let mut fit = Fit::new(p.landmarks(), Framing::DEVICE);
    p.fit(&mut fit);
    let camera = fit.camera(W, H);
    let (mut color, mut depth) = (vec![0u16; W * H], vec![0u16; W * H]);
    let stats = {
        let mut t = Target::new(W, H, Color::Rgb565(&mut color), &mut depth).unwrap();
        p.draw(&camera, &mut t).unwrap()
    };
    assert!(stats.pixels > 10_000, "{stats:?}");
    let anchors = *p.anchors();
    let posed = p.posed().to_vec();

    // By hand.
    let nb = view.bones().len();
    let mut state = IkState::new();
    let mut local = [QUAT_IDENTITY; MAX_BONES];
    let (mut global, mut head) = (local, [[0.0; 3]; MAX_BONES]);
    ik::solve(&view, &joints, &mut state, &mut local).unwrap();
    ik::forward(&view, &local, &mut global, &mut head).unwrap();
    let m: Vec<Mat3x4> = (0..nb)
        .map(|k| skin::rigid(global[k], view.bones()[k].head, head[k]))
        .collect();
    let level = view.level(1).unwrap();
    let rest: Vec<Vec3> = level.positions().collect();
    let normals: Vec<Vec3> = level.normals().unwrap().collect();
    let (bones, weights): (Vec<_>, Vec<_>) = level.skin().unzip();
    let mesh = Mesh::new(
        RestPositions::Float(&rest),
        Some(RestNormals::Float(&normals)),
        &bones,
        &weights,
    )
    .unwrap();
    let (mut pos, mut nrm) = (vec![[0.0; 3]; rest.len()], vec![[0.0; 3]; rest.len()]);
    mesh.skin(&m, &mut pos, Some(&mut nrm)).unwrap();
    let mut a = [[0.0; 3]; JOINTS];
    ik::joint_positions(&view, &global, &head, &mut a).unwrap();
    assert_eq!(p.local(), &local[..nb]);
    // The level has its own vertices, fewer than the full mesh, and all of them are posed.
    assert!(
        rest.len() < view.full().vertex_count(),
        "level 1 drops vertices"
    );
    assert!(posed == pos, "posed vertices differ");
    assert!(a == anchors, "anchors differ");

    // The device framing of one frame: the framed anchors, up to the crown, depth over the level.
    let mut frame = Bounds::EMPTY;
    for (j, q) in a.iter().enumerate() {
        if framed(j) {
            frame.include(*q);
        }
    }
    // The crown is the full mesh's, so every level is framed alike.
    let crown = view
        .full()
        .positions()
        .map(|q| q[1])
        .fold(f32::NEG_INFINITY, f32::max);
    assert_eq!(p.landmarks().crown, crown);
    frame.include([a[0][0], crown, a[0][2]]);
    let want = Camera::frame(&frame, &Bounds::of(&pos), W, H, 0.06);
    assert_eq!(camera, want);

    let (mut c2, mut d2) = (vec![0u16; W * H], vec![0u16; W * H]);
    let mut t = Target::new(W, H, Color::Rgb565(&mut c2), &mut d2).unwrap();
    let mut scratch = vec![ScreenVertex::default(); rest.len()];
    let tris: Vec<[u16; 3]> = level.triangles().collect();
    let s2 = draw_posed(
        &mut t,
        &want,
        &pos,
        Some(&nrm),
        level.colors(),
        &tris,
        &mut scratch,
    )
    .unwrap();
    assert_eq!(stats, s2);
    assert!(color == c2, "pixels differ");

    // A reset pipeline repeats itself; an unreset one carries the IK state (same pose: same result).
    p.reset();
    p.pose(&joints).unwrap();
    assert!(p.posed() == &posed[..]);
}

/// A clip's fit is the union of its frames', centred on the first nose, down to the chest line.
#[test]
fn the_clip_framing_reaches_the_chest_and_centres_the_face() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let plan = FramePlan::for_avatar(&view, 2, W, H).unwrap();
    let mut b = Owned::new(&plan, None);
    let mut p = Pipeline::start(&view, 2, b.buffers()).unwrap();
    p.pose(&lifted()).unwrap();
    let mut clip = Fit::new(p.landmarks(), Framing::CLIP);
    p.fit(&mut clip);
    let cam = clip.camera(W, H);
    let nose = p.anchors()[crate::graph::NOSE];
    // The face is in the middle column of the image.
    let ([x, _], _) = cam.project(nose);
    assert!((x - W as f32 / 2.0).abs() < 1.0, "{x}");
    let chest = view
        .bones()
        .iter()
        .find(|b| b.name == "spine_03")
        .unwrap()
        .head[1];
    let ([_, y], _) = cam.project([nose[0], chest, nose[2]]);
    assert!(y <= H as f32 && y > 0.8 * H as f32, "chest line at row {y}");
}

/// An avatar file without normals is shaded with area-weighted normals of the level's own
/// triangles, held in the plan's rest-normal buffer.
#[test]
fn normals_are_derived_from_the_level_when_the_file_has_none() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let mut repr: AvatarRepr<'_> = view.repr().clone();
    for level in repr.levels.iter_mut() {
        level.normals = None;
    }
    let bytes = write(&repr).unwrap();
    let bare = AvatarView::parse(&bytes).unwrap();
    let lod = bare.lod_count() - 1;
    let level = bare.level(lod).unwrap();
    let plan = FramePlan::for_avatar(&bare, lod, W, H).unwrap();
    assert_eq!(plan.derived_normals, level.vertex_count());
    let mut b = Owned::new(&plan, None);
    let p = Pipeline::start(&bare, lod, b.buffers()).unwrap();
    assert_eq!(p.triangles(), level.triangle_count());
    let rest: Vec<Vec3> = level.positions().collect();
    let tris: Vec<[u16; 3]> = level.triangles().collect();
    let mut want = vec![[0.0; 3]; rest.len()];
    raster::vertex_normals(&rest, &tris[..], &mut want).unwrap();
    assert!(b.rest_normals == want);
}

/// Drawing in bands of any height writes exactly the whole image's pixels, band by band, with
/// the same stats, at every level, in both pixel formats.
#[test]
fn bands_are_the_whole_image_byte_for_byte() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let joints = lifted();
    for lod in 0..view.lod_count() {
        let plan = FramePlan::for_avatar(&view, lod, W, H).unwrap();
        let mut b = Owned::new(&plan, None);
        let mut p = Pipeline::start(&view, lod, b.buffers()).unwrap();
        p.pose(&joints).unwrap();
        let mut fit = Fit::new(p.landmarks(), Framing::DEVICE);
        p.fit(&mut fit);
        let camera = fit.camera(W, H);
        let (mut whole, mut depth) = (vec![0u8; 3 * W * H], vec![0u16; W * H]);
        let want = {
            let mut t = Target::new(W, H, Color::Rgb888(&mut whole), &mut depth).unwrap();
            p.draw(&camera, &mut t).unwrap()
        };
        let (mut whole565, mut depth) = (vec![0u16; W * H], vec![0u16; W * H]);
        let want565 = {
            let mut t = Target::new(W, H, Color::Rgb565(&mut whole565), &mut depth).unwrap();
            p.draw(&camera, &mut t).unwrap()
        };
        assert_eq!(want, want565);
        for rows in [1, 7, 48, 51, 239] {
            let (mut band, mut bd) = (vec![0u8; 3 * W * rows], vec![0u16; W * rows]);
            let mut out = vec![0u8; 3 * W * H];
            let mut next = 0;
            let got = {
                let mut t = Target::band(W, H, rows, Color::Rgb888(&mut band), &mut bd).unwrap();
                p.draw_banded(&camera, &mut t, |t| {
                    assert_eq!(t.top(), next, "bands in order");
                    let px = t.rgb888().unwrap();
                    out[3 * W * t.top()..][..px.len()].copy_from_slice(px);
                    next = t.top() + t.rows();
                })
                .unwrap()
            };
            assert_eq!(next, H, "lod {lod}, {rows} rows: every row handed over");
            assert_eq!(got, want, "lod {lod}, {rows} rows: stats");
            assert!(out == whole, "lod {lod}, {rows} rows: pixels differ");

            let (mut band, mut bd) = (vec![0u16; W * rows], vec![0u16; W * rows]);
            let mut out = vec![0u16; W * H];
            let got = {
                let mut t = Target::band(W, H, rows, Color::Rgb565(&mut band), &mut bd).unwrap();
                p.draw_banded(&camera, &mut t, |t| {
                    let px = t.rgb565().unwrap();
                    out[W * t.top()..][..px.len()].copy_from_slice(px);
                })
                .unwrap()
            };
            assert_eq!(got, want, "lod {lod}, {rows} rows: RGB565 stats");
            assert!(
                out == whole565,
                "lod {lod}, {rows} rows: RGB565 pixels differ"
            );
        }
    }
}
