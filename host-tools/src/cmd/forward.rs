//! `host-tools forward`: a checkpoint's teacher-forced outputs on a batch file
//! ([`crate::forward`]), for holding another trainer to candle's numbers.

use std::path::PathBuf;

use anyhow::Context;
use candle_core::Device;

use crate::forward::{Batch, batch};
use crate::model::checkpoint;

/// Run a checkpoint teacher-forced on one batch.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Checkpoint directory (config.json, meta.json and the weights file).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Weights file inside the checkpoint directory.
    #[arg(long, default_value = "model.safetensors")]
    pub weights: String,
    /// Safetensors file with `tokens`, `gloss_mask` and `inputs`.
    #[arg(long)]
    pub batch: PathBuf,
    /// Output safetensors file with `joints` and `counter`, written atomically.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let device = Device::Cpu;
    let mut inputs = checkpoint::files(&args.checkpoint, &args.weights).to_vec();
    inputs.push(args.checkpoint.clone());
    inputs.push(args.batch.clone());
    crate::output::check_output(&args.out, &inputs)?;
    let (model, _, _) = checkpoint::load(&args.checkpoint, &args.weights, &device)
        .with_context(|| format!("loading checkpoint {}", args.checkpoint.display()))?;
    let tensors = checkpoint::load_tensors(&args.batch, &device)?;
    let Batch {
        tokens,
        mask,
        inputs,
    } = batch(
        &tensors,
        model.vocab.len(),
        &args.batch.display().to_string(),
    )?;
    let enc = model.encode(&tokens, &mask)?;
    let (joints, counter) = model.forward(&enc, &inputs)?;
    checkpoint::save_tensors(
        &args.out,
        &[
            ("joints".to_string(), joints),
            ("counter".to_string(), counter),
        ],
    )
}
