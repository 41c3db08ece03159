//! `host-tools bench`: timings of the device loops on one host core.
//!
//! `bench skin`: skinning (LBS into caller buffers) and rasterisation (clear + z-buffered Lambert
//! triangles into an RGB888 framebuffer) per frame, for the full mesh and every level of detail.
//! Poses are prepared before timing; each frame is timed with `Instant` around the two calls only,
//! after a warm-up, and the median and 95th percentile over the timed frames are reported. The
//! process is single-threaded, so this is one core.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;
use stgt_core::raster::Camera;
use stgt_core::skin::Mat3x4;

use crate::render::scene::{self, Panel, SkinnedMesh, Work};
use crate::render::synthetic;

/// Benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Skinning + raster time per frame for the full mesh and each level of detail.
    Skin(SkinArgs),
}

/// Arguments of `bench skin`.
#[derive(Debug, clap::Args)]
pub struct SkinArgs {
    /// Avatar file (`host-tools import-avatar`) to benchmark.
    #[arg(long, default_value = "assets/avatar.stga")]
    pub avatar: PathBuf,
    /// Benchmark the procedural test arm (13,312 vertices, 26,368 triangles) instead of the avatar:
    /// for tuning the loops only, its figures are not the avatar's.
    #[arg(long)]
    pub synthetic: bool,
    /// Timed frames per level of detail.
    #[arg(long, default_value_t = 400)]
    pub frames: usize,
    /// Untimed warm-up frames per level of detail.
    #[arg(long, default_value_t = 40)]
    pub warmup: usize,
    /// Framebuffer width in pixels.
    #[arg(long, default_value_t = 320)]
    pub width: usize,
    /// Framebuffer height in pixels.
    #[arg(long, default_value_t = 240)]
    pub height: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Timings of one level of detail, microseconds.
#[derive(Debug, Clone, Serialize)]
pub struct LodTiming {
    /// Level (0 = full mesh).
    pub lod: usize,
    /// Triangles in the level.
    pub triangles: usize,
    /// Median skinning time.
    pub skin_us_median: f64,
    /// Median raster time (clear + draw).
    pub raster_us_median: f64,
    /// Median of the per-frame sum.
    pub total_us_median: f64,
    /// 95th percentile of the per-frame sum.
    pub total_us_p95: f64,
    /// Mean pixels written per frame.
    pub pixels_mean: f64,
    /// Mean triangles scanned (not culled or skipped) per frame.
    pub drawn_mean: f64,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct SkinReport {
    /// What was measured.
    pub mesh: String,
    /// Vertices skinned per frame.
    pub vertices: usize,
    /// Framebuffer size.
    pub width: usize,
    /// Framebuffer size.
    pub height: usize,
    /// Timed frames per level.
    pub frames: usize,
    /// One entry per level of detail.
    pub lods: Vec<LodTiming>,
}

/// Runs a benchmark.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Skin(a) => {
            let report = if a.synthetic {
                let mesh = synthetic::arm(104, 128);
                let poses: Vec<Vec<Mat3x4>> = (0..120)
                    .map(|i| {
                        let t = i as f32 / 120.0 * std::f32::consts::TAU;
                        synthetic::pose([0.3 * t.sin(), 0.9 * (1.0 - t.cos()), 0.6 * t.sin()])
                            .0
                            .to_vec()
                    })
                    .collect();
                bench_skin("procedural test arm (not the avatar)", &mesh, &poses, &a)?
            } else {
                anyhow::bail!(
                    "{}: avatar benchmarking needs the avatar reader, not merged yet; use --synthetic",
                    a.avatar.display()
                );
            };
            print_report(&report, a.json)
        }
    }
}

fn print_report(r: &SkinReport, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    println!(
        "{}: {} vertices, {}x{}, median over {} frames after warm-up, one core",
        r.mesh, r.vertices, r.width, r.height, r.frames
    );
    println!("lod  triangles  skin_us  raster_us  total_us  p95_us  drawn  pixels");
    for l in &r.lods {
        println!(
            "{:>3}  {:>9}  {:>7.0}  {:>9.0}  {:>8.0}  {:>6.0}  {:>5.0}  {:>6.0}",
            l.lod,
            l.triangles,
            l.skin_us_median,
            l.raster_us_median,
            l.total_us_median,
            l.total_us_p95,
            l.drawn_mean,
            l.pixels_mean
        );
    }
    Ok(())
}

/// Times skinning + raster of `mesh` over `poses` (cycled) for each level of detail.
pub fn bench_skin(
    label: &str,
    mesh: &SkinnedMesh,
    poses: &[Vec<Mat3x4>],
    a: &SkinArgs,
) -> Result<SkinReport> {
    anyhow::ensure!(!poses.is_empty(), "no poses to benchmark");
    let view = mesh.view()?;
    let mut work = Work::new(mesh.rest.len());
    // One camera for the whole run, fitted to the mesh over every pose (not timed).
    let mut bounds = stgt_core::raster::Bounds::EMPTY;
    for m in poses {
        scene::skin(&view, m, &mut work)?;
        bounds = bounds.union(&stgt_core::raster::Bounds::of(&work.posed));
    }
    let camera = Camera::frame(&bounds, &bounds, a.width, a.height, 0.05);
    let mut panel = Panel::new(a.width, a.height);
    let smooth = view.has_normals();
    let mut lods = Vec::new();
    let bar = indicatif::ProgressBar::new((mesh.lods.len() * (a.frames + a.warmup)) as u64);
    for lod in 0..mesh.lods.len() {
        let tris = mesh.triangles(lod)?;
        let (mut skin_t, mut raster_t, mut total_t) = (Vec::new(), Vec::new(), Vec::new());
        let (mut pixels, mut drawn) = (0usize, 0usize);
        for i in 0..a.warmup + a.frames {
            let m = &poses[i % poses.len()];
            let mut target = panel.target()?;
            let t0 = Instant::now();
            scene::skin(&view, m, &mut work)?;
            let t1 = Instant::now();
            let stats = scene::draw_avatar(&mut target, &camera, tris, smooth, &mut work)?;
            let t2 = Instant::now();
            std::hint::black_box(&panel.rgb);
            bar.inc(1);
            if i < a.warmup {
                continue;
            }
            let us = |d: std::time::Duration| d.as_secs_f64() * 1e6;
            skin_t.push(us(t1 - t0));
            raster_t.push(us(t2 - t1));
            total_t.push(us(t2 - t0));
            pixels += stats.pixels;
            drawn += stats.drawn;
        }
        let n = a.frames.max(1) as f64;
        lods.push(LodTiming {
            lod,
            triangles: tris.len(),
            skin_us_median: quantile(&mut skin_t, 0.5),
            raster_us_median: quantile(&mut raster_t, 0.5),
            total_us_median: quantile(&mut total_t, 0.5),
            total_us_p95: quantile(&mut total_t, 0.95),
            pixels_mean: pixels as f64 / n,
            drawn_mean: drawn as f64 / n,
        });
    }
    bar.finish_and_clear();
    Ok(SkinReport {
        mesh: label.to_string(),
        vertices: mesh.rest.len(),
        width: a.width,
        height: a.height,
        frames: a.frames,
        lods,
    })
}

/// Nearest-rank quantile (sorts in place); NaN for no samples.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[k]
}
