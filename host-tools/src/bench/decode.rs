//! `host-tools bench decode`: per-frame decode time of the int8 device decoder (`stgt_core::decode`)
//! and of the candle f32 model (`Stgt::step`) on the same weights, in one process, one thread each.
//!
//! Both decode incrementally with their caches (KV caches, precomputed cross-attention keys and
//! values) over the same frames `0 … warmup + frames − 1`, each fed its own previous output and
//! ignoring the counter so that both run exactly the same number of frames (attention cost grows
//! with the frame index, so equal ranges are what makes the medians comparable). Only the timed
//! frames after the warm-up count; the median is reported. Encoding the glosses is not timed.
//!
//! One thread: candle's CPU matmul (the `gemm` crate) parallelises over `RAYON_NUM_THREADS`
//! threads (`candle_core::utils::get_num_threads`), read at every call, and with 1 it calls `gemm`
//! with `Parallelism::None`; `run` re-executes the binary with `RAYON_NUM_THREADS=1` unless it is
//! already set so. Evidence in the report: the process's thread count after each loop
//! (`/proc/self/task`; 1 = no worker pool was ever started) and CPU time over wall time.
//! On a shared, loaded machine wall-clock medians include time the process was not scheduled, so
//! the report also gives process CPU time per frame (and the ratio of those).
//!
//! MACs per frame count the int8 products the device does: every weight matmul (joint/frame input,
//! attention q/k/v/o, GCN and gate weights, cross-attention q/o, FFN, heads) and the attention
//! products (scores and probability × value, at the mean key count of the timed frames). The
//! Laplacian-PE projection (constant per joint, computed once at start), the cross-attention keys and
//! values of the glosses (once per sequence) and the f32 `L_sym` mixing of the GCN are not counted.

use std::time::Instant;

use anyhow::{Context, Result};
use candle_core::Tensor;
use serde::Serialize;
use stgt_core::graph::JOINTS;

use stgt_core::decode::{Decoder, MemoryPlan};
use stgt_weights::model::ModelView;

use crate::convert::calibrate::{self, Calibration, Method};
use crate::convert::{self, Limits};
use crate::dataset::Sample;
use crate::device::core_err;
use crate::model::{DecoderVariant, ModelConfig, Stgt};

/// The report.
#[derive(Debug, Clone, Serialize)]
pub struct DecodeReport {
    /// What was measured.
    pub model: String,
    /// Architecture.
    pub config: ModelConfig,
    /// Glosses decoded from.
    pub glosses: usize,
    /// Timed frames (after `warmup`).
    pub frames: usize,
    /// Untimed frames first.
    pub warmup: usize,
    /// Whether every Linear of the device file ran the residual pass (`--refine-all`).
    pub refine_all: bool,
    /// Median device decoder time per frame.
    pub device_us_median: f64,
    /// Median candle time per frame.
    pub candle_us_median: f64,
    /// candle / device.
    pub speedup: f64,
    /// Int8 multiply-accumulates per frame (mean over the timed frames).
    pub macs_per_frame: f64,
    /// `macs_per_frame /` device wall median.
    pub device_gmacs: f64,
    /// `macs_per_frame /` device CPU time per frame.
    pub device_gmacs_cpu: f64,
    /// CPU use of the candle loop.
    pub candle_cpu: CpuUse,
    /// CPU use of the device loop.
    pub device_cpu: CpuUse,
    /// candle / device in CPU time per frame (robust to a loaded machine).
    pub cpu_speedup: f64,
    /// The int8 kernel the device decoder dispatched to.
    pub kernel: String,
}

/// Times `frames` frames of `model` after `warmup` untimed ones, decoding from `glosses` glosses
/// (at least 1) on the device decoder (its int8 file, every Linear refined with `refine_all`) and
/// on candle; `label` names the model in the report.
pub fn measure(
    model: &Stgt,
    label: String,
    glosses: usize,
    warmup: usize,
    frames: usize,
    refine_all: bool,
) -> Result<DecodeReport> {
    let tokens: Vec<u32> = (0..glosses.max(1))
        .map(|i| (1 + i % (model.vocab.len() - 1)) as u32)
        .collect();
    let total = warmup + frames;

    let (candle_t, candle_cpu) = candle_times(model, &tokens, warmup, total)?;
    let (device_t, device_cpu, kernel) = device_times(model, &tokens, warmup, total, refine_all)?;
    let med = |v: &[f64]| {
        let mut v = v[warmup..].to_vec();
        median(&mut v)
    };
    let (dev_us, can_us) = (med(&device_t), med(&candle_t));
    let mean_t = (warmup + total - 1) as f64 / 2.0;
    let macs = macs_per_frame(&model.config, tokens.len(), mean_t + 1.0);
    let report = DecodeReport {
        model: label,
        config: model.config.clone(),
        glosses: tokens.len(),
        frames,
        warmup,
        refine_all,
        device_us_median: dev_us,
        candle_us_median: can_us,
        speedup: can_us / dev_us,
        macs_per_frame: macs,
        device_gmacs: macs / dev_us / 1e3,
        device_gmacs_cpu: macs / device_cpu.cpu_us_per_frame / 1e3,
        cpu_speedup: candle_cpu.cpu_us_per_frame / device_cpu.cpu_us_per_frame,
        candle_cpu,
        device_cpu,
        kernel,
    };
    let ratios = [
        report.speedup,
        report.device_gmacs,
        report.device_gmacs_cpu,
        report.cpu_speedup,
    ];
    anyhow::ensure!(
        ratios.iter().all(|r| r.is_finite()),
        "the timings are too short to compare (a CPU time of 0): raise --frames"
    );
    Ok(report)
}

/// Process CPU time (user + system) in seconds, from `/proc/self/stat`.
fn cpu_seconds() -> Result<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").context("reading /proc/self/stat")?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat
        .rsplit_once(')')
        .map(|(_, r)| r)
        .context("/proc/self/stat: no command name")?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| -> Result<f64> {
        f.get(i)
            .and_then(|s| s.parse::<f64>().ok())
            .context("/proc/self/stat: short line")
    };
    // Fields 14 and 15 are at indices 11 and 12 after the name; clock ticks are 100 Hz on Linux.
    Ok((ticks(11)? + ticks(12)?) / 100.0)
}

/// Process CPU use over the timed frames.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CpuUse {
    /// Process CPU time per timed frame (10 ms tick resolution over the whole loop).
    pub cpu_us_per_frame: f64,
    /// Process CPU time / wall time (1.0: one thread always running; below 1: the shared machine
    /// did not give the process a full core).
    pub cpu_per_wall: f64,
    /// Threads of the process after the loop (`/proc/self/task`): 1 means no worker pool exists.
    pub threads: usize,
}

#[derive(Debug, Default)]
struct CpuMeter {
    start: Option<(Instant, f64)>,
}

impl CpuMeter {
    fn start_at(&mut self, k: usize, warmup: usize) -> Result<()> {
        if k == warmup {
            self.start = Some((Instant::now(), cpu_seconds()?));
        }
        Ok(())
    }

    fn finish(&self, frames: usize) -> Result<CpuUse> {
        let (w0, c0) = self.start.context("no timed frames")?;
        let cpu = cpu_seconds()? - c0;
        let threads = std::fs::read_dir("/proc/self/task")
            .context("reading /proc/self/task")?
            .count();
        Ok(CpuUse {
            cpu_us_per_frame: cpu * 1e6 / frames.max(1) as f64,
            cpu_per_wall: cpu / w0.elapsed().as_secs_f64(),
            threads,
        })
    }
}

fn candle_times(
    model: &Stgt,
    tokens: &[u32],
    warmup: usize,
    total: usize,
) -> Result<(Vec<f64>, CpuUse)> {
    let enc = model.encode_one(tokens)?;
    let mut state = model.start(&enc)?;
    let mut prev = model.buffers.rest_frame.unsqueeze(0)?;
    let mut times = Vec::with_capacity(total);
    let mut cpu = CpuMeter::default();
    for k in 0..total {
        cpu.start_at(k, warmup)?;
        let t0 = Instant::now();
        let (joints, counter) = model.step(&enc, &mut state, &prev)?;
        // Materialise the outputs as the device does (candle ops are eager; this is a copy-out).
        let _: Vec<f32> = counter.to_vec1()?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        prev = joints;
    }
    Ok((times, cpu.finish(total - warmup)?))
}

/// Frames the f32 calibration decodes before timing (scales only need to be sane for timing; the
/// calibration mode is plain f32 and slow on `paper`).
const CALIBRATION_FRAMES: u16 = 8;

fn device_times(
    model: &Stgt,
    tokens: &[u32],
    warmup: usize,
    total: usize,
    refine_all: bool,
) -> Result<(Vec<f64>, CpuUse, String)> {
    let tensors: std::collections::HashMap<String, Tensor> =
        crate::model::checkpoint::named_tensors(model)
            .into_iter()
            .collect();
    let meta = crate::model::checkpoint::Meta {
        vocab: model.vocab.clone(),
        fps: 25.0,
    };
    let glosses = u16::try_from(tokens.len())?;
    let limits = |frames: u16| Limits {
        max_glosses: glosses,
        max_frames: frames,
        window: frames,
        counter_stop: 1.0,
    };
    // Calibrate on a short free-running decode of the benchmark glosses, then rebuild the file
    // with room for every benchmark frame in the ring buffer (full causal attention, as candle).
    let (small, _) =
        convert::build_from(&model.config, &meta, &tensors, limits(CALIBRATION_FRAMES))?;
    let small = small
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("encoding: {e}"))?;
    let view = ModelView::parse(&small).map_err(|e| anyhow::anyhow!("parsing: {e}"))?;
    let sample = Sample {
        id: "bench".into(),
        glosses: tokens
            .iter()
            .map(|&t| model.vocab[t as usize].clone())
            .collect(),
        frames: Vec::new(),
        confidence: Vec::new(),
    };
    let (cal, _, _) = Calibration::decode(&view, std::slice::from_ref(&sample))?;
    let frames = u16::try_from(total).context("--warmup + --frames must be below 65536")?;
    let (mut file, _) = convert::build_from(&model.config, &meta, &tensors, limits(frames))?;
    convert::apply_scales(&mut file, &calibrate::scales(&cal, Method::Absmax))?;
    if refine_all {
        convert::refine_all(&mut file);
    }
    let bytes = file
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("encoding: {e}"))?;
    let view = ModelView::parse(&bytes).map_err(|e| anyhow::anyhow!("parsing: {e}"))?;
    let ids: Vec<u16> = tokens.iter().map(|&t| t as u16).collect();
    let plan = MemoryPlan::for_model(&view, ids.len()).map_err(core_err)?;
    let (mut f, mut i) = (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes]);
    let mut dec = Decoder::start(&view, &ids, &mut f, &mut i).map_err(core_err)?;
    let mut prev = *dec.rest_frame();
    let mut out = [[0f32; 3]; JOINTS];
    let mut times = Vec::with_capacity(total);
    let mut cpu = CpuMeter::default();
    for k in 0..total {
        cpu.start_at(k, warmup)?;
        let t0 = Instant::now();
        // Own previous output fed back, counter ignored: the same frames candle decodes.
        let c = dec.next_frame_forced(&prev, &mut out).map_err(core_err)?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(c);
        prev = out;
    }
    Ok((
        times,
        cpu.finish(total - warmup)?,
        format!("{:?}", stgt_core::quant::Kernel::best()),
    ))
}

/// Median (sorts in place).
/// Fewest timed frames: the process CPU clock ticks in milliseconds.
pub const MIN_FRAMES: usize = 10;
/// Most timed (and most warm-up) frames: 4,000 frames of keys and values are a few hundred MB.
pub const MAX_FRAMES: usize = 4000;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Int8 MACs of one decoded frame with `glosses` encoder outputs and `keys` cached frames attended
/// (the module doc lists what is counted).
pub fn macs_per_frame(c: &ModelConfig, glosses: usize, keys: f64) -> f64 {
    let (d, f, s) = (c.d_model as f64, c.ffn as f64, glosses as f64);
    let g = JOINTS as f64;
    let cross = 2.0 * d * d + 2.0 * s * d;
    let ffn = 2.0 * d * f;
    if c.variant == DecoderVariant::Pt {
        let layer = 4.0 * d * d + 2.0 * keys * d + cross + ffn;
        return 3.0 * g * d + c.decoder_layers as f64 * layer + 3.0 * g * d + d;
    }
    let branches =
        |b: Option<stgt_weights::Branches>| b.map_or((false, false), |b| (b.attention, b.gcn));
    let (sa, sg) = branches(c.variant.spatial());
    let (ta, tg) = branches(c.variant.temporal());
    let mut token = cross + ffn;
    if sa {
        // q, k, v, o, then scores and p·v over the G joints of the frame.
        token += 4.0 * d * d + 2.0 * g * d;
    }
    if sg {
        token += d * d;
    }
    if sa && sg {
        token += 3.0 * d * d;
    }
    if ta {
        // Keys: the cached frames, at most the window W (the benchmark sets W ≥ every frame).
        token += 4.0 * d * d + 2.0 * keys * d;
    }
    if tg {
        token += d * d;
    }
    if ta && tg {
        token += 3.0 * d * d;
    }
    // Joint input (3 → d), per-layer work, joint head (d → 3) per token; counter head once.
    g * (3.0 * d + c.decoder_layers as f64 * token + 3.0 * d) + d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BiasInit, GraphKind};

    #[test]
    fn macs_of_the_default_config_by_hand() {
        let c = ModelConfig {
            variant: DecoderVariant::StGsaGcn,
            graph: GraphKind::CM,
            d_model: 64,
            heads: 4,
            encoder_layers: 2,
            decoder_layers: 2,
            ffn: 256,
            laplacian_pe: 8,
            max_offset: 256,
            bias_init: BiasInit::Lsym,
        };
        // Per token and layer: 18·64² weights + 2·64·256 FFN + spatial 2·50·64 + temporal 2·10·64
        // + cross 2·8·64 = 73728 + 32768 + 6400 + 1280 + 1024 = 115200.
        // Frame: 50 · (192 + 2 · 115200 + 192) + 64 = 11,539,264.
        assert_eq!(macs_per_frame(&c, 8, 10.0), 11_539_264.0);
    }
}
