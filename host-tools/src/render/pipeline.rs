//! The one avatar-frame pipeline of the host tools: `render` and `sign` both draw every frame
//! here, so the same `.pose` gives the same pixels whichever command draws it.
//!
//! Per frame it runs the device code — `stgt_core::ik` (solve, forward kinematics),
//! `stgt_core::skin` (rigid bone matrices, linear blend skinning) and `stgt_core::raster`
//! (fixed-point triangles, z-buffer, per-vertex colours) — and hands the finished image to a sink
//! (a streaming GIF encoder, PNG files). A clip is walked twice: once to fit a camera that holds
//! still over the whole clip, once to draw; nothing per frame is kept between the two, so memory
//! does not grow with the clip beyond its joints (600 bytes a frame).

use std::path::Path;

use anyhow::{Context, Result};
use image::RgbImage;
use stgt_core::raster::Camera;
use stgt_weights::avatar::AvatarView;

use crate::output::{GifSink, PngSink};

use super::avatar::{Framing, Poser, mesh_from_avatar};
use super::scene::{self, Panel, Skeleton, Work, draw_avatar, draw_skeleton};
use super::{Clip, Lift, compose, framing_bounds, lift_clip, skeleton_groups};

/// Which panels each image holds, left to right.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Panels {
    /// Skeleton, then avatar (the avatar only when one is given).
    #[default]
    Both,
    /// The avatar alone (what `sign` writes and a screen shows).
    Avatar,
    /// The skeleton alone.
    Skeleton,
}

/// How to draw.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Panel width, pixels.
    pub width: usize,
    /// Panel height, pixels.
    pub height: usize,
    /// Level of detail (0 = full mesh).
    pub lod: usize,
    /// Skeleton overlay on the avatar.
    pub overlay: bool,
    /// Depth rebuilding before IK.
    pub lift: Lift,
    /// Panels per image.
    pub panels: Panels,
}

impl Options {
    /// Checks the panel size against the rasterizer's limit.
    pub fn check(&self) -> Result<()> {
        let max = stgt_core::raster::MAX_DIM;
        anyhow::ensure!(
            (1..=max).contains(&self.width) && (1..=max).contains(&self.height),
            "panel size {}x{}: each side must be 1..={max}",
            self.width,
            self.height
        );
        Ok(())
    }
}

/// What [`draw`] did.
#[derive(Debug, Clone, Copy, Default)]
pub struct Drawn {
    /// Images produced.
    pub frames: usize,
    /// Whether the clip's depth was rebuilt before IK.
    pub lifted: bool,
}

/// Draws every frame of `clip` and passes each image to `sink`, in order; `progress(done,
/// total)` after each. `avatar` is required for [`Panels::Avatar`].
pub fn draw(
    clip: &Clip,
    avatar: Option<&AvatarView<'_>>,
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut dyn FnMut(&RgbImage) -> Result<()>,
) -> Result<Drawn> {
    opts.check()?;
    anyhow::ensure!(!clip.frames.is_empty(), "the clip has no frames");
    let (w, h) = (opts.width, opts.height);
    let with_skeleton = opts.panels != Panels::Avatar;
    let avatar = if opts.panels == Panels::Skeleton {
        None
    } else {
        avatar
    };
    anyhow::ensure!(
        avatar.is_some() || with_skeleton,
        "the avatar panel needs an avatar file"
    );
    let skeleton_cam = {
        let b = scene::bounds_over(clip.frames.iter().map(|f| &f[..]));
        Camera::frame(&framing_bounds(clip.frames.iter()), &b, w, h, 0.08)
    };
    let groups = skeleton_groups();
    let skeleton = Skeleton { groups: &groups };
    let total = clip.frames.len() as u64;
    let mut drawn = Drawn::default();

    let mut left = Panel::new(w, h);
    let Some(view) = avatar else {
        for (f, joints) in clip.frames.iter().enumerate() {
            skeleton_panel(&mut left, &skeleton_cam, joints, &skeleton)?;
            sink(&compose(&[&left]))?;
            progress(f as u64 + 1, total);
        }
        drawn.frames = clip.frames.len();
        return Ok(drawn);
    };

    let (targets, lifted) = lift_clip(view, &clip.frames, opts.lift);
    drawn.lifted = lifted;
    let mesh = mesh_from_avatar(view)?;
    let tris = mesh.triangles(opts.lod)?;
    let skin = mesh.view()?;
    let mut work = Work::new(mesh.rest.len());
    let mut matrices = Vec::new();
    let camera = camera_for(view, &mesh, &targets, w, h)?;
    // Pass 2: the same poses from a fresh IK state (deterministic), drawn.
    let mut poser = Poser::new(view);
    let mut right = Panel::new(w, h);
    for (f, (joints, target)) in clip.frames.iter().zip(&targets).enumerate() {
        poser
            .pose(target, &mut matrices)
            .with_context(|| format!("frame {f}"))?;
        scene::skin(&skin, &matrices, &mut work)?;
        {
            let mut t = right.target()?;
            draw_avatar(
                &mut t,
                &camera,
                tris,
                skin.has_normals(),
                &mesh.colors,
                &mut work,
            )?;
            if opts.overlay {
                draw_skeleton(&mut t, &camera, &poser.joints()?, &skeleton)?;
            }
        }
        if with_skeleton {
            skeleton_panel(&mut left, &skeleton_cam, joints, &skeleton)?;
            sink(&compose(&[&left, &right]))?;
        } else {
            sink(&compose(&[&right]))?;
        }
        progress(f as u64 + 1, total);
    }
    drawn.frames = clip.frames.len();
    Ok(drawn)
}

/// Pass 1 of [`draw`]: poses every frame of `targets` (avatar axes, already lifted) and fits the
/// upper-body camera ([`Framing`]) over them, keeping nothing per frame.
pub fn camera_for(
    view: &AvatarView<'_>,
    mesh: &scene::SkinnedMesh,
    targets: &[[[f32; 3]; stgt_core::graph::JOINTS]],
    width: usize,
    height: usize,
) -> Result<Camera> {
    let skin = mesh.view()?;
    let mut work = Work::new(mesh.rest.len());
    let mut matrices = Vec::new();
    let mut fit = Framing::new(view, mesh);
    let mut poser = Poser::new(view);
    for (f, joints) in targets.iter().enumerate() {
        poser
            .pose(joints, &mut matrices)
            .with_context(|| format!("frame {f}"))?;
        scene::skin(&skin, &matrices, &mut work)?;
        fit.add(&poser.joints()?, &work.posed);
    }
    Ok(fit.camera(width, height))
}

fn skeleton_panel(
    panel: &mut Panel,
    camera: &Camera,
    joints: &[[f32; 3]; stgt_core::graph::JOINTS],
    skeleton: &Skeleton<'_>,
) -> Result<()> {
    let mut t = panel.target()?;
    t.clear(scene::BACKGROUND);
    draw_skeleton(&mut t, camera, joints, skeleton)
}

/// Draws `clip` into a GIF (and PNGs) with a progress bar: what `render` and `sign` both call.
pub fn write_clip(
    clip: &Clip,
    avatar: Option<&AvatarView<'_>>,
    opts: &Options,
    gif: &Path,
    png_dir: Option<&Path>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Drawn> {
    let mut g = GifSink::create(gif, clip.fps)?;
    let mut pngs = png_dir.map(PngSink::create).transpose()?;
    // Nothing appears under its real name until every frame is drawn.
    let drawn = draw(clip, avatar, opts, progress, &mut |img| {
        g.push(img)?;
        if let Some(p) = pngs.as_mut() {
            p.push(img)?;
        }
        Ok(())
    })?;
    if let Some(p) = pngs {
        p.finish()?;
    }
    g.finish()?;
    Ok(drawn)
}
