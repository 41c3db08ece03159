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
    rest: Vec<[i16; 3]>,
    rest_normals: Vec<Vec3>,
    triangles: Vec<[u16; 3]>,
    posed: Vec<Vec3>,
    posed_normals: Vec<Vec3>,
    scratch: Vec<ScreenVertex>,
    level_vertices: Vec<u16>,
    poser: Box<Poser>,
}

impl Owned {
    fn new(plan: &FramePlan, short: Option<usize>) -> Owned {
        let len = |k: usize, n: usize| if short == Some(k) { n - 1 } else { n };
        let v = plan.vertices;
        Owned {
            rest: vec![[0; 3]; len(0, v)],
            rest_normals: vec![[0.0; 3]; len(1, v)],
            triangles: vec![[0; 3]; len(2, plan.triangles)],
            posed: vec![[0.0; 3]; len(3, v)],
            posed_normals: vec![[0.0; 3]; len(4, v)],
            scratch: vec![ScreenVertex::default(); len(5, v)],
            level_vertices: vec![0; len(6, v)],
            poser: Box::new(Poser::new()),
        }
    }

    fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest: &mut self.rest,
            rest_normals: &mut self.rest_normals,
            triangles: &mut self.triangles,
            level_vertices: &mut self.level_vertices,
            posed: &mut self.posed,
            posed_normals: &mut self.posed_normals,
            scratch: &mut self.scratch,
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
            triangles: 27_036,
            pixels: W * H
        }
    );
    assert_eq!(plan.mesh_bytes(), 13_524 * 64 + 27_036 * 6);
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
        size_of::<Storage<13_524, 27_036>>(),
        plan.mesh_bytes() + size_of::<Poser>()
    );
}

#[test]
fn every_short_buffer_is_a_typed_error_before_anything_is_written() {
    let view = AvatarView::parse(AVATAR).unwrap();
    for lod in 0..view.lod_count() {
        let plan = FramePlan::for_avatar(&view, lod, W, H).unwrap();
        let v = plan.vertices;
        let needs = [v, v, plan.triangles, v, v, v, v];
        for (k, needed) in needs.into_iter().enumerate() {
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
            assert!(b.rest.iter().all(|p| *p == [0; 3]), "buffer {k}");
            assert!(b.triangles.iter().all(|t| *t == [0; 3]), "buffer {k}");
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
    let rest: Vec<Vec3> = view.positions().collect();
    let normals: Vec<Vec3> = view.normals().unwrap().collect();
    let (bones, weights): (Vec<_>, Vec<_>) = view.skin().unzip();
    let mesh = Mesh::new(
        RestPositions::Float(&rest),
        Some(&normals),
        &bones,
        &weights,
    )
    .unwrap();
    let (mut pos, mut nrm) = (vec![[0.0; 3]; rest.len()], vec![[0.0; 3]; rest.len()]);
    mesh.skin(&m, &mut pos, Some(&mut nrm)).unwrap();
    let mut a = [[0.0; 3]; JOINTS];
    ik::joint_positions(&view, &global, &head, &mut a).unwrap();
    assert_eq!(p.local(), &local[..nb]);
    // The level's vertices are the ones its triangles use, and only they are posed.
    let tris: Vec<[u16; 3]> = view.triangles(1).collect();
    let mut used: Vec<u16> = tris.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    assert_eq!(p.level_vertices(), &used[..]);
    assert!(used.len() < rest.len(), "level 1 drops vertices");
    for (v, (got, want)) in posed.iter().zip(&pos).enumerate() {
        if used.binary_search(&(v as u16)).is_ok() {
            assert!(got == want, "posed vertex {v} differs");
        } else {
            assert_eq!(
                *got, [0.0; 3],
                "vertex {v} is not the level's, so not posed"
            );
        }
    }
    assert!(a == anchors, "anchors differ");

    // The device framing of one frame: the framed anchors, up to the crown, depth over the level.
    let mut frame = Bounds::EMPTY;
    for (j, q) in a.iter().enumerate() {
        if framed(j) {
            frame.include(*q);
        }
    }
    let crown = rest.iter().map(|q| q[1]).fold(f32::NEG_INFINITY, f32::max);
    assert_eq!(p.landmarks().crown, crown);
    frame.include([a[0][0], crown, a[0][2]]);
    let level: Vec<Vec3> = used.iter().map(|&v| pos[usize::from(v)]).collect();
    let want = Camera::frame(&frame, &Bounds::of(&level), W, H, 0.06);
    assert_eq!(camera, want);

    let (mut c2, mut d2) = (vec![0u16; W * H], vec![0u16; W * H]);
    let mut t = Target::new(W, H, Color::Rgb565(&mut c2), &mut d2).unwrap();
    let mut scratch = vec![ScreenVertex::default(); rest.len()];
    let s2 = draw_posed(
        &mut t,
        &want,
        &pos,
        Some(&nrm),
        view.colors(),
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

/// An avatar file without normals is shaded with area-weighted normals of its full mesh, whatever
/// level is drawn, and the plan's triangle buffer holds that mesh.
#[test]
fn normals_are_derived_from_the_full_mesh_when_the_file_has_none() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let mut repr: AvatarRepr<'_> = view.repr().clone();
    repr.normals = None;
    let bytes = write(&repr).unwrap();
    let bare = AvatarView::parse(&bytes).unwrap();
    let lod = bare.lod_count() - 1;
    let plan = FramePlan::for_avatar(&bare, lod, W, H).unwrap();
    assert_eq!(plan.triangles, bare.triangle_count(0));
    let mut b = Owned::new(&plan, None);
    let p = Pipeline::start(&bare, lod, b.buffers()).unwrap();
    assert_eq!(p.triangles(), bare.triangle_count(lod));
    let rest: Vec<Vec3> = bare.positions().collect();
    let full: Vec<[u16; 3]> = bare.triangles(0).collect();
    let mut want = vec![[0.0; 3]; rest.len()];
    raster::vertex_normals(&rest, &full, &mut want).unwrap();
    assert!(b.rest_normals == want);
}
