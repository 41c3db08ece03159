//! When things happen over a run: the learning rate at each step, which samples each step's batch
//! holds, and how much of the decoder input is the model's own (scheduled sampling). Each is a pure
//! function of the config, the seed and the step, so `--resume` continues exactly where an
//! uninterrupted run would be, and the PyTorch trainer (`train/stgt_train`) follows the same order.

use crate::dataset::Sample;
use crate::model::TrainConfig;
use crate::rng::Rng;

/// Learning rate before step `step` (0-based) of `total`: linear warm-up, then cosine decay.
pub fn learning_rate(step: usize, total: usize, lr_max: f64, lr_min: f64, warmup: usize) -> f64 {
    if step < warmup {
        return lr_max * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let progress = ((step - warmup) as f64 / span).min(1.0);
    lr_min + 0.5 * (lr_max - lr_min) * (1.0 + (std::f64::consts::PI * progress).cos())
}

/// The share of decoder inputs self-fed at `step` (`self_feed`, ramped up linearly from 0).
pub fn self_feed_share(tc: &TrainConfig, step: usize) -> f32 {
    tc.self_feed * step as f32 / tc.steps.max(1) as f32
}

/// Sample indices of `step`: a fresh permutation per epoch from (seed, epoch), cut into batches of
/// similar length (to limit padding) whose order is shuffled too.
pub fn batch_indices(samples: &[Sample], batch: usize, seed: u64, step: usize) -> Vec<usize> {
    let n = samples.len();
    let per_epoch = n.div_ceil(batch).max(1);
    let epoch = step / per_epoch;
    let mut rng = Rng::new(
        seed.wrapping_mul(0x9E37_79B9)
            .wrapping_add(epoch as u64 + 1),
    );
    let mut order: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut order);
    // Sort within windows of 8 batches by length, then shuffle the batches.
    for w in order.chunks_mut(batch * 8) {
        w.sort_by_key(|&i| samples[i].frames.len());
    }
    let mut batches: Vec<Vec<usize>> = order.chunks(batch).map(<[usize]>::to_vec).collect();
    rng.shuffle(&mut batches);
    batches.swap_remove(step % per_epoch)
}
