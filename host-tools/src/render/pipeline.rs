//! How the host tools draw a clip: `render` and `sign` both draw every frame here, so the same
//! `.pose` gives the same pixels whichever command draws it.
//!
//! The avatar panel is core's avatar-frame pipeline (`stgt_core::avatar::Pipeline`: IK, forward
//! kinematics, skinning matrices, skinning, framing, raster — the code a device runs) in host
//! memory; beside it the skeleton panel, and the finished image goes to a sink (a streaming GIF
//! encoder, PNG files). A clip is walked twice: once to fit a camera that holds still over the
//! whole clip (`Framing::CLIP`), once to draw; nothing per frame is kept between the two, so
//! memory does not grow with the clip beyond its joints (600 bytes a frame).

use std::ops::Range;
use std::path::Path;

use crate::output::RgbImage;
use anyhow::{Context, Result};
use stgt_core::avatar::{Fit, FramePlan, Framing, Pipeline};
use stgt_core::raster::{Camera, Caption, CaptionStyle};
use stgt_weights::avatar::AvatarView;
use stgt_weights::font::FontView;

use crate::output::{AnimationSink, PngSink};

use super::scene::{self, Panel, Skeleton, draw_skeleton};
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

/// A caption under the avatar ([`stgt_core::raster::Caption`]): the text, and for every frame the
/// characters being signed.
#[derive(Debug, Clone)]
pub struct CaptionTrack<'a> {
    /// The caption font.
    pub font: &'a FontView<'a>,
    /// The text, as signed.
    pub text: &'a str,
    /// Per frame, the characters of `text` to highlight (empty: none).
    pub highlights: Vec<Range<usize>>,
}

impl CaptionTrack<'_> {
    /// The caption of frame `f` in an image `height` rows tall.
    fn at(&self, f: usize, height: usize) -> Caption<'_> {
        Caption {
            font: self.font,
            text: self.text,
            highlight: self.highlights.get(f).cloned().unwrap_or(0..0),
            style: CaptionStyle::for_height(height),
        }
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
/// total)` after each. `avatar` is required for [`Panels::Avatar`]; a `caption` is drawn along
/// the bottom of the avatar panel, which frames the avatar above it.
pub fn draw(
    clip: &Clip,
    avatar: Option<&AvatarView<'_>>,
    opts: &Options,
    caption: Option<&CaptionTrack<'_>>,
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
    anyhow::ensure!(
        opts.lod < view.lod_count(),
        "level of detail {} requested, the avatar has {}",
        opts.lod,
        view.lod_count()
    );
    let plan = FramePlan::for_avatar(view, opts.lod, w, h).context("avatar buffers")?;
    let mut buffers = scene::avatar_buffers(&plan);
    let mut avatar = Pipeline::start(view, opts.lod, buffers.buffers()).context("avatar")?;
    let strip = caption.map_or(0, |c| c.at(0, h).rows());
    anyhow::ensure!(
        strip < h,
        "a {h}-row image has no room above its {strip}-row caption: make it taller"
    );
    let camera = fit_clip(&mut avatar, &targets, w, h - strip)?;
    // Pass 2: the same poses from a fresh IK state (deterministic), drawn.
    let mut right = Panel::new(w, h);
    for (f, (joints, target)) in clip.frames.iter().zip(&targets).enumerate() {
        avatar.pose(target).with_context(|| format!("frame {f}"))?;
        {
            let mut t = right.target()?;
            avatar
                .draw(&camera, &mut t)
                .context("rasterising the avatar")?;
            if opts.overlay {
                draw_skeleton(&mut t, &camera, avatar.anchors(), &skeleton)?;
            }
            if let Some(c) = caption {
                c.at(f, h).draw(&mut t).context("drawing the caption")?;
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

/// Pass 1 of [`draw`]: poses every frame of `targets` (avatar axes, already lifted) with
/// `avatar` and fits the clip's upper-body camera (`Framing::CLIP`) over them, keeping nothing
/// per frame; then resets `avatar` to the rest pose.
pub fn fit_clip(
    avatar: &mut Pipeline<'_>,
    targets: &[[[f32; 3]; stgt_core::graph::JOINTS]],
    width: usize,
    height: usize,
) -> Result<Camera> {
    let mut fit = Fit::new(avatar.landmarks(), Framing::CLIP);
    for (f, joints) in targets.iter().enumerate() {
        avatar.pose(joints).with_context(|| format!("frame {f}"))?;
        avatar.fit(&mut fit);
    }
    avatar.reset();
    Ok(fit.camera(width, height))
}

/// The camera [`draw`] fits to `targets` on `view` (see [`fit_clip`]).
pub fn camera_for(
    view: &AvatarView<'_>,
    targets: &[[[f32; 3]; stgt_core::graph::JOINTS]],
    width: usize,
    height: usize,
) -> Result<Camera> {
    let plan = FramePlan::for_avatar(view, 0, width, height).context("avatar buffers")?;
    let mut buffers = scene::avatar_buffers(&plan);
    let mut avatar = Pipeline::start(view, 0, buffers.buffers()).context("avatar")?;
    fit_clip(&mut avatar, targets, width, height)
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

/// Draws `clip` into an animation (GIF or APNG, by `out`'s name; and PNGs) with a progress bar:
/// what `render` and `sign` both call.
pub fn write_clip(
    clip: &Clip,
    avatar: Option<&AvatarView<'_>>,
    opts: &Options,
    caption: Option<&CaptionTrack<'_>>,
    out: &Path,
    png_dir: Option<&Path>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Drawn> {
    let mut g = AnimationSink::create(out, clip.fps, clip.frames.len())?;
    let mut pngs = png_dir.map(PngSink::create).transpose()?;
    // Nothing appears under its real name until every frame is drawn.
    let drawn = draw(clip, avatar, opts, caption, progress, &mut |img| {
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
