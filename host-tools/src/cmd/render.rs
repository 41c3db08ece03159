//! `host-tools render`: a `.pose` clip as skeleton and skinned avatar side by side, as an
//! animation (and optionally one PNG per frame, or a glTF), drawn by [`crate::render`].

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use stgt_weights::avatar::AvatarView;

use crate::output;
use crate::render::pipeline::{self, Options, Panels};
use crate::render::{self, Clip, Lift, depth_spread};

/// Arguments of `host-tools render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Clip to render: a 50-joint `.pose` (component STGT_50) or a MediaPipe Holistic `.pose`,
    /// converted to the 50 joints on the fly.
    #[arg(long)]
    pub pose: PathBuf,
    /// Avatar file from `host-tools import-avatar` (e.g. `assets/avatar.stga`); its panel is drawn
    /// beside the skeleton. Without it only the skeleton panel is drawn.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// The animation to write, by its name: `x.gif` (256 colours a frame, plays everywhere) or
    /// `x.png` / `x.apng` (animated PNG, full colour). Optional with `--gltf`.
    #[arg(long, required_unless_present = "gltf", value_parser = output::animation_path)]
    pub out: Option<PathBuf>,
    /// Also write the clip on the avatar (needs `--avatar`) as a binary glTF 2.0 (`.glb`): mesh at
    /// `--lod`, skin, vertex colours and one rotation keyframe per bone per frame from the same IK.
    #[arg(long, value_parser = output::glb_path)]
    pub gltf: Option<PathBuf>,
    /// Also write every frame as `DIR/frame_0000.png`, … (created if missing).
    #[arg(long)]
    pub png_dir: Option<PathBuf>,
    /// Width of each panel in pixels.
    #[arg(long, default_value_t = 320)]
    pub width: usize,
    /// Height of each panel in pixels.
    #[arg(long, default_value_t = 240)]
    pub height: usize,
    /// Level of detail of the avatar mesh (0 = full mesh).
    #[arg(long, default_value_t = 0)]
    pub lod: usize,
    /// Draw the avatar's posed joint anchors as a skeleton on top of the avatar panel.
    #[arg(long)]
    pub overlay: bool,
    /// Rebuild depth from the avatar's proportions (`stgt_core::ik::lift_planar`) before IK:
    /// `auto` does so when the clip is planar (depth spread under `PLANAR_SPREAD` = 5 % of the
    /// shoulder width, as in 2D-tracked or flat-z recordings), `on`/`off` force it.
    #[arg(long, value_enum, default_value_t = Lift::Auto)]
    pub lift_planar: Lift,
    /// Panels of each image: `both` (skeleton beside avatar), `avatar` (what `sign` writes, so
    /// `sign --pose x.pose` then `render --pose x.pose --panels avatar` gives the same GIF), or
    /// `skeleton`.
    #[arg(long, value_enum, default_value_t = Panels::Both)]
    pub panels: Panels,
    /// Draw a clip in which no joint is observed (confidence 0 throughout): the avatar stands
    /// still at rest. Without it such a clip is refused.
    #[arg(long)]
    pub allow_static: bool,
}

/// Renders the clip.
pub fn run(args: Args) -> Result<()> {
    let opts = Options {
        width: args.width,
        height: args.height,
        lod: args.lod,
        overlay: args.overlay,
        lift: args.lift_planar,
        panels: args.panels,
    };
    opts.check().context("--width/--height")?;
    let inputs: Vec<&Path> = std::iter::once(args.pose.as_path())
        .chain(args.avatar.as_deref())
        .collect();
    let outputs: Vec<&Path> = [&args.out, &args.gltf]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    output::check_outputs(&outputs, &inputs)?;
    let clip = Clip::read(&args.pose)?;
    anyhow::ensure!(
        !clip.frames.is_empty(),
        "{}: the clip has no frames",
        args.pose.display()
    );
    // The IK holds an unseen limb at rest: a clip without one usable joint would draw a statue.
    let usable = clip
        .frames
        .iter()
        .flatten()
        .any(|p| p.iter().all(|v| v.is_finite()));
    anyhow::ensure!(
        usable || args.allow_static,
        "{}: no joint is observed in any of its {} frames, so the avatar would not move \
         (--allow-static draws it anyway)",
        args.pose.display(),
        clip.frames.len()
    );
    let bytes = match &args.avatar {
        Some(p) => {
            Some(std::fs::read(p).with_context(|| format!("reading avatar {}", p.display()))?)
        }
        None => None,
    };
    let view = match (&bytes, &args.avatar) {
        (Some(b), Some(p)) => Some(
            AvatarView::parse(b)
                .map_err(|e| anyhow::anyhow!("{}: not a valid avatar file: {e}", p.display()))?,
        ),
        _ => None,
    };
    if let Some(g) = &args.gltf {
        let v = view
            .as_ref()
            .context("--gltf needs --avatar (e.g. assets/avatar.stga)")?;
        let e = render::glb::write(g, v, &clip, args.lod, args.lift_planar)?;
        println!(
            "{}: {} frames, {} joints, {} triangles -> {} ({} bytes)",
            args.pose.display(),
            e.keyframes,
            e.joints,
            e.triangles,
            g.display(),
            e.bytes
        );
    }
    let Some(out) = &args.out else {
        return Ok(());
    };
    let bar = indicatif::ProgressBar::new(clip.frames.len() as u64).with_message("render");
    let drawn = pipeline::write_clip(
        &clip,
        view.as_ref(),
        &opts,
        None,
        out,
        args.png_dir.as_deref(),
        &mut |done, _| bar.set_position(done),
    )?;
    bar.finish_and_clear();
    if drawn.lifted {
        println!(
            "{}: depth rebuilt from the avatar's proportions (depth spread {})",
            args.pose.display(),
            depth_spread(&clip.frames).map_or("unmeasurable".to_string(), |s| format!(
                "{:.1} %",
                100.0 * s
            ))
        );
    }
    println!(
        "{}: {} frames at {} fps -> {}",
        args.pose.display(),
        drawn.frames,
        clip.fps,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    #[test]
    fn render_writes_only_the_glb_when_asked_only_for_it() {
        // Beside the other glTF tests' exports, which CI runs the glTF-Validator over.
        let dir = root().join("target/gltf-test");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cse_b_lod0.glb");
        // `render --pose CSE_B [--avatar assets/avatar.stga] --gltf PATH`, no --out.
        let args = |avatar: bool, gltf: PathBuf| Args {
            pose: root()
                .join("tests/fixtures/lexicon/cse/fs-stsdafad7fc279aada048e3402108d3c33f.pose"),
            avatar: avatar.then(|| root().join("assets/avatar.stga")),
            out: None,
            gltf: Some(gltf),
            png_dir: None,
            width: 320,
            height: 240,
            lod: 0,
            overlay: false,
            lift_planar: Lift::Auto,
            panels: Panels::Avatar,
            allow_static: false,
        };
        run(args(true, path.clone())).unwrap();
        let g = gltf::Gltf::open(&path).unwrap();
        assert_eq!(g.animations().count(), 1);
        let e = format!("{:#}", run(args(false, dir.join("none.glb"))).unwrap_err());
        assert!(e.contains("--gltf needs --avatar"), "{e}");
        assert!(!dir.join("none.glb").exists());
    }
}
