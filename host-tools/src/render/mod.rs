//! `host-tools render`: a `.pose` clip as skeleton and skinned avatar side by side, as an animated
//! GIF at the clip's frame rate (and optionally one PNG per frame).
//!
//! Every avatar pixel comes from `stgt_core::avatar`, the avatar-frame pipeline a device runs,
//! through [`pipeline`], which `sign` draws with too; this module reads files.

pub mod avatar;
pub mod glb;
pub mod pipeline;
pub mod scene;
pub mod synthetic;

use std::path::Path;

use crate::output::{Rgb, RgbImage};
use anyhow::{Context, Result};

use scene::{EdgeGroup, Panel};
use stgt_core::graph::JOINTS;
use stgt_core::graph::edges::{LEFT_HAND_EDGES, RIGHT_HAND_EDGES, UPPER_LIMB_EDGES, WRIST_TIES};
use stgt_core::raster::Bounds;
use stgt_weights::avatar::AvatarView;

use crate::pose::{Pose, layout};

/// Whether to rebuild a clip's depth before IK (see [`lift_clip`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Lift {
    /// Lift when the clip's depth spread is under 5 % of the shoulder width.
    #[default]
    Auto,
    /// Always lift.
    On,
    /// Never lift: the clip's z as recorded.
    Off,
}

/// A clip whose [`depth_spread`] is below this is treated as planar. The fixture clips (MediaPipe
/// Holistic, whose pose z is nearly constant once mapped to the 50 joints) measure 0.7–1.4 %, so
/// their arms fold into the image plane; the same clips lifted measure 60 %, and a signer with
/// real depth reaches 30 % or more of the shoulder width towards the camera (hands in front of
/// the chest), so 5 % separates the two with a wide gap either side.
pub const PLANAR_SPREAD: f32 = 0.05;

/// Median over frames of the z range of the arm and hand joints divided by the image-plane
/// shoulder width; `None` when no frame has both shoulders and two other joints.
pub fn depth_spread(frames: &[[[f32; 3]; JOINTS]]) -> Option<f32> {
    use stgt_core::graph::{L_SHOULDER, R_SHOULDER};
    let mut spreads: Vec<f32> = frames
        .iter()
        .filter_map(|f| {
            let (l, r) = (f[L_SHOULDER], f[R_SHOULDER]);
            let width = ((l[0] - r[0]).powi(2) + (l[1] - r[1]).powi(2)).sqrt();
            let z: Vec<f32> = f[R_SHOULDER..]
                .iter()
                .map(|p| p[2])
                .filter(|z| z.is_finite())
                .collect();
            let lo = z.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = z.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let s = (hi - lo) / width;
            (z.len() >= 4 && s.is_finite()).then_some(s)
        })
        .collect();
    if spreads.is_empty() {
        return None;
    }
    spreads.sort_by(f32::total_cmp);
    spreads.get(spreads.len() / 2).copied()
}

/// The frames IK should see: `frames` with depth rebuilt by `stgt_core::ik::lift_planar` when
/// `mode` says so (for [`Lift::Auto`]: when [`depth_spread`] is below [`PLANAR_SPREAD`] or cannot
/// be measured), else unchanged. Also says whether it lifted.
pub fn lift_clip(
    view: &AvatarView<'_>,
    frames: &[[[f32; 3]; JOINTS]],
    mode: Lift,
) -> (Vec<[[f32; 3]; JOINTS]>, bool) {
    let lift = match mode {
        Lift::On => true,
        Lift::Off => false,
        Lift::Auto => depth_spread(frames).is_none_or(|s| s < PLANAR_SPREAD),
    };
    if !lift {
        return (frames.to_vec(), false);
    }
    let out = frames
        .iter()
        .map(|f| {
            let mut o = [[0.0; 3]; JOINTS];
            stgt_core::ik::lift_planar(view, f, &mut o);
            o
        })
        .collect();
    (out, true)
}

/// A clip as 50 joints per frame in avatar axes (y up, +z towards the viewer, +x the signer's
/// left); missing joints are NaN, so the rasterizer skips them.
#[derive(Debug, Clone)]
pub struct Clip {
    /// Frames per second.
    pub fps: f32,
    /// Joints per frame.
    pub frames: Vec<[[f32; 3]; JOINTS]>,
}

impl Clip {
    /// Reads a 50-joint `.pose`, or maps a MediaPipe/OpenPose one to the 50 joints first.
    pub fn read(path: &Path) -> Result<Clip> {
        let pose = Pose::read(path)?;
        let pose = if pose.header.component_offset(layout::COMPONENT).is_some() {
            pose
        } else {
            layout::convert(&pose)
                .with_context(|| format!("mapping {} to 50 joints", path.display()))?
        };
        Clip::from_pose(&pose).with_context(|| path.display().to_string())
    }

    /// The clip of a 50-joint pose (image axes, as `.pose` files hold it) in avatar axes; joints
    /// with confidence 0 become NaN.
    pub fn from_pose(pose: &Pose) -> Result<Clip> {
        anyhow::ensure!(
            pose.points() == JOINTS && pose.people > 0,
            "expected {JOINTS} joints of at least one person, found {} points, {} people",
            pose.points(),
            pose.people
        );
        let frames = (0..pose.frames)
            .map(|f| {
                std::array::from_fn(|j| {
                    let p = pose.point(f, 0, j);
                    if pose.conf(f, 0, j) > 0.0 {
                        let c = |k: usize| p.get(k).copied().unwrap_or(0.0);
                        stgt_core::ik::from_image_axes([c(0), c(1), c(2)])
                    } else {
                        [f32::NAN; 3]
                    }
                })
            })
            .collect();
        Ok(Clip {
            fps: pose.fps,
            frames,
        })
    }
}

/// Bounds of the joints the upper-body framing keeps in view (`stgt_core::avatar::framed`: head,
/// shoulders, wrists and hands) over all frames, for the skeleton panel; lines to joints outside
/// the panel are clipped, not dropped.
pub fn framing_bounds<'a>(frames: impl Iterator<Item = &'a [[f32; 3]; JOINTS]>) -> Bounds {
    let mut b = Bounds::EMPTY;
    for f in frames {
        for (j, p) in f.iter().enumerate() {
            if stgt_core::avatar::framed(j) {
                b.include(*p);
            }
        }
    }
    b
}

/// Bones of the overlay: upper body and wrist ties, then each hand in its colour.
pub fn skeleton_groups() -> [EdgeGroup<'static>; 3] {
    const BODY: [(u8, u8); UPPER_LIMB_EDGES.len() + WRIST_TIES.len()] = {
        let mut e = [(0u8, 0u8); UPPER_LIMB_EDGES.len() + WRIST_TIES.len()];
        let mut i = 0;
        while i < UPPER_LIMB_EDGES.len() {
            e[i] = UPPER_LIMB_EDGES[i];
            i += 1;
        }
        let mut k = 0;
        while k < WRIST_TIES.len() {
            e[i + k] = WRIST_TIES[k];
            k += 1;
        }
        e
    };
    [
        (&BODY, scene::BODY_COLOR),
        (&LEFT_HAND_EDGES, scene::LEFT_COLOR),
        (&RIGHT_HAND_EDGES, scene::RIGHT_COLOR),
    ]
}

/// Panels side by side (left to right) into one image.
pub fn compose(panels: &[&Panel]) -> RgbImage {
    let h = panels.iter().map(|p| p.height).max().unwrap_or(0);
    let w: usize = panels.iter().map(|p| p.width).sum();
    let mut img = RgbImage::new(w as u32, h as u32);
    let mut x0 = 0usize;
    for p in panels {
        for y in 0..p.height {
            let row = &p.rgb[3 * y * p.width..3 * (y + 1) * p.width];
            for (x, px) in row.chunks_exact(3).enumerate() {
                img.put_pixel((x0 + x) as u32, y as u32, Rgb([px[0], px[1], px[2]]));
            }
        }
        x0 += p.width;
    }
    img
}

#[cfg(test)]
mod tests {
    use super::scene::*;
    use super::*;
    use std::path::PathBuf;
    use stgt_core::raster::{Camera, draw_lines};

    /// The Czech fingerspelled B: both hands tracked in all 24 frames (fixtures README).
    pub(crate) fn cse_clip() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/lexicon/cse/fs-stsdafad7fc279aada048e3402108d3c33f.pose")
    }

    #[test]
    fn real_clip_skeleton_panel_shows_both_hands() {
        let clip = Clip::read(&cse_clip()).unwrap();
        assert_eq!((clip.frames.len(), clip.fps), (24, 25.0));
        let b = bounds_over(clip.frames.iter().map(|f| &f[..]));
        let cam = Camera::frame(&framing_bounds(clip.frames.iter()), &b, 320, 240, 0.08);
        let groups = skeleton_groups();
        let mut panel = Panel::new(320, 240);
        for joints in &clip.frames {
            {
                let mut t = panel.target().unwrap();
                t.clear(BACKGROUND);
                // Every bone of both hands is drawn in every frame (all 21 points tracked, in frame).
                for (edges, color) in &groups {
                    let n = draw_lines(&mut t, &cam, joints, edges, *color, 0).unwrap();
                    assert_eq!(n, edges.len());
                }
            }
            // The signer's left hand (orange) appears on the image's right half (a thumb may cross
            // the midline when the hands meet at the chin).
            let (mut left_half, mut right_half) = (0, 0);
            for (i, p) in panel.rgb.chunks_exact(3).enumerate() {
                if p == LEFT_COLOR {
                    if i % 320 >= 160 {
                        right_half += 1;
                    } else {
                        left_half += 1;
                    }
                }
            }
            assert!(right_half > 4 * left_half, "{left_half} {right_half}");
        }
    }

    /// Issue 22's banded drawing on every fixture clip, every level and every frame: the 48-row
    /// bands a 1 MiB device draws hold exactly the pixels of the whole image, with the same stats.
    #[test]
    fn bands_draw_every_fixture_clip_and_level_as_the_whole_image() {
        use stgt_core::raster::{Color, Target};
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let bytes = std::fs::read(root.join("assets/avatar.stga")).unwrap();
        let view = AvatarView::parse(&bytes).unwrap();
        let (w, h, rows) = (320usize, 240usize, 48usize);
        let mut clips = 0;
        for language in std::fs::read_dir(root.join("tests/fixtures/lexicon")).unwrap() {
            let dir = language.unwrap().path();
            if !dir.is_dir() {
                continue;
            }
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_none_or(|e| e != "pose") {
                    continue;
                }
                clips += 1;
                let clip = Clip::read(&path).unwrap();
                let (targets, _) = lift_clip(&view, &clip.frames, Lift::Auto);
                for lod in 0..view.lod_count() {
                    let plan = stgt_core::avatar::FramePlan::for_avatar(&view, lod, w, h).unwrap();
                    let mut buffers = avatar_buffers(&plan);
                    let mut avatar =
                        stgt_core::avatar::Pipeline::start(&view, lod, buffers.buffers()).unwrap();
                    let camera = pipeline::fit_clip(&mut avatar, &targets, w, h).unwrap();
                    let (mut whole, mut depth) = (vec![0u16; w * h], vec![0u16; w * h]);
                    let (mut band, mut band_depth) = (vec![0u16; w * rows], vec![0u16; w * rows]);
                    let mut joined = vec![0u16; w * h];
                    for (f, t) in targets.iter().enumerate() {
                        avatar.pose(t).unwrap();
                        let want = {
                            let mut t =
                                Target::new(w, h, Color::Rgb565(&mut whole), &mut depth).unwrap();
                            avatar.draw(&camera, &mut t).unwrap()
                        };
                        let got = {
                            let mut t =
                                Target::band(w, h, rows, Color::Rgb565(&mut band), &mut band_depth)
                                    .unwrap();
                            avatar
                                .draw_banded(&camera, &mut t, |b| {
                                    let px = b.rgb565().unwrap();
                                    joined[w * b.top()..][..px.len()].copy_from_slice(px);
                                })
                                .unwrap()
                        };
                        let what = format!("{} LOD {lod} frame {f}", path.display());
                        assert_eq!(got, want, "{what}: stats");
                        assert!(joined == whole, "{what}: pixels");
                    }
                }
            }
        }
        assert_eq!(clips, 5, "the fixture lexicon's clips");
    }

    /// The German fingerspelled B (right hand raised beside the face) and the bundled avatar.
    fn gsg_b_and_avatar() -> (Clip, Vec<u8>) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let clip = Clip::read(
            &root.join("tests/fixtures/lexicon/gsg/fs-sts86d87f59bbff3a98936e97b0f0f78a4c.pose"),
        )
        .unwrap();
        (
            clip,
            std::fs::read(root.join("assets/avatar.stga")).unwrap(),
        )
    }

    #[test]
    fn real_avatar_shows_the_raised_flat_hand_of_a_b() {
        // German fingerspelled B: the right hand raised beside the face, fingers extended.
        let (clip, bytes) = gsg_b_and_avatar();
        let view = AvatarView::parse(&bytes).unwrap();
        let (w, h) = (320usize, 240usize);
        let (targets, lifted) = lift_clip(&view, &clip.frames, Lift::Auto);
        assert!(lifted);
        let plan = stgt_core::avatar::FramePlan::for_avatar(&view, 0, w, h).unwrap();
        let mut buffers = avatar_buffers(&plan);
        let mut avatar = stgt_core::avatar::Pipeline::start(&view, 0, buffers.buffers()).unwrap();
        let camera = pipeline::fit_clip(&mut avatar, &targets, w, h).unwrap();
        let f = 12;
        for t in &targets[..=f] {
            avatar.pose(t).unwrap();
        }
        let mut panel = Panel::new(w, h);
        let stats = avatar.draw(&camera, &mut panel.target().unwrap()).unwrap();
        assert!(stats.pixels > 10_000, "{stats:?}");
        let at = |p: [f32; 3]| {
            let ([x, y], _) = camera.project(p);
            let (x, y) = (x as usize, y as usize);
            let px = &panel.rgb[3 * (y * w + x)..3 * (y * w + x) + 3];
            (y, px != BACKGROUND)
        };
        let anchors = avatar.anchors();
        let (shoulder_y, _) = at(anchors[stgt_core::graph::R_SHOULDER]);
        // Index, middle, ring and pinky PIP joints of the signer's right hand: each lies on drawn
        // avatar skin, above the shoulder line (the fingers point up).
        for pip in [6, 10, 14, 18] {
            let (y, covered) = at(anchors[stgt_core::graph::R_HAND + pip]);
            assert!(covered, "finger joint {pip} not on the avatar");
            assert!(
                y < shoulder_y,
                "finger joint {pip} at row {y}, shoulder {shoulder_y}"
            );
        }
    }

    /// Issue 22: the coarsest level keeps the signing hand readable. In the B's frame 12 at
    /// 320 × 240, the hand's drawn pixels (inside the box of its 21 anchors, 3 px around) span at
    /// least 40 rows at LOD 0 and at LOD 2, every finger's joints lie on drawn skin at both, and
    /// LOD 2 covers at least 90 % of LOD 0's hand pixels.
    #[test]
    fn the_lowest_level_keeps_the_signing_hand() {
        let (clip, bytes) = gsg_b_and_avatar();
        let view = AvatarView::parse(&bytes).unwrap();
        let (w, h) = (320usize, 240usize);
        let (targets, _) = lift_clip(&view, &clip.frames, Lift::Auto);
        let camera = pipeline::camera_for(&view, &targets, w, h).unwrap();
        let lowest = view.lod_count() - 1;
        let mut measured = Vec::new();
        for lod in [0, lowest] {
            let plan = stgt_core::avatar::FramePlan::for_avatar(&view, lod, w, h).unwrap();
            let mut buffers = avatar_buffers(&plan);
            let mut avatar =
                stgt_core::avatar::Pipeline::start(&view, lod, buffers.buffers()).unwrap();
            for t in &targets[..=12] {
                avatar.pose(t).unwrap();
            }
            let mut panel = Panel::new(w, h);
            avatar.draw(&camera, &mut panel.target().unwrap()).unwrap();
            let hand = &avatar.anchors()[stgt_core::graph::R_HAND..stgt_core::graph::R_HAND + 21];
            let px: Vec<[f32; 2]> = hand.iter().map(|&p| camera.project(p).0).collect();
            let (x0, x1) = px
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
            let (y0, y1) = px
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
            let clampx = |v: f32| (v.max(0.0) as usize).min(w - 1);
            let clampy = |v: f32| (v.max(0.0) as usize).min(h - 1);
            let covered =
                |x: usize, y: usize| panel.rgb[3 * (y * w + x)..3 * (y * w + x) + 3] != BACKGROUND;
            let (mut rows, mut pixels) = (Vec::new(), 0usize);
            for y in clampy(y0 - 3.0)..=clampy(y1 + 3.0) {
                let n = (clampx(x0 - 3.0)..=clampx(x1 + 3.0))
                    .filter(|&x| covered(x, y))
                    .count();
                if n > 0 {
                    rows.push(y);
                }
                pixels += n;
            }
            let span = rows.last().unwrap() - rows.first().unwrap() + 1;
            // Every finger's knuckle, PIP and DIP (5–7, 9–11, 13–15, 17–19; a tip anchor sits on
            // the skin's edge, where a pixel centre may miss it).
            for (k, p) in px.iter().enumerate().skip(5).filter(|(k, _)| k % 4 != 0) {
                assert!(
                    covered(clampx(p[0]), clampy(p[1])),
                    "LOD {lod}: hand point {k} not drawn"
                );
            }
            eprintln!("LOD {lod}: hand spans {span} rows, {pixels} pixels");
            assert!(span >= 40, "LOD {lod}: the hand spans {span} rows");
            measured.push(pixels);
        }
        assert!(
            measured[1] * 10 >= measured[0] * 9,
            "LOD {lowest} keeps {} of LOD 0's {} hand pixels",
            measured[1],
            measured[0]
        );
    }

    /// German W (index, middle and ring finger spread, a real lexicon clip): at LOD 0 and at the
    /// lowest level, 320×240, each of the three fingers is drawn and at least 2 px of background
    /// lie between neighbouring fingers: decimation keeps the fingers apart.
    #[test]
    fn the_lowest_level_keeps_spread_fingers_apart() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let clip = Clip::read(&root.join("tests/fixtures/spread-hand/gsg-w.pose")).unwrap();
        let bytes = std::fs::read(root.join("assets/avatar.stga")).unwrap();
        let view = AvatarView::parse(&bytes).unwrap();
        let (w, h) = (320usize, 240usize);
        let (targets, _) = lift_clip(&view, &clip.frames, Lift::Auto);
        let camera = pipeline::camera_for(&view, &targets, w, h).unwrap();
        // Frame 12 of 31: the W held, fingers spread.
        let hold = 12;
        for lod in [0, view.lod_count() - 1] {
            let plan = stgt_core::avatar::FramePlan::for_avatar(&view, lod, w, h).unwrap();
            let mut buffers = avatar_buffers(&plan);
            let mut avatar =
                stgt_core::avatar::Pipeline::start(&view, lod, buffers.buffers()).unwrap();
            for t in &targets[..=hold] {
                avatar.pose(t).unwrap();
            }
            let mut panel = Panel::new(w, h);
            avatar.draw(&camera, &mut panel.target().unwrap()).unwrap();
            let hand = &avatar.anchors()[stgt_core::graph::R_HAND..stgt_core::graph::R_HAND + 21];
            let px: Vec<[f32; 2]> = hand.iter().map(|&p| camera.project(p).0).collect();
            let covered = |p: [f32; 2]| {
                let (x, y) = (p[0].round() as usize, p[1].round() as usize);
                x < w && y < h && panel.rgb[3 * (y * w + x)..3 * (y * w + x) + 3] != BACKGROUND
            };
            // Between each finger's PIP (6, 10, 14) and DIP (7, 11, 15): inside the finger, and
            // low enough that fingers held together touch there (near the tips, rounded
            // fingertips leave notches even in a closed hand).
            let near_tip: Vec<[f32; 2]> = [6, 10, 14]
                .iter()
                .map(|&k| {
                    [
                        (px[k][0] + px[k + 1][0]) / 2.0,
                        (px[k][1] + px[k + 1][1]) / 2.0,
                    ]
                })
                .collect();
            for (finger, &p) in ["index", "middle", "ring"].iter().zip(&near_tip) {
                assert!(
                    covered(p),
                    "LOD {lod}: the {finger} finger is not drawn at {p:?}"
                );
            }
            for pair in near_tip.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let gap = (0..=20)
                    .map(|i| {
                        let f = i as f32 / 20.0;
                        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
                    })
                    .filter(|&p| !covered(p))
                    .count();
                // Background along the line, in pixels: about 5 px between these spread
                // fingers, about 1 px between the same fingers of a B (held together), which
                // fails this bar.
                let length = (b[0] - a[0]).hypot(b[1] - a[1]);
                let gap_px = gap as f32 / 21.0 * length;
                eprintln!("LOD {lod}: {a:?} to {b:?}: {gap_px:.1} px background");
                assert!(
                    gap_px >= 2.0,
                    "LOD {lod}: {gap_px:.1} px between fingers at {a:?}, {b:?}"
                );
            }
        }
    }

    /// Every fixture clip is planar (their z carries no depth), and a lifted clip is not: `auto`
    /// lifts the recordings once and would leave data with real depth alone.
    #[test]
    fn fixture_clips_are_planar_and_lifted_ones_are_not() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let bytes = std::fs::read(root.join("assets/avatar.stga")).unwrap();
        let view = AvatarView::parse(&bytes).unwrap();
        let mut clips: Vec<PathBuf> = Vec::new();
        for lang in std::fs::read_dir(root.join("tests/fixtures/lexicon")).unwrap() {
            let lang = lang.unwrap().path();
            if lang.is_dir() {
                for f in std::fs::read_dir(&lang).unwrap() {
                    let f = f.unwrap().path();
                    if f.extension().is_some_and(|e| e == "pose") {
                        clips.push(f);
                    }
                }
            }
        }
        assert_eq!(clips.len(), 5);
        for p in &clips {
            let clip = Clip::read(p).unwrap();
            let flat = depth_spread(&clip.frames).unwrap();
            let (lifted, did) = lift_clip(&view, &clip.frames, Lift::Auto);
            let deep = depth_spread(&lifted).unwrap();
            eprintln!("{}: spread {flat:.4} -> {deep:.4}", p.display());
            assert!(did && flat < PLANAR_SPREAD, "{}: {flat}", p.display());
            assert!(deep > 2.0 * PLANAR_SPREAD, "{}: {deep}", p.display());
            assert!(!lift_clip(&view, &lifted, Lift::Auto).1);
            assert!(!lift_clip(&view, &clip.frames, Lift::Off).1);
        }
    }

    /// The pose both firmware builds embed (`firmware-sim/frame_gsg_b.rs`) is frame 12 of the German
    /// fingerspelled B in avatar axes as `Clip::read` gives it (planar: the firmware lifts it
    /// itself). Rewritten with `STGT_WRITE_SEEDS=1`, else compared byte for byte.
    #[test]
    fn firmware_frame_table_is_gsg_b_frame_12() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let clip = Clip::read(
            &root.join("tests/fixtures/lexicon/gsg/fs-sts86d87f59bbff3a98936e97b0f0f78a4c.pose"),
        )
        .unwrap();
        let mut text = String::from(
            "// Frame 12 of tests/fixtures/lexicon/gsg/fs-sts86d87f59bbff3a98936e97b0f0f78a4c.pose (German\n\
             // fingerspelled B, right hand raised beside the face, fingers up), the 50 joints in avatar axes\n\
             // (y up, +z towards the viewer, +x the signer's left), as an expression for `include!`.\n\
             // Generated by the host-tools test `firmware_frame_table_is_gsg_b_frame_12`\n\
             // (`STGT_WRITE_SEEDS=1 cargo test --release -p host-tools --lib firmware_frame`); do not edit.\n[\n",
        );
        for p in &clip.frames[12] {
            if p.iter().all(|c| c.is_finite()) {
                text += &format!("    [{:?}, {:?}, {:?}],\n", p[0], p[1], p[2]);
            } else {
                text += "    [f32::NAN; 3],\n";
            }
        }
        text += "]\n";
        let path = root.join("firmware-sim/frame_gsg_b.rs");
        if std::env::var_os("STGT_WRITE_SEEDS").is_some() {
            std::fs::write(&path, &text).unwrap();
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    }

    #[test]
    fn synthetic_arm_renders_lit_and_bent() {
        let mesh = synthetic::arm(24, 32);
        let view = mesh.view().unwrap();
        let mut work = Work::new(mesh.rest.len());
        let mut frames = Vec::new();
        let mut covered = Vec::new();
        for k in 0..4 {
            let a = 0.4 * k as f32;
            let (m, heads) = synthetic::pose([0.0, a, a]);
            skin(&view, &m, &mut work).unwrap();
            let b = Bounds::of(&work.posed);
            let cam = Camera::frame(&b, &b, 160, 120, 0.1);
            let mut panel = Panel::new(160, 120);
            {
                let mut t = panel.target().unwrap();
                let s = draw_avatar(&mut t, &cam, &mesh.triangles, true, &mesh.colors, &mut work)
                    .unwrap();
                assert_eq!(s.skipped, 0);
                assert!(s.culled > 0 && s.drawn > 0);
                let bones: Vec<[f32; 3]> = heads.to_vec();
                let edges = [(0u8, 1u8), (1, 2)];
                let groups = [(&edges[..], LEFT_COLOR)];
                draw_skeleton(&mut t, &cam, &bones, &Skeleton { groups: &groups }).unwrap();
            }
            covered.push(
                panel
                    .rgb
                    .chunks_exact(3)
                    .filter(|p| *p != BACKGROUND)
                    .count(),
            );
            frames.push(compose(&[&panel]));
        }
        // Every frame shows a substantial arm.
        assert!(covered.iter().all(|&c| c > 1000), "{covered:?}");
        let dir = std::env::temp_dir().join("stgt-render-test");
        let mut gif = crate::output::GifSink::create(&dir.join("arm.gif"), 25.0).unwrap();
        let mut pngs = crate::output::PngSink::create(&dir).unwrap();
        for f in &frames {
            gif.push(f).unwrap();
            pngs.push(f).unwrap();
        }
        pngs.finish().unwrap();
        gif.finish().unwrap();
        assert!(std::fs::metadata(dir.join("arm.gif")).unwrap().len() > 1000);
    }
}
