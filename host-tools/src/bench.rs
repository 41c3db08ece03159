//! `host-tools bench`: timings of the device loops on one host core.
//!
//! `bench skin`: the stages of core's avatar-frame pipeline (`stgt_core::avatar::Pipeline`) per
//! frame, for the full mesh and every level of detail: the pose stage (IK, forward kinematics,
//! skinning matrices), skinning (LBS into caller buffers) and rasterisation (clear + z-buffered
//! Lambert triangles into an RGB565 or RGB888 framebuffer). The camera is fitted over the clip
//! before timing, as `render` fits it; each stage is timed with `Instant`, after a warm-up, and the
//! median and 95th percentile over the timed frames are reported. The total is skinning + raster,
//! as docs/PERFORMANCE.md has always reported it; the pose stage is its own column. The process is
//! single-threaded, so this is one core.

use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use stgt_core::avatar::{Fit, FramePlan, Framing, Pipeline};
use stgt_core::raster::{Camera, Color, DrawStats, Target};
use stgt_core::skin::Mat3x4;

use crate::render::scene::{self, SkinnedMesh, Work};
use crate::render::synthetic;
use stgt_weights::avatar::AvatarView;

pub mod decode;
pub mod train;

/// What `bench skin` times: the framebuffer, its format and the frames per level of detail.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// Framebuffer width in pixels.
    pub width: usize,
    /// Framebuffer height in pixels.
    pub height: usize,
    /// Framebuffer pixel format.
    pub format: Format,
    /// Timed frames per level of detail.
    pub frames: usize,
    /// Untimed warm-up frames per level of detail.
    pub warmup: usize,
}

/// Framebuffer formats of `stgt_core::raster`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// 16-bit RGB565, the usual signage panel format.
    Rgb565,
    /// 24-bit RGB888.
    Rgb888,
}

/// Timings of one level of detail, microseconds.
#[derive(Debug, Clone, Serialize)]
pub struct LodTiming {
    /// Level (0 = full mesh).
    pub lod: usize,
    /// Triangles in the level.
    pub triangles: usize,
    /// Median time of the pose stage (IK, forward kinematics, skinning matrices); `None` for the
    /// procedural arm, whose matrices are made up before timing.
    pub ik_us_median: Option<f64>,
    /// Median skinning time.
    pub skin_us_median: f64,
    /// Median raster time (clear + draw).
    pub raster_us_median: f64,
    /// Median of the per-frame sum of skinning and raster.
    pub total_us_median: f64,
    /// 95th percentile of the per-frame sum.
    pub total_us_p95: f64,
    /// Fastest frame (closest to an unloaded core on a shared machine).
    pub total_us_min: f64,
    /// Mean pixels written per frame.
    pub pixels_mean: f64,
    /// Mean triangles scanned (not culled or skipped) per frame.
    pub drawn_mean: f64,
    /// Mean triangles dropped as back faces per frame.
    pub culled_mean: f64,
    /// Mean triangles dropped as degenerate (zero area after snapping to 1/16 px) per frame.
    pub skipped_mean: f64,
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
    /// Framebuffer format.
    pub format: Format,
    /// Timed frames per level.
    pub frames: usize,
    /// One entry per level of detail.
    pub lods: Vec<LodTiming>,
}

/// One frame of one level, as timed.
#[derive(Debug, Clone, Copy)]
struct Timed {
    ik: Option<f64>,
    skin: f64,
    raster: f64,
    stats: DrawStats,
}

fn us(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// Times core's pipeline over `targets` (avatar axes, already lifted; cycled from a fresh IK
/// state each pass, so every pass poses the same) for each level of detail of `view`, with the
/// camera `render` fits over the clip.
pub fn bench_avatar(
    label: &str,
    view: &AvatarView<'_>,
    targets: &[[[f32; 3]; stgt_core::graph::JOINTS]],
    a: &Setup,
) -> Result<SkinReport> {
    anyhow::ensure!(!targets.is_empty(), "no poses to benchmark");
    let mut stores = (0..view.lod_count())
        .map(|lod| {
            let plan = FramePlan::for_avatar(view, lod, a.width, a.height)
                .with_context(|| format!("level of detail {lod} at {}x{}", a.width, a.height))?;
            Ok(scene::avatar_buffers(&plan))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut pipes = stores
        .iter_mut()
        .enumerate()
        .map(|(lod, s)| Pipeline::start(view, lod, s.buffers()).context("avatar buffers"))
        .collect::<Result<Vec<_>>>()?;
    let camera = {
        let p = pipes
            .first_mut()
            .context("the avatar has no levels of detail")?;
        let mut fit = Fit::new(p.landmarks(), Framing::CLIP);
        for (f, t) in targets.iter().enumerate() {
            p.pose(t).with_context(|| format!("frame {f}"))?;
            p.fit(&mut fit);
        }
        p.reset();
        fit.camera(a.width, a.height)
    };
    let triangles: Vec<usize> = pipes.iter().map(Pipeline::triangles).collect();
    let vertices = pipes.first().map_or(0, Pipeline::vertices);
    bench_loop(label, vertices, &triangles, a, &mut |i, lod, target| {
        let p = pipes.get_mut(lod).context("level of detail")?;
        let f = i % targets.len();
        if f == 0 {
            p.reset();
        }
        let t0 = Instant::now();
        p.solve(&targets[f])?;
        let t1 = Instant::now();
        p.skin()?;
        let t2 = Instant::now();
        let stats = p.draw(&camera, target)?;
        let t3 = Instant::now();
        Ok(Timed {
            ik: Some(us(t1 - t0)),
            skin: us(t2 - t1),
            raster: us(t3 - t2),
            stats,
        })
    })
}

/// Times the procedural test arm (13,312 vertices, 26,368 triangles) over a cycle of 120 bent
/// poses: for tuning the loops only, its figures are not the avatar's.
pub fn bench_arm(a: &Setup) -> Result<SkinReport> {
    let mesh = synthetic::arm(104, 128);
    let poses: Vec<Vec<Mat3x4>> = (0..120)
        .map(|i| {
            let t = i as f32 / 120.0 * std::f32::consts::TAU;
            synthetic::pose([0.3 * t.sin(), 0.9 * (1.0 - t.cos()), 0.6 * t.sin()])
                .0
                .to_vec()
        })
        .collect();
    bench_mesh("procedural test arm (not the avatar)", &mesh, &poses, a)
}

/// Times skinning + raster of a mesh that is not an avatar file over `poses` (cycled) for each
/// level of detail, with a camera fitted to the mesh over every pose.
fn bench_mesh(
    label: &str,
    mesh: &SkinnedMesh,
    poses: &[Vec<Mat3x4>],
    a: &Setup,
) -> Result<SkinReport> {
    anyhow::ensure!(!poses.is_empty(), "no poses to benchmark");
    let view = mesh.view()?;
    let mut work = Work::new(mesh.rest.len());
    let mut bounds = stgt_core::raster::Bounds::EMPTY;
    for m in poses {
        scene::skin(&view, m, &mut work)?;
        bounds = bounds.union(&stgt_core::raster::Bounds::of(&work.posed));
    }
    let camera = Camera::frame(&bounds, &bounds, a.width, a.height, 0.05);
    let smooth = view.has_normals();
    bench_loop(
        label,
        mesh.rest.len(),
        &[mesh.triangles.len()],
        a,
        &mut |i, _, target| {
            let m = &poses[i % poses.len()];
            let tris = &mesh.triangles;
            let t0 = Instant::now();
            scene::skin(&view, m, &mut work)?;
            let t1 = Instant::now();
            let stats = scene::draw_avatar(target, &camera, tris, smooth, &mesh.colors, &mut work)?;
            let t2 = Instant::now();
            Ok(Timed {
                ik: None,
                skin: us(t1 - t0),
                raster: us(t2 - t1),
                stats,
            })
        },
    )
}

/// Runs `frame(i, lod, target)` for every warm-up and timed frame `i` and every level, levels
/// interleaved frame by frame, so load from other processes on a shared machine falls on every
/// level alike instead of on whichever ran during a busy second.
fn bench_loop(
    label: &str,
    vertices: usize,
    triangles: &[usize],
    a: &Setup,
    frame: &mut dyn FnMut(usize, usize, &mut Target<'_>) -> Result<Timed>,
) -> Result<SkinReport> {
    let pixels_n = a.width * a.height;
    let mut rgb565 = vec![0u16; pixels_n];
    let mut rgb888 = vec![0u8; 3 * pixels_n];
    let mut zbuf = vec![0u16; pixels_n];
    let bar = indicatif::ProgressBar::new((triangles.len() * (a.frames + a.warmup)) as u64);
    #[derive(Default)]
    struct Samples {
        ik: Vec<f64>,
        skin: Vec<f64>,
        raster: Vec<f64>,
        total: Vec<f64>,
        pixels: usize,
        drawn: usize,
        culled: usize,
        skipped: usize,
    }
    let mut samples: Vec<Samples> = triangles.iter().map(|_| Samples::default()).collect();
    for i in 0..a.warmup + a.frames {
        for (lod, acc) in samples.iter_mut().enumerate() {
            let color = match a.format {
                Format::Rgb565 => Color::Rgb565(&mut rgb565),
                Format::Rgb888 => Color::Rgb888(&mut rgb888),
            };
            let mut target =
                Target::new(a.width, a.height, color, &mut zbuf).context("framebuffer")?;
            let t = frame(i, lod, &mut target)?;
            std::hint::black_box((&rgb565, &rgb888));
            bar.inc(1);
            if i < a.warmup {
                continue;
            }
            acc.ik.extend(t.ik);
            acc.skin.push(t.skin);
            acc.raster.push(t.raster);
            acc.total.push(t.skin + t.raster);
            acc.pixels += t.stats.pixels;
            acc.drawn += t.stats.drawn;
            acc.culled += t.stats.culled;
            acc.skipped += t.stats.skipped;
        }
    }
    let n = a.frames.max(1) as f64;
    let lods = samples
        .into_iter()
        .zip(triangles)
        .enumerate()
        .map(|(lod, (mut acc, &triangles))| LodTiming {
            lod,
            triangles,
            ik_us_median: (!acc.ik.is_empty()).then(|| quantile(&mut acc.ik, 0.5)),
            skin_us_median: quantile(&mut acc.skin, 0.5),
            raster_us_median: quantile(&mut acc.raster, 0.5),
            total_us_median: quantile(&mut acc.total, 0.5),
            total_us_p95: quantile(&mut acc.total, 0.95),
            total_us_min: quantile(&mut acc.total, 0.0),
            pixels_mean: acc.pixels as f64 / n,
            drawn_mean: acc.drawn as f64 / n,
            culled_mean: acc.culled as f64 / n,
            skipped_mean: acc.skipped as f64 / n,
        })
        .collect();
    bar.finish_and_clear();
    Ok(SkinReport {
        mesh: label.to_string(),
        vertices,
        width: a.width,
        height: a.height,
        format: a.format,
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
