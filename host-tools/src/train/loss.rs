//! What a training step computes: the padded batch (teacher-forced inputs with noise, targets,
//! confidence weights, the counter), scheduled sampling over it ([`self_feed`]), and the loss —
//! confidence-weighted joint MSE, counter MSE and the guided-attention penalty.

use anyhow::Context;
use candle_core::{DType, Device, Tensor};
use stgt_core::graph::JOINTS;

use crate::dataset::Sample;
use crate::model::Stgt;
use crate::rng::Rng;

/// One padded batch on the device.
#[derive(Debug)]
pub struct Batch {
    pub(super) tokens: Tensor,
    pub(super) gloss_mask: Tensor,
    pub(super) inputs: Tensor,
    pub(super) targets: Tensor,
    pub(super) weights: Tensor,
    pub(super) frame_mask: Tensor,
    pub(super) counter: Tensor,
    /// Per sequence: its full frame count and its gloss count (the guided-attention diagonal).
    pub(super) lengths: Vec<(usize, usize)>,
}

/// Builds a batch; `noise` (std, rng) perturbs the teacher-forced inputs.
pub fn make_batch(
    model: &Stgt,
    samples: &[&Sample],
    max_frames: usize,
    noise: Option<(f32, &mut Rng)>,
) -> anyhow::Result<Batch> {
    let dev = model.device();
    let rest: Vec<f32> = model.buffers.rest_frame.flatten_all()?.to_vec1()?;
    let b = samples.len();
    let s_max = samples
        .iter()
        .map(|s| s.glosses.len())
        .max()
        .unwrap_or(0)
        .max(1);
    let t_max = samples
        .iter()
        .map(|s| s.frames.len().min(max_frames))
        .max()
        .unwrap_or(0)
        .max(1);
    let fv = JOINTS * 3;
    let mut tokens = vec![0u32; b * s_max];
    let mut gmask = vec![0f32; b * s_max];
    let mut inputs = vec![0f32; b * t_max * fv];
    let mut targets = vec![0f32; b * t_max * fv];
    let mut weights = vec![0f32; b * t_max * JOINTS];
    let mut fmask = vec![0f32; b * t_max];
    let mut counter = vec![0f32; b * t_max];
    let mut lengths = Vec::with_capacity(b);
    for (i, s) in samples.iter().enumerate() {
        anyhow::ensure!(
            s.frames.len() == s.confidence.len(),
            "sample {}: frames and confidence differ in length",
            s.id
        );
        let ids = model
            .tokens(&s.glosses)
            .with_context(|| format!("sample {}", s.id))?;
        for (k, id) in ids.into_iter().enumerate() {
            tokens[i * s_max + k] = id;
            gmask[i * s_max + k] = 1.0;
        }
        let len = s.frames.len();
        let t_len = len.min(max_frames);
        lengths.push((len, s.glosses.len()));
        for t in 0..t_max {
            let base = (i * t_max + t) * fv;
            // Input t: frame t−1 with unknown joints at rest; the rest frame before frame 0.
            for j in 0..JOINTS {
                for k in 0..3 {
                    let r = rest[j * 3 + k];
                    inputs[base + j * 3 + k] = if t == 0 || t > t_len {
                        r
                    } else {
                        let c = s.confidence[t - 1][j].clamp(0.0, 1.0);
                        c * s.frames[t - 1][j][k] + (1.0 - c) * r
                    };
                }
            }
            if t < t_len {
                for j in 0..JOINTS {
                    weights[(i * t_max + t) * JOINTS + j] = s.confidence[t][j].clamp(0.0, 1.0);
                    for k in 0..3 {
                        targets[base + j * 3 + k] = s.frames[t][j][k];
                    }
                }
                fmask[i * t_max + t] = 1.0;
                counter[i * t_max + t] = if len > 1 {
                    t as f32 / (len - 1) as f32
                } else {
                    1.0
                };
            }
        }
    }
    if let Some((std, rng)) = noise {
        for x in &mut inputs {
            *x += std * rng.normal();
        }
    }
    Ok(Batch {
        tokens: Tensor::from_vec(tokens, (b, s_max), dev)?,
        gloss_mask: Tensor::from_vec(gmask, (b, s_max), dev)?,
        inputs: Tensor::from_vec(inputs, (b, t_max, JOINTS, 3), dev)?,
        targets: Tensor::from_vec(targets, (b, t_max, JOINTS, 3), dev)?,
        weights: Tensor::from_vec(weights, (b, t_max, JOINTS, 1), dev)?,
        frame_mask: Tensor::from_vec(fmask, (b, t_max), dev)?,
        counter: Tensor::from_vec(counter, (b, t_max), dev)?,
        lengths,
    })
}

/// Scheduled sampling (Bengio et al. 2015, in the multi-pass form for transformers of Mihaylova &
/// Martins 2019): teacher-forced passes predict every frame, and with probability `share` the input
/// of frame t becomes the (detached) prediction of frame t−1 instead of the noisy ground truth, so
/// the model learns to continue from its own frames as it must when decoding freely. Each of
/// `passes` rounds feeds on the previous round's mixed inputs, so drift can build up over several
/// steps as it does in free decoding. Joints never observed keep their rest input, as in
/// [`crate::infer::decode`].
pub fn self_feed(
    model: &Stgt,
    mut batch: Batch,
    share: f32,
    passes: usize,
    rng: &mut Rng,
) -> anyhow::Result<Batch> {
    let (b, t, _, _) = batch.inputs.dims4()?;
    if share <= 0.0 || t < 2 {
        return Ok(batch);
    }
    let picked: Vec<f32> = (0..b * t)
        .map(|i| f32::from(u8::from(i % t > 0 && rng.uniform() < share)))
        .collect();
    let picked = Tensor::from_vec(picked, (b, t, 1, 1), model.device())?
        .broadcast_mul(&model.buffers.joint_observed.reshape((1, 1, JOINTS, 1))?)?;
    let kept = picked.affine(-1.0, 1.0)?;
    let truth = batch.inputs.clone();
    let enc = model.encode(&batch.tokens, &batch.gloss_mask)?;
    for _ in 0..passes.max(1) {
        let (pred, _) = model.forward(&enc, &batch.inputs)?;
        let shifted = Tensor::cat(
            &[truth.narrow(1, 0, 1)?, pred.detach().narrow(1, 0, t - 1)?],
            1,
        )?;
        batch.inputs = (shifted.broadcast_mul(&picked)? + truth.broadcast_mul(&kept)?)?;
    }
    Ok(batch)
}

/// The terms of the training loss and their weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWeights {
    /// Of the counter MSE.
    pub counter: f32,
    /// Of the guided-attention penalty (0: not computed).
    pub guided_attention: f32,
    /// Width of the guided-attention diagonal.
    pub guided_width: f32,
}

impl LossWeights {
    /// The weights a training config asks for.
    pub fn of(tc: &crate::model::TrainConfig) -> Self {
        LossWeights {
            counter: tc.counter_weight,
            guided_attention: tc.guided_attention,
            guided_width: tc.guided_width,
        }
    }

    /// These weights without the guided-attention term: joints and counter only, what dev
    /// evaluation compares across runs whatever their guidance.
    #[must_use]
    pub fn without_guidance(self) -> Self {
        LossWeights {
            guided_attention: 0.0,
            ..self
        }
    }
}

/// Masked joint MSE + counter MSE + guided-attention penalty, weighted, and the joint MSE alone.
pub fn loss(model: &Stgt, batch: &Batch, w: LossWeights) -> candle_core::Result<(Tensor, Tensor)> {
    let enc = model.encode(&batch.tokens, &batch.gloss_mask)?;
    let mut alignment = Vec::new();
    let (joints, counter) = model.forward_aligned(&enc, &batch.inputs, &mut alignment)?;
    let sq = (joints - &batch.targets)?
        .sqr()?
        .broadcast_mul(&batch.weights)?;
    let denom = (batch.weights.sum_all()? * 3.0)?.maximum(1e-6)?;
    let joint = (sq.sum_all()? / denom)?;
    let frames = batch.frame_mask.sum_all()?.maximum(1e-6)?;
    let csq = ((counter - &batch.counter)?.sqr()? * &batch.frame_mask)?.sum_all()?;
    let cmse = (csq / &frames)?;
    let mut total = (&joint + (cmse * f64::from(w.counter))?)?;
    if w.guided_attention > 0.0 && !alignment.is_empty() {
        let (_, _, t, s) = alignment[0].dims4()?;
        let guide = guide(&batch.lengths, t, s, w.guided_width, model.device())?;
        let mut penalty = Tensor::zeros((), DType::F32, model.device())?;
        for a in &alignment {
            let rows = a.dim(1)? as f64;
            let p = (a.broadcast_mul(&guide)?.sum_all()? / &frames)?;
            penalty = (penalty + (p / rows)?)?;
        }
        let scale = f64::from(w.guided_attention) / alignment.len() as f64;
        total = (total + (penalty * scale)?)?;
    }
    Ok((total, joint))
}

/// The guided-attention penalty `(B, 1, T, S)`: `1 − exp(−((n+½)/N − (t+½)/T)² / 2g²)` for frame t
/// and gloss n of a sequence of T frames and N glosses, 0 on padding. Attention weights sum to 1
/// over the glosses, so the mean penalty lies in [0, 1).
pub fn guide(
    lengths: &[(usize, usize)],
    t_max: usize,
    s_max: usize,
    width: f32,
    dev: &Device,
) -> candle_core::Result<Tensor> {
    let mut g = vec![0f32; lengths.len() * t_max * s_max];
    let two_g2 = 2.0 * f64::from(width) * f64::from(width);
    for (i, &(frames, glosses)) in lengths.iter().enumerate() {
        for t in 0..t_max.min(frames) {
            for n in 0..s_max.min(glosses) {
                let x = (n as f64 + 0.5) / glosses as f64 - (t as f64 + 0.5) / frames as f64;
                g[(i * t_max + t) * s_max + n] = (1.0 - (-x * x / two_g2).exp()) as f32;
            }
        }
    }
    Tensor::from_vec(g, (lengths.len(), 1, t_max, s_max), dev)
}
