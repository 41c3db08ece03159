//! `host-tools check`: the int8 device model file against the float checkpoint it was
//! converted from ([`crate::check`]), with the bars of docs/DESIGN.md §5; a failed bar is an
//! error after the report.

use std::path::PathBuf;

use anyhow::{Context, Result};
use candle_core::Device;
use stgt_weights::model::ModelView;

use crate::check::{self, MAX_FREE_ERROR, MIN_STOP_AGREEMENT};
use crate::dataset::Dataset;
use crate::model::checkpoint;

/// Arguments of `check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Device model file (`host-tools convert-weights`).
    #[arg(long)]
    pub model: PathBuf,
    /// The float checkpoint directory it was converted from.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Data-set directory (`host-tools data build`).
    #[arg(long)]
    pub data: PathBuf,
    /// Split to check on.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Check only the first N sequences of the split (default: all).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let bytes =
        std::fs::read(&a.model).with_context(|| format!("reading {}", a.model.display()))?;
    let view = ModelView::parse(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a valid model file: {e}", a.model.display()))?;
    let (model, _, meta) = checkpoint::load(&a.checkpoint, "model.safetensors", &Device::Cpu)?;
    let data = Dataset::load(&a.data)?;
    if let Some(w) = checkpoint::fps_mismatch(&meta, &a.checkpoint, data.fps) {
        eprintln!("{w}");
    }
    let split = data.split(&a.split).with_context(|| {
        format!(
            "{}: no split {:?} (train, dev, test)",
            a.data.display(),
            a.split
        )
    })?;
    let split = &split[..a.samples.unwrap_or(split.len()).min(split.len())];
    anyhow::ensure!(
        !split.is_empty(),
        "{}: split {} holds no sequence to check",
        a.data.display(),
        a.split
    );
    let bar = indicatif::ProgressBar::new(split.len() as u64);
    let report = check::compare(&view, &model, split, &a.split, &mut || bar.inc(1))?;
    bar.finish_and_clear();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let r = &report;
        println!(
            "{} sequences of {} ({} skipped): device int8 vs float reference",
            r.sequences, r.split, r.skipped
        );
        println!(
            "teacher-forced: mean joint error {:.5} shoulder widths, mean |counter diff| {:.5}",
            r.forced_joint_error, r.forced_counter_error
        );
        println!(
            "                device f32 mode (int8 weights, f32 activations) vs float: {:.5}",
            r.forced_f32_joint_error
        );
        println!(
            "free-running:   mean joint error {:.5} (bar ≤ {MAX_FREE_ERROR}), worst sequence {:.5}",
            r.free_joint_error, r.free_joint_error_max
        );
        println!(
            "                device f32 mode vs float: {:.5}",
            r.free_f32_joint_error
        );
        let worst: Vec<String> = r
            .worst
            .iter()
            .map(|q| {
                format!(
                    "{} {:.4} ({}/{} frames)",
                    q.id, q.error, q.frames[0], q.frames[1]
                )
            })
            .collect();
        println!("                worst: {}", worst.join(", "));
        println!(
            "stop:           within ±1 frame in {:.1}% (bar ≥ {:.0}%), mean |diff| {:.2} frames; never stopped: float {}, device {}",
            100.0 * r.stop_within_1,
            100.0 * MIN_STOP_AGREEMENT,
            r.stop_diff_mean,
            r.float_unstopped,
            r.device_unstopped
        );
        println!(
            "per block, teacher-forced, int8 vs f32 activations (same int8 weights), relative RMS:"
        );
        for l in &r.layers {
            println!("  {:<32} {:.5}", l.block, l.rel_rms);
        }
    }
    anyhow::ensure!(
        report.free_joint_error <= MAX_FREE_ERROR,
        "bar failed: free-running mean joint error {:.5} > {MAX_FREE_ERROR} shoulder widths",
        report.free_joint_error
    );
    anyhow::ensure!(
        report.stop_within_1 >= MIN_STOP_AGREEMENT,
        "bar failed: stop within ±1 frame in {:.1}% < {:.0}% of sequences",
        100.0 * report.stop_within_1,
        100.0 * MIN_STOP_AGREEMENT
    );
    Ok(())
}
