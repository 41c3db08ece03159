//! `host-tools bench`: timings of the device loops on one host core ([`crate::bench`]): the
//! avatar-frame pipeline (`skin`), the int8 decoder against candle (`decode`) and candle's
//! training step (`train`).

use std::path::PathBuf;

use anyhow::{Context, Result};
use candle_core::Device;
use stgt_weights::avatar::AvatarView;

use crate::bench::decode::{self as bench_decode, MAX_FRAMES, MIN_FRAMES};
use crate::bench::{self, Format, Setup, SkinReport};
use crate::model::{Buffers, Config, PAD, Stgt, checkpoint};
use crate::process;
use crate::render::{Clip, Lift, lift_clip};
use crate::train::load_dataset;

/// Benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Skinning + raster time per frame for the full mesh and each level of detail.
    Skin(SkinArgs),
    /// Per-frame decode time: int8 device decoder vs candle f32, one thread each.
    Decode(DecodeArgs),
    /// Seconds per candle training step (PyTorch's side: `python -m stgt_train.bench`).
    Train(TrainArgs),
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
    /// Clip whose frames drive the avatar (IK + forward kinematics, before timing); the camera is
    /// the one `host-tools render` uses for it (upper-body framing).
    #[arg(
        long,
        default_value = "tests/fixtures/lexicon/cse/fs-stsdafad7fc279aada048e3402108d3c33f.pose"
    )]
    pub pose: PathBuf,
    /// Timed frames per level of detail (at least 1).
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
    /// Framebuffer pixel format.
    #[arg(long, value_enum, default_value_t = Format::Rgb565)]
    pub format: Format,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Depth rebuild before IK, as `host-tools render --lift-planar` (`auto`: when the clip is
    /// planar).
    #[arg(long, value_enum, default_value_t = Lift::Auto)]
    pub lift_planar: Lift,
}

/// Arguments of `bench decode`.
#[derive(Debug, clap::Args)]
pub struct DecodeArgs {
    /// Named config (`configs/models/<name>.json`: `default`, `stgt`, `paper`, `tiny`). Ignored
    /// with --checkpoint.
    #[arg(long, default_value = "default")]
    pub config: String,
    /// Benchmark a trained checkpoint's weights instead of seeded random ones.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Timed frames.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// Untimed warm-up frames decoded first.
    #[arg(long, default_value_t = 10)]
    pub warmup: usize,
    /// Input glosses (random weights: synthetic glosses; checkpoint: its first vocabulary entries).
    #[arg(long, default_value_t = 8)]
    pub glosses: usize,
    /// Give every Linear of the int8 file the residual pass (`convert-weights --refine-all`) and
    /// time that. The MAC count stays that of one pass.
    #[arg(long)]
    pub refine_all: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `bench train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Data set directory (as for `train`).
    #[arg(long)]
    pub data: PathBuf,
    /// Model and training config JSON.
    #[arg(long)]
    pub config: PathBuf,
    /// First step of the run whose batch (and self-feeding share) is used.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Untimed warm-up steps.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 8)]
    pub steps: usize,
    /// Print one JSON object instead of a line.
    #[arg(long)]
    pub json: bool,
}

/// Runs a benchmark.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Decode(a) => decode(a),
        Command::Train(a) => train(&a),
        Command::Skin(a) => skin(&a),
    }
}

/// `bench skin`.
fn skin(a: &SkinArgs) -> Result<()> {
    anyhow::ensure!(a.frames >= 1, "--frames must be at least 1");
    let setup = Setup {
        width: a.width,
        height: a.height,
        format: a.format,
        frames: a.frames,
        warmup: a.warmup,
    };
    let report = if a.synthetic {
        bench::bench_arm(&setup)?
    } else {
        let bytes = std::fs::read(&a.avatar)
            .with_context(|| format!("reading avatar {}", a.avatar.display()))?;
        let view = AvatarView::parse(&bytes)
            .map_err(|e| anyhow::anyhow!("{}: not a valid avatar file: {e}", a.avatar.display()))?;
        let clip = Clip::read(&a.pose)?;
        anyhow::ensure!(
            !clip.frames.is_empty(),
            "{}: the clip has no frames",
            a.pose.display()
        );
        let (targets, lifted) = lift_clip(&view, &clip.frames, a.lift_planar);
        let label = format!(
            "{} ({}) driven by {}{}",
            a.avatar.display(),
            view.name(),
            a.pose.display(),
            if lifted {
                " (planar, depth lifted)"
            } else {
                ""
            }
        );
        bench::bench_avatar(&label, &view, &targets, &setup)?
    };
    print_report(&report, a.json)
}

/// The `bench skin` table, or its JSON.
fn print_report(r: &SkinReport, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    println!(
        "{}: {} vertices, {}x{} {:?}, median over {} frames after warm-up, one core",
        r.mesh, r.vertices, r.width, r.height, r.format, r.frames
    );
    println!(
        "lod  triangles  ik_us  skin_us  raster_us  total_us  p95_us  min_us  drawn  culled  skipped  pixels"
    );
    for l in &r.lods {
        let ik = l
            .ik_us_median
            .map_or_else(|| "-".to_string(), |v| format!("{v:.0}"));
        println!(
            "{:>3}  {:>9}  {:>5}  {:>7.0}  {:>9.0}  {:>8.0}  {:>6.0}  {:>6.0}  {:>5.0}  {:>6.0}  {:>7.0}  {:>6.0}",
            l.lod,
            l.triangles,
            ik,
            l.skin_us_median,
            l.raster_us_median,
            l.total_us_median,
            l.total_us_p95,
            l.total_us_min,
            l.drawn_mean,
            l.culled_mean,
            l.skipped_mean,
            l.pixels_mean
        );
    }
    Ok(())
}

/// `bench decode`.
fn decode(a: DecodeArgs) -> Result<()> {
    // Both decoders keep every frame's keys and values: memory grows with the frames decoded.
    anyhow::ensure!(
        (MIN_FRAMES..=MAX_FRAMES).contains(&a.frames),
        "--frames {}: expected {MIN_FRAMES} to {MAX_FRAMES} (fewer cannot be timed by CPU clock)",
        a.frames
    );
    anyhow::ensure!(
        a.warmup <= MAX_FRAMES,
        "--warmup {}: expected 0 to {MAX_FRAMES}",
        a.warmup
    );
    if std::env::var("RAYON_NUM_THREADS").as_deref() != Ok("1") {
        // candle reads the variable at every matmul; setting it in-process needs `unsafe`
        // (`set_var`), re-executing does not.
        process::rerun(&[("RAYON_NUM_THREADS", "1")], "the benchmark")?;
    }
    let device = Device::Cpu;
    let (model, label) = match &a.checkpoint {
        Some(dir) => {
            let (m, _, _) = checkpoint::load(dir, "model.safetensors", &device)?;
            (m, format!("checkpoint {}", dir.display()))
        }
        None => {
            let path = PathBuf::from(format!("configs/models/{}.json", a.config));
            let cfg = Config::load(&path).with_context(|| {
                format!(
                    "--config {}: expected configs/models/{}.json",
                    a.config, a.config
                )
            })?;
            let mut vocab = vec![PAD.to_string()];
            vocab.extend((0..a.glosses.max(1)).map(|i| format!("G{i}")));
            let buffers = Buffers::from_graph(&cfg.model, &device)?;
            let m = Stgt::new(&cfg.model, vocab, buffers, 7, &device)?;
            (m, format!("config {} with seeded random weights", a.config))
        }
    };
    let report = bench_decode::measure(&model, label, a.glosses, a.warmup, a.frames, a.refine_all)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let r = &report;
        println!(
            "{}: {} glosses, median of {} frames after {} warm-up, one thread each",
            r.model, r.glosses, r.frames, r.warmup
        );
        for (what, us, c) in [
            (
                format!(
                    "device int8 ({}{})",
                    r.kernel,
                    if r.refine_all { ", refine-all" } else { "" }
                ),
                r.device_us_median,
                r.device_cpu,
            ),
            ("candle f32".to_string(), r.candle_us_median, r.candle_cpu),
        ] {
            println!(
                "{what:<24} median {us:>10.1} us/frame wall, {:>10.1} us/frame CPU, cpu/wall {:.2}, {} thread(s)",
                c.cpu_us_per_frame, c.cpu_per_wall, c.threads
            );
        }
        println!(
            "speed-up {:.2}x wall median, {:.2}x CPU time; {:.3} M int8 MACs/frame, device {:.2} GMAC/s by wall median, {:.2} by CPU time",
            r.speedup,
            r.cpu_speedup,
            r.macs_per_frame / 1e6,
            r.device_gmacs,
            r.device_gmacs_cpu
        );
    }
    Ok(())
}

/// `bench train`.
fn train(args: &TrainArgs) -> Result<()> {
    anyhow::ensure!(args.steps > 0, "--steps must be positive");
    let config = Config::load(&args.config)?;
    let data = load_dataset(&args.data)?;
    anyhow::ensure!(
        !data.train.is_empty(),
        "{}: no training samples",
        args.data.display()
    );
    let report = bench::train::measure(
        &data,
        &config,
        &args.config,
        args.start,
        args.warmup,
        args.steps,
    )?;
    let first = args.start + args.warmup;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{}: candle {:.3} s per step (median of {}, steps {}..{}, {} thread(s))",
            report.config,
            report.median,
            args.steps,
            first,
            first + args.steps,
            report.threads
        );
    }
    Ok(())
}
