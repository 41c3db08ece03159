//! The batch file of `host-tools forward`, which runs the float model teacher-forced on a batch
//! given as safetensors.
//!
//! This is how another implementation of the same model (the PyTorch trainer in `train/`) is held
//! to candle's numbers: both run one checkpoint on one batch and the outputs are compared. Input
//! tensors: `tokens` `(B, S)` (u32 or i64 gloss ids), `gloss_mask` `(B, S)` (1 gloss, 0 padding),
//! `inputs` `(B, T, 50, 3)` (decoder input t is the frame before output t). Output tensors:
//! `joints` `(B, T, 50, 3)` and `counter` `(B, T)`.

use anyhow::Context;
use candle_core::{DType, Tensor};
use stgt_core::graph::JOINTS;

/// Largest batch `forward` takes: agreement batches are a handful of sequences.
pub const MAX_BATCH: usize = 256;
/// Most glosses per sequence (the device format's own `max_glosses` bound).
pub const MAX_GLOSSES: usize = 256;
/// Most frames per sequence (the device format's `max_frames` bound); attention over T frames is
/// T² per head, so T = 20,000 aborted allocating.
pub const MAX_FRAMES: usize = 2048;

/// A checked batch: gloss ids `(B, S)` as u32, the gloss mask `(B, S)` and the decoder inputs
/// `(B, T, 50, 3)` as f32.
#[derive(Debug)]
pub struct Batch {
    /// Gloss ids, each below the vocabulary size.
    pub tokens: Tensor,
    /// 1 for a gloss, 0 for padding.
    pub mask: Tensor,
    /// The frame before each output frame.
    pub inputs: Tensor,
}

/// Checks the tensors of a batch file (named `origin` in errors) against the module doc's layout,
/// a vocabulary of `vocab` glosses and the bounds above, before anything runs on them.
pub fn batch(
    tensors: &std::collections::HashMap<String, Tensor>,
    vocab: usize,
    origin: &str,
) -> anyhow::Result<Batch> {
    let get = |name: &str| -> anyhow::Result<&Tensor> {
        tensors
            .get(name)
            .with_context(|| format!("{origin}: missing tensor {name}"))
    };
    let tokens = get("tokens")?;
    let (b, s) = tokens
        .dims2()
        .with_context(|| format!("{origin}: tokens must be (B, S)"))?;
    let tokens = tokens.to_dtype(DType::U32)?;
    let vocab = u32::try_from(vocab).unwrap_or(u32::MAX);
    anyhow::ensure!(
        tokens
            .flatten_all()?
            .to_vec1::<u32>()?
            .iter()
            .all(|&t| t < vocab),
        "{origin}: a token id is outside the vocabulary of {vocab}"
    );
    let mask = get("gloss_mask")?.to_dtype(DType::F32)?;
    anyhow::ensure!(
        mask.dims() == [b, s],
        "{origin}: gloss_mask must be (B, S) like tokens"
    );
    let inputs = get("inputs")?.to_dtype(DType::F32)?;
    anyhow::ensure!(
        inputs.rank() == 4 && inputs.dims()[0] == b && inputs.dims()[2..] == [JOINTS, 3],
        "{origin}: inputs must be (B, T, {JOINTS}, 3)"
    );
    let t = inputs.dims()[1];
    for (n, max, what) in [
        (b, MAX_BATCH, "batch size B"),
        (s, MAX_GLOSSES, "glosses S"),
        (t, MAX_FRAMES, "frames T"),
    ] {
        anyhow::ensure!(
            (1..=max).contains(&n),
            "{origin}: {what} is {n}, expected 1 to {max}"
        );
    }
    Ok(Batch {
        tokens,
        mask,
        inputs,
    })
}
