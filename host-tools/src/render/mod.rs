//! `host-tools render`: a `.pose` clip as skeleton and skinned avatar side by side, as an animated
//! GIF at the clip's frame rate (and optionally one PNG per frame).
//!
//! Every pixel comes from `stgt_core::skin` and `stgt_core::raster`, the code a device runs; this
//! module only reads files, fits the cameras and encodes images.

pub mod scene;
pub mod synthetic;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbImage, RgbaImage};

use scene::Panel;

/// Arguments of `host-tools render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Clip to render: a 50-joint `.pose` (component STGT_50) or a MediaPipe Holistic `.pose`,
    /// converted to the 50 joints on the fly.
    #[arg(long)]
    pub pose: PathBuf,
    /// Avatar file from `host-tools import-avatar`; the avatar panel is drawn beside the skeleton.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Animated GIF to write.
    #[arg(long)]
    pub out: PathBuf,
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
}

/// Renders the clip.
pub fn run(args: Args) -> Result<()> {
    anyhow::bail!(
        "{}: rendering needs the .pose reader, not merged yet",
        args.pose.display()
    )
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
                img.put_pixel((x0 + x) as u32, y as u32, image::Rgb([px[0], px[1], px[2]]));
            }
        }
        x0 += p.width;
    }
    img
}

/// Writes `frames` as an endlessly looping GIF at `fps`. GIF delays are whole centiseconds, so
/// 30 fps plays at 1/0.03 ≈ 33 fps; 25 and 50 fps are exact.
pub fn write_gif(path: &Path, frames: &[RgbImage], fps: f32) -> Result<()> {
    anyhow::ensure!(
        fps.is_finite() && fps > 0.0,
        "{}: frame rate {fps} is not positive",
        path.display()
    );
    let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    // Speed 10 of 1–30: NeuQuant palette quality that keeps shading gradients smooth at these sizes.
    let mut enc = GifEncoder::new_with_speed(BufWriter::new(file), 10);
    enc.set_repeat(Repeat::Infinite)
        .with_context(|| format!("writing {}", path.display()))?;
    let delay = Delay::from_numer_denom_ms(1000, fps.round().max(1.0) as u32);
    let bar = indicatif::ProgressBar::new(frames.len() as u64).with_message("gif");
    for f in frames {
        let rgba: RgbaImage = image::DynamicImage::ImageRgb8(f.clone()).to_rgba8();
        enc.encode_frame(Frame::from_parts(rgba, 0, 0, delay))
            .with_context(|| format!("writing {}", path.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(())
}

/// Writes `frames` as `dir/frame_0000.png`, ….
pub fn write_pngs(dir: &Path, frames: &[RgbImage]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (i, f) in frames.iter().enumerate() {
        let p = dir.join(format!("frame_{i:04}.png"));
        f.save(&p)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::scene::*;
    use super::*;
    use stgt_core::raster::{Bounds, Camera};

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
                let s = draw_avatar(&mut t, &cam, &mesh.lods[0], true, &mut work).unwrap();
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
        write_pngs(&dir, &frames).unwrap();
        write_gif(&dir.join("arm.gif"), &frames, 25.0).unwrap();
        assert!(std::fs::metadata(dir.join("arm.gif")).unwrap().len() > 1000);
    }
}
