//! `host-tools convert-weights`: a float checkpoint → the int8 device model file, its
//! activation scales calibrated on a corpus ([`crate::convert`]).

use std::path::PathBuf;

use anyhow::Result;
use stgt_core::decode::{Decoder, MemoryPlan};
use stgt_weights::model::ModelView;

use crate::convert::calibrate::{self, Method};
use crate::convert::{
    Checkpoint, Limits, Report, apply_scales, build, correct_biases, refine_all, refine_layers,
};
use crate::dataset::Dataset;
use crate::device::core_err;
use crate::model::checkpoint;

/// Arguments of `convert-weights`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Checkpoint directory written by `host-tools train` (config.json, meta.json, model.safetensors).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Data-set directory (`host-tools data build`) whose train split calibrates activation scales.
    #[arg(long)]
    pub calibration: PathBuf,
    /// Output model file, written atomically.
    #[arg(long)]
    pub out: PathBuf,
    /// How each activation clip is chosen from the calibration histogram.
    #[arg(long, value_enum, default_value_t = Method::Percentile)]
    pub method: Method,
    /// Train-split sequences decoded for calibration (the first N in manifest order). 128 by
    /// measurement on the dev split (docs in models/README.md): fewer left the clips noisy.
    #[arg(long, default_value_t = 128)]
    pub samples: usize,
    /// Most glosses a device input may have (model header `max_glosses`).
    #[arg(long, default_value_t = 64)]
    pub max_glosses: u16,
    /// Most frames the device decodes before giving up on the counter (header `max_frames`).
    #[arg(long, default_value_t = 400)]
    pub max_frames: u16,
    /// Temporal ring buffer length W; W ≥ max_frames keeps full causal attention as in training.
    #[arg(long)]
    pub window: Option<u16>,
    /// Decoding ends at the first frame whose counter reaches this (as `infer --stop-at`; finite).
    #[arg(long, default_value_t = 0.97, value_parser = super::infer::finite_arg)]
    pub counter_stop: f32,
    /// Keep the float biases as they are (skip the correction of int8 rounding's mean error).
    #[arg(long)]
    pub no_bias_correction: bool,
    /// Give every Linear a second int8 pass over its input's rounding residual (a
    /// `<layer>.refine_scale` tensor each): about 15-bit activations into every product with
    /// weights, for about twice the Linear MACs. Without it only the joint-coordinate layers refine.
    #[arg(long, conflicts_with = "refine")]
    pub refine_all: bool,
    /// Give the residual pass of `--refine-all` only to the Linears whose tensor name starts with
    /// PREFIX (repeatable), e.g. `--refine encoder. --refine decoder.layers.1.ffn.`.
    #[arg(long, value_name = "PREFIX")]
    pub refine: Vec<String>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(args.samples > 0, "--samples must be positive");
    // The folders themselves: every file in the checkpoint and the calibration corpus is read.
    let mut inputs = checkpoint::files(&args.checkpoint, "model.safetensors").to_vec();
    inputs.push(args.checkpoint.clone());
    inputs.push(args.calibration.clone());
    crate::output::check_output(&args.out, &inputs)?;
    let ckpt = Checkpoint::load(&args.checkpoint)?;
    let limits = Limits {
        max_glosses: args.max_glosses,
        max_frames: args.max_frames,
        window: args.window.unwrap_or(args.max_frames),
        counter_stop: args.counter_stop,
    };
    let (mut file, weights) = build(&ckpt, limits)?;
    let uncalibrated = file
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("encoding the model file: {e}"))?;
    let view = ModelView::parse(&uncalibrated)
        .map_err(|e| anyhow::anyhow!("re-reading the model file: {e}"))?;
    let data = Dataset::load(&args.calibration)?;
    let take = args.samples.min(data.train.len());
    anyhow::ensure!(
        take > 0,
        "{}: the train split is empty, nothing to calibrate on",
        args.calibration.display()
    );
    let (cal, used, frames) = calibrate::Calibration::decode(&view, &data.train[..take])?;
    anyhow::ensure!(
        used > 0,
        "{}: none of the first {take} train sequences uses only glosses the model knows",
        args.calibration.display()
    );
    let activations = calibrate::scales(&cal, args.method);
    apply_scales(&mut file, &activations)?;
    let corrected = if args.no_bias_correction {
        0
    } else {
        correct_biases(&mut file, &ckpt.tensors, &cal)?
    };
    let refined = if args.refine_all {
        refine_all(&mut file)
    } else {
        let prefixes: Vec<&str> = args.refine.iter().map(String::as_str).collect();
        refine_layers(&mut file, &prefixes)
    };
    let bytes = file
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("encoding the model file: {e}"))?;
    // The file must start decoding with its scales (check_scales runs in `start`).
    {
        let v = ModelView::parse(&bytes).map_err(|e| anyhow::anyhow!("re-reading: {e}"))?;
        let plan = MemoryPlan::for_model(&v, 1).map_err(core_err)?;
        let (mut f, mut i) = (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes]);
        Decoder::start(&v, &[1], &mut f, &mut i).map_err(core_err)?;
    }
    crate::output::write_atomic(&args.out, &bytes)?;
    let report = Report {
        parameters: ckpt.parameters(),
        file_bytes: bytes.len(),
        method: args.method,
        calibration_sequences: used,
        calibration_frames: frames,
        biases_corrected: corrected,
        refined_layers: refined,
        weights,
        activations,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{}: {} parameters, {} bytes; activation scales by {:?} over {} train sequences ({} frames, teacher-forced + free-running)",
        args.out.display(),
        report.parameters,
        report.file_bytes,
        report.method,
        used,
        frames
    );
    println!(
        "bias correction: {} layer biases absorb the mean int8 rounding error of their weights",
        report.biases_corrected
    );
    if report.refined_layers > 0 {
        println!(
            "refined activations: {} Linears run a second int8 pass over their input's rounding residual",
            report.refined_layers
        );
    }
    println!("weight relative RMS error (per output channel int8):");
    for w in &report.weights {
        println!(
            "  {:<48} {:>5}x{:<5} {:.5}",
            w.name, w.shape[0], w.shape[1], w.rel_rms
        );
    }
    println!("activation inputs: max |x|, clip, clipped fraction:");
    for a in &report.activations {
        println!(
            "  {:<48} {:>9.4} {:>9.4} {:.2e}",
            a.name, a.max, a.clip, a.clipped
        );
    }
    Ok(())
}
