//! `host-tools train`: teacher-forced training of the float STGT (docs/DESIGN.md §4, §10;
//! paper §IV-A-3).
//!
//! - AdamW, linear warm-up to `lr_max`, cosine decay to `lr_min` at the last step.
//! - Decoder input t is frame t−1 (the checkpoint's rest frame before frame 0) plus Gaussian noise
//!   (Progressive Transformers' remedy for regression to the mean); causal masks inside the model.
//! - Scheduled sampling (`self_feed`, [`self_feed`]): a share of those inputs, ramped up over the
//!   run, is the model's own prediction of frame t−1, so it learns to continue from its own frames.
//! - Loss: MSE on joints weighted by `Sample.confidence` (zero-confidence joints never contribute;
//!   their inputs are replaced by the rest frame) + `counter_weight` · MSE on the counter t/(T−1).
//! - Batches and noise are pure functions of (seed, step), so `--resume` continues exactly where an
//!   uninterrupted run would be.
//! - Output directory: `config.json`, `meta.json`, `model.safetensors` (best dev loss), and for resume
//!   `last.safetensors`, `optimizer.safetensors`, `state.json`; `loss.png` (train blue, dev red, log y).
//!   Every file is written atomically.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use candle_core::{Device, Tensor};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use stgt_core::graph::JOINTS;

use crate::dataset::{Dataset, Sample};
use crate::model::adam::AdamW;
use crate::model::checkpoint::{self, Meta};
use crate::model::{Buffers, Config, PAD, Stgt};
use crate::rng::Rng;

mod loss;
pub mod plot;
mod schedule;

pub use loss::{Batch, LossWeights, guide, loss, make_batch, self_feed};
pub use schedule::{batch_indices, learning_rate, self_feed_share};

/// Progress of a run, saved beside the checkpoint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Optimiser steps done.
    pub step: usize,
    /// Best dev loss so far (the weights in `model.safetensors`).
    pub best_dev: Option<f32>,
    /// (step, mean train loss since the previous evaluation).
    pub train_curve: Vec<(usize, f32)>,
    /// (step, dev loss).
    pub dev_curve: Vec<(usize, f32)>,
    /// Seconds spent training, summed over resumed sessions.
    pub seconds: f64,
}

/// Options of [`train`] that the command line does not expose.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// Continue the run in the output directory.
    pub resume: bool,
    /// Stop after this many new steps (simulates an interruption in tests).
    pub stop_after: Option<usize>,
    /// Show a progress bar.
    pub progress: bool,
    /// Write the initial checkpoint and return before the first step.
    pub init_only: bool,
}

/// A data set directory: ours (`manifest.json`) or Progressive Transformers' `.skels/.gloss/.files`.
pub fn load_dataset(dir: &Path) -> anyhow::Result<Dataset> {
    if dir.join("manifest.json").exists() || !dir.join("train.skels").exists() {
        Dataset::load(dir)
    } else {
        crate::data::pt::load(dir)
    }
}

/// Sorted gloss vocabulary of the training split, [`PAD`] first.
pub fn vocabulary(samples: &[Sample]) -> Vec<String> {
    let mut v: Vec<String> = samples
        .iter()
        .flat_map(|s| s.glosses.iter().cloned())
        .collect();
    v.sort();
    v.dedup();
    std::iter::once(PAD.to_string()).chain(v).collect()
}

/// Rest frame (confidence-weighted mean first frame of `samples`) and which joints are ever observed.
pub fn rest_statistics(samples: &[Sample]) -> ([[f32; 3]; JOINTS], [bool; JOINTS]) {
    let mut sum = [[0f64; 3]; JOINTS];
    let mut weight = [0f64; JOINTS];
    let mut observed = [false; JOINTS];
    for s in samples {
        if let (Some(f), Some(c)) = (s.frames.first(), s.confidence.first()) {
            for j in 0..JOINTS {
                // An unobserved joint may be NaN: 0 × NaN would poison the mean.
                if !(c[j] > 0.0 && f[j].iter().all(|v| v.is_finite())) {
                    continue;
                }
                for k in 0..3 {
                    sum[j][k] += f64::from(c[j] * f[j][k]);
                }
                weight[j] += f64::from(c[j]);
            }
        }
        for c in &s.confidence {
            for j in 0..JOINTS {
                observed[j] |= c[j] > 0.0;
            }
        }
    }
    let mut rest = [[0f32; 3]; JOINTS];
    for j in 0..JOINTS {
        if weight[j] > 0.0 {
            for k in 0..3 {
                rest[j][k] = (sum[j][k] / weight[j]) as f32;
            }
        }
    }
    (rest, observed)
}

fn dev_loss(model: &Stgt, dev: &[&Sample], cfg: &crate::model::TrainConfig) -> anyhow::Result<f32> {
    let mut total = 0f64;
    let mut count = 0usize;
    for chunk in dev.chunks(cfg.batch) {
        let batch = make_batch(model, chunk, cfg.max_frames, None)?;
        let (l, _) = loss(model, &batch, LossWeights::of(cfg).without_guidance())?;
        total += f64::from(l.to_scalar::<f32>()?) * chunk.len() as f64;
        count += chunk.len();
    }
    Ok(if count > 0 {
        (total / count as f64) as f32
    } else {
        f32::NAN
    })
}

/// One optimiser step `step` of the run `tc` on `train`: its batch, noise and self-feeding, the
/// loss, backward and AdamW. Returns the total loss and the joint MSE.
pub fn train_step(
    model: &Stgt,
    adam: &mut AdamW,
    train: &[Sample],
    tc: &crate::model::TrainConfig,
    step: usize,
) -> anyhow::Result<(f32, f32)> {
    let idx = batch_indices(train, tc.batch, tc.seed, step);
    let samples: Vec<&Sample> = idx.iter().map(|&i| &train[i]).collect();
    let mut noise_rng = Rng::new(tc.seed ^ (step as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    let batch = make_batch(
        model,
        &samples,
        tc.max_frames,
        Some((tc.input_noise, &mut noise_rng)),
    )?;
    let share = self_feed_share(tc, step);
    let batch = self_feed(model, batch, share, tc.self_feed_passes, &mut noise_rng)?;
    let (l, joint) = loss(model, &batch, LossWeights::of(tc))?;
    let grads = l.backward()?;
    adam.step(
        &grads,
        learning_rate(step, tc.steps, tc.lr_max, tc.lr_min, tc.warmup),
    )?;
    Ok((l.to_scalar::<f32>()?, joint.to_scalar::<f32>()?))
}

/// A fresh model and optimiser for `config` on `data`: vocabulary and rest frame from the training
/// split, graph buffers from the config, weights from the seed.
pub fn initialise(data: &Dataset, config: &Config) -> anyhow::Result<(Stgt, AdamW)> {
    let device = Device::Cpu;
    let vocab = vocabulary(&data.train);
    let mut buffers = Buffers::from_graph(&config.model, &device)?;
    let (rest, observed) = rest_statistics(&data.train);
    buffers.rest_frame = Tensor::from_vec(rest.concat(), (JOINTS, 3), &device)?;
    buffers.joint_observed = Tensor::from_vec(
        observed.iter().map(|&o| f32::from(u8::from(o))).collect(),
        JOINTS,
        &device,
    )?;
    let model = Stgt::new(&config.model, vocab, buffers, config.train.seed, &device)?;
    let adam = AdamW::new(model.store().vars(), config.train.weight_decay)?;
    Ok((model, adam))
}

/// Trains `config` on `data` into `out`; returns the final state.
pub fn train(data: &Dataset, config: &Config, out: &Path, opts: Options) -> anyhow::Result<State> {
    let tc = &config.train;
    anyhow::ensure!(
        !data.train.is_empty(),
        "the data set has no training samples"
    );
    let device = Device::Cpu;
    let state_path = out.join("state.json");
    let (model, mut state, mut adam) = if opts.resume {
        let (model, saved, saved_meta) = checkpoint::load(out, "last.safetensors", &device)
            .with_context(|| format!("--resume: no resumable run in {}", out.display()))?;
        anyhow::ensure!(
            saved_meta.fps == data.fps,
            "--resume: {} was trained at {} fps, the data set is at {} fps",
            out.display(),
            saved_meta.fps,
            data.fps
        );
        anyhow::ensure!(
            saved.model == config.model,
            "--resume: {} was trained with a different model config",
            out.display()
        );
        let mut check = saved.train.clone();
        check.steps = tc.steps;
        anyhow::ensure!(
            &check == tc,
            "--resume: train config differs from {} (only steps may change)",
            out.display()
        );
        let state: State = serde_json::from_str(
            &std::fs::read_to_string(&state_path)
                .with_context(|| format!("reading {}", state_path.display()))?,
        )
        .with_context(|| format!("{}: expected the training state", state_path.display()))?;
        let mut adam = AdamW::new(model.store().vars(), tc.weight_decay)?;
        let opt = checkpoint::load_tensors(&out.join("optimizer.safetensors"), &device)?;
        adam.load_state(&opt, state.step)?;
        (model, state, adam)
    } else {
        anyhow::ensure!(
            !state_path.exists(),
            "{} already holds a training run; pass --resume to continue it or choose another --out",
            out.display()
        );
        let (model, adam) = initialise(data, config)?;
        (model, State::default(), adam)
    };
    let meta = Meta {
        vocab: model.vocab.clone(),
        fps: data.fps,
    };
    if opts.init_only {
        save_progress(out, config, &meta, &model, &adam, &state, true)?;
        return Ok(state);
    }
    // The step-0 checkpoint above is the start of every PyTorch run, so only training refuses.
    for (name, w) in tc.pytorch_only_terms() {
        anyhow::ensure!(
            w == 0.0,
            "train.{name} is {w}: this trainer does not implement it; train with the PyTorch \
             trainer (python -m stgt_train, train/README.md) or set it to 0"
        );
    }
    let dev: Vec<&Sample> = data
        .dev
        .iter()
        .filter(|s| model.tokens(&s.glosses).is_ok())
        .collect();

    let end = opts
        .stop_after
        .map_or(tc.steps, |n| (state.step + n).min(tc.steps));
    let bar = if opts.progress {
        ProgressBar::new(tc.steps as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} steps  {msg}  elapsed {elapsed}  ETA {eta}",
        )
        .context("progress bar template")?,
    );
    bar.set_position(state.step as u64);
    let started = Instant::now();
    let first_step = state.step;
    let seconds_before = state.seconds;
    let mut window = (0f64, 0usize);
    while state.step < end {
        let step = state.step;
        let (lv, joint) = train_step(&model, &mut adam, &data.train, tc, step)?;
        anyhow::ensure!(
            lv.is_finite(),
            "training diverged at step {step}: loss {lv}"
        );
        window.0 += f64::from(lv);
        window.1 += 1;
        state.step += 1;
        bar.set_position(state.step as u64);
        bar.set_message(format!("loss {lv:.5} (joints {joint:.5})"));
        if bar.is_hidden() && opts.progress && state.step == first_step + 1 {
            // No terminal, so no bar: a log still hears from the first step.
            println!(
                "step {}: loss {lv:.5} ({:.2} s; a line every {} steps)",
                state.step,
                started.elapsed().as_secs_f64(),
                tc.eval_every.max(1)
            );
        }
        if state.step % tc.eval_every.max(1) == 0 || state.step == end {
            state
                .train_curve
                .push((state.step, (window.0 / window.1 as f64) as f32));
            window = (0.0, 0);
            let d = if dev.is_empty() {
                state.train_curve.last().map_or(f32::NAN, |x| x.1)
            } else {
                dev_loss(&model, &dev, tc)?
            };
            state.dev_curve.push((state.step, d));
            let best = state.best_dev.is_none_or(|b| d < b);
            if best {
                state.best_dev = Some(d);
            }
            state.seconds = seconds_before + started.elapsed().as_secs_f64();
            save_progress(out, config, &meta, &model, &adam, &state, best)?;
            let line = format!(
                "step {}: train {:.5}  dev {d:.5}  ({:.0} s)",
                state.step,
                state.train_curve.last().map_or(f32::NAN, |x| x.1),
                state.seconds
            );
            // A hidden bar (no terminal: logs, CI) drops its println, and logs need the line most.
            if bar.is_hidden() {
                println!("{line}");
            } else {
                bar.println(line);
            }
        }
    }
    bar.finish();
    Ok(state)
}

/// Writes the resumable run (`last.safetensors`, optimiser moments, `state.json`, `loss.png`) and,
/// when `best`, the weights `infer` loads (`model.safetensors`).
fn save_progress(
    out: &Path,
    config: &Config,
    meta: &Meta,
    model: &Stgt,
    adam: &AdamW,
    state: &State,
    best: bool,
) -> anyhow::Result<()> {
    if best {
        checkpoint::save(out, config, meta, model, "model.safetensors")?;
    }
    checkpoint::save(out, config, meta, model, "last.safetensors")?;
    checkpoint::save_tensors(&out.join("optimizer.safetensors"), &adam.state())?;
    crate::output::write_atomic(
        &out.join("state.json"),
        serde_json::to_string_pretty(state)?.as_bytes(),
    )?;
    crate::output::write_atomic(
        &out.join("loss.png"),
        &plot::loss_png(&state.train_curve, &state.dev_curve)?,
    )
}

/// A learnable synthetic corpus shaped like the fingerspelling one: `words` words of `letters`
/// letters (A–J), each letter a fixed pose held for `seconds` s with a smooth transition from the
/// previous one. Joints 8–15 (part of the left hand) have confidence 0, as in the `gsg` clips.
/// For tests and step timings only; never a substitute for real data.
pub fn synthetic(
    seed: u64,
    words: usize,
    fps: f32,
    letters: std::ops::RangeInclusive<usize>,
    seconds: std::ops::RangeInclusive<f32>,
) -> Dataset {
    let mut rng = Rng::new(seed);
    let alphabet: Vec<char> = ('A'..='J').collect();
    let poses: Vec<[[f32; 3]; JOINTS]> = alphabet
        .iter()
        .map(|_| {
            let mut p = [[0f32; 3]; JOINTS];
            for j in p.iter_mut() {
                for x in j.iter_mut() {
                    *x = 0.3 * rng.normal();
                }
            }
            p
        })
        .collect();
    let make = |n: usize, rng: &mut Rng| -> Vec<Sample> {
        (0..n)
            .map(|w| {
                let count = letters.start() + rng.below(letters.end() - letters.start() + 1);
                let word: Vec<usize> = (0..count).map(|_| rng.below(alphabet.len())).collect();
                let mut frames = Vec::new();
                let mut prev = [[0f32; 3]; JOINTS];
                for &l in &word {
                    let secs = seconds.start() + rng.uniform() * (seconds.end() - seconds.start());
                    let n = ((secs * fps).round() as usize).max(1);
                    for f in 0..n {
                        // Smoothstep over the first third of the letter, then hold.
                        let u = (f as f32 / (n as f32 / 3.0).max(1.0)).min(1.0);
                        let a = u * u * (3.0 - 2.0 * u);
                        let mut frame = [[0f32; 3]; JOINTS];
                        for j in 0..JOINTS {
                            for k in 0..3 {
                                frame[j][k] = prev[j][k] + a * (poses[l][j][k] - prev[j][k]);
                            }
                        }
                        frames.push(frame);
                    }
                    prev = poses[l];
                }
                let mut conf = [1f32; JOINTS];
                conf[8..16].fill(0.0);
                Sample {
                    id: format!("w{w}"),
                    glosses: word.iter().map(|&l| alphabet[l].to_string()).collect(),
                    confidence: vec![conf; frames.len()],
                    frames,
                }
            })
            .collect()
    };
    let train = make(words, &mut rng);
    let dev = make(words.div_ceil(5), &mut rng);
    let test = make(words.div_ceil(5), &mut rng);
    Dataset {
        fps,
        train,
        dev,
        test,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::{BiasInit, DecoderVariant, GraphKind, ModelConfig, TrainConfig};
    use std::path::PathBuf;

    pub(crate) fn tiny_train() -> TrainConfig {
        TrainConfig {
            steps: 4,
            batch: 4,
            lr_max: 3e-3,
            lr_min: 3e-4,
            warmup: 2,
            weight_decay: 0.0,
            input_noise: 0.01,
            self_feed: 0.5,
            self_feed_passes: 2,
            guided_attention: 0.5,
            guided_width: 0.2,
            hand_bones: 0.0,
            letter_head: 0.0,
            back_translation: 0.0,
            counter_weight: 1.0,
            eval_every: 2,
            seed: 3,
            max_frames: 64,
        }
    }

    fn tiny_config() -> Config {
        Config {
            model: ModelConfig {
                variant: DecoderVariant::StGsaGcn,
                graph: GraphKind::CM,
                d_model: 16,
                heads: 2,
                encoder_layers: 1,
                decoder_layers: 1,
                ffn: 32,
                laplacian_pe: 4,
                max_offset: 16,
                bias_init: BiasInit::Lsym,
            },
            train: tiny_train(),
        }
    }

    fn data() -> Dataset {
        synthetic(1, 8, 8.0, 2..=3, 0.5..=1.0)
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stgt-train-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn schedule_warms_up_then_decays_to_the_minimum() {
        assert_eq!(learning_rate(0, 100, 1e-3, 1e-4, 10), 1e-4);
        assert_eq!(learning_rate(9, 100, 1e-3, 1e-4, 10), 1e-3);
        assert_eq!(learning_rate(10, 100, 1e-3, 1e-4, 10), 1e-3);
        assert!((learning_rate(55, 100, 1e-3, 1e-4, 10) - 5.5e-4).abs() < 1e-12);
        assert!((learning_rate(100, 100, 1e-3, 1e-4, 10) - 1e-4).abs() < 1e-12);
    }

    #[test]
    fn rest_frame_is_the_confidence_weighted_mean_first_frame() {
        let d = data();
        let (rest, observed) = rest_statistics(&d.train);
        let n = d.train.len() as f32;
        let mean0: f32 = d.train.iter().map(|s| s.frames[0][20][1]).sum::<f32>() / n;
        assert!((rest[20][1] - mean0).abs() < 1e-6);
        assert_eq!(rest[9], [0.0; 3]);
        assert!(!observed[9] && observed[16]);
    }

    /// With every frame self-fed, input t (t ≥ 1) is the model's prediction of frame t−1 from the
    /// previous pass at observed joints, and the ground-truth input elsewhere; share 0 is a no-op.
    #[test]
    fn self_feeding_replaces_inputs_with_shifted_predictions() {
        let c = tiny_config();
        let d = data();
        let mut buffers = Buffers::from_graph(&c.model, &Device::Cpu).unwrap();
        let mut observed = vec![1f32; JOINTS];
        observed[7] = 0.0;
        buffers.joint_observed = Tensor::from_vec(observed, JOINTS, &Device::Cpu).unwrap();
        let m = Stgt::new(&c.model, vocabulary(&d.train), buffers, 1, &Device::Cpu).unwrap();
        let samples: Vec<&Sample> = d.train.iter().take(2).collect();
        let batch = || make_batch(&m, &samples, 64, None).unwrap();
        let truth: Vec<f32> = batch().inputs.flatten_all().unwrap().to_vec1().unwrap();
        let mut rng = Rng::new(5);
        let same = self_feed(&m, batch(), 0.0, 3, &mut rng).unwrap();
        assert_eq!(
            same.inputs.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            truth
        );
        let b = batch();
        let enc = m.encode(&b.tokens, &b.gloss_mask).unwrap();
        let pred: Vec<f32> = m
            .forward(&enc, &b.inputs)
            .unwrap()
            .0
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let fed = self_feed(&m, batch(), 1.0, 1, &mut rng).unwrap();
        let (_, t, _, _) = fed.inputs.dims4().unwrap();
        let fed: Vec<f32> = fed.inputs.flatten_all().unwrap().to_vec1().unwrap();
        let at = |i: usize, t_: usize, j: usize, k: usize| ((i * t + t_) * JOINTS + j) * 3 + k;
        for i in 0..2 {
            for t_ in 0..t {
                for j in 0..JOINTS {
                    for k in 0..3 {
                        let want = if t_ == 0 || j == 7 {
                            truth[at(i, t_, j, k)]
                        } else {
                            pred[at(i, t_ - 1, j, k)]
                        };
                        assert_eq!(
                            fed[at(i, t_, j, k)],
                            want,
                            "sample {i} frame {t_} joint {j}"
                        );
                    }
                }
            }
        }
        // A second pass feeds on the first pass's mixed inputs, so it differs from one pass.
        let twice = self_feed(&m, batch(), 1.0, 2, &mut rng).unwrap();
        assert_ne!(
            twice
                .inputs
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap(),
            fed
        );
    }

    #[test]
    fn the_attention_guide_follows_the_diagonal_and_ignores_padding() {
        // Two sequences: 4 frames over 2 glosses, and 2 frames over 1 gloss, padded to 4 × 2.
        let g = guide(&[(4, 2), (2, 1)], 4, 2, 0.2, &Device::Cpu).unwrap();
        let g: Vec<Vec<Vec<f32>>> = g.squeeze(1).unwrap().to_vec3().unwrap();
        // Frame 0 (centre 1/8) against gloss 0 (centre 1/4): 1 − exp(−(1/8)² / 0.08) = 0.17742.
        assert!((g[0][0][0] - 0.177_42).abs() < 1e-4, "{}", g[0][0][0]);
        // Against gloss 1 (centre 3/4): 1 − exp(−(5/8)² / 0.08) = 0.99243.
        assert!((g[0][0][1] - 0.992_43).abs() < 1e-4, "{}", g[0][0][1]);
        // The diagonal is cheap at both ends, the far corner dear.
        assert!(g[0][3][1] < 0.2 && g[0][3][0] > 0.99);
        // One gloss: frame centres 1/4 and 3/4 against gloss centre 1/2, equally far.
        assert!((g[1][0][0] - g[1][1][0]).abs() < 1e-6 && g[1][0][0] > 0.0);
        // Padding frames and glosses cost nothing.
        assert!(g[1][2].iter().chain(&g[1][3]).all(|&v| v == 0.0));
        assert!(g[1][0][1] == 0.0 && g[1][1][1] == 0.0);
    }

    #[test]
    fn the_guided_attention_term_adds_to_the_loss_only_when_weighted() {
        let c = tiny_config();
        let d = data();
        let m = Stgt::new(
            &c.model,
            vocabulary(&d.train),
            Buffers::from_graph(&c.model, &Device::Cpu).unwrap(),
            1,
            &Device::Cpu,
        )
        .unwrap();
        let batch = make_batch(&m, &d.train.iter().collect::<Vec<_>>(), 64, None).unwrap();
        let value = |w: LossWeights| loss(&m, &batch, w).unwrap().0.to_scalar::<f32>().unwrap();
        let with = value(LossWeights::of(&c.train));
        let without = value(LossWeights::of(&c.train).without_guidance());
        // An untrained model attends nearly uniformly, so the penalty is well above 0.
        assert!(with > without + 0.01, "{with} vs {without}");
    }

    #[test]
    fn zero_confidence_joints_never_contribute() {
        let c = tiny_config();
        let mut d = data();
        let vocab = vocabulary(&d.train);
        let m = Stgt::new(
            &c.model,
            vocab,
            Buffers::from_graph(&c.model, &Device::Cpu).unwrap(),
            1,
            &Device::Cpu,
        )
        .unwrap();
        let l1 = loss(
            &m,
            &make_batch(&m, &d.train.iter().collect::<Vec<_>>(), 64, None).unwrap(),
            LossWeights::of(&c.train),
        )
        .unwrap()
        .0;
        for s in &mut d.train {
            for f in &mut s.frames {
                f[10] = [100.0, -100.0, 7.0];
            }
        }
        let l2 = loss(
            &m,
            &make_batch(&m, &d.train.iter().collect::<Vec<_>>(), 64, None).unwrap(),
            LossWeights::of(&c.train),
        )
        .unwrap()
        .0;
        assert_eq!(
            l1.to_scalar::<f32>().unwrap(),
            l2.to_scalar::<f32>().unwrap()
        );
    }

    #[test]
    fn the_rest_frame_ignores_unobserved_nan_joints() {
        let mut frame = [[0.5f32; 3]; JOINTS];
        frame[9] = [f32::NAN; 3];
        let mut conf = [1.0f32; JOINTS];
        conf[9] = 0.0;
        let s = Sample {
            id: "X".into(),
            glosses: vec!["A".into()],
            frames: vec![frame],
            confidence: vec![conf],
        };
        let (rest, observed) = rest_statistics(&[s]);
        assert!(rest.iter().flatten().all(|v| v.is_finite()));
        assert_eq!(rest[0], [0.5; 3]);
        assert!(!observed[9] && observed[0]);
    }

    #[test]
    fn a_few_steps_lower_the_loss() {
        let mut c = tiny_config();
        c.train.steps = 30;
        c.train.eval_every = 30;
        let d = data();
        let out = tmp("lower");
        let state = train(&d, &c, &out, Options::default()).unwrap();
        let (m, _, _) = checkpoint::load(&out, "last.safetensors", &Device::Cpu).unwrap();
        let (fresh, _, _) = {
            let vocab = vocabulary(&d.train);
            let mut b = Buffers::from_graph(&c.model, &Device::Cpu).unwrap();
            b.rest_frame = m.buffers.rest_frame.clone();
            (
                Stgt::new(&c.model, vocab, b, c.train.seed, &Device::Cpu).unwrap(),
                (),
                (),
            )
        };
        let all: Vec<&Sample> = d.train.iter().collect();
        let w = LossWeights::of(&c.train);
        let before = loss(&fresh, &make_batch(&fresh, &all, 64, None).unwrap(), w)
            .unwrap()
            .0
            .to_scalar::<f32>()
            .unwrap();
        let after = loss(&m, &make_batch(&m, &all, 64, None).unwrap(), w)
            .unwrap()
            .0
            .to_scalar::<f32>()
            .unwrap();
        assert!(after < 0.5 * before, "loss {before} -> {after}");
        assert_eq!(state.step, 30);
        let png = image::load_from_memory(&std::fs::read(out.join("loss.png")).unwrap()).unwrap();
        assert_eq!((png.width(), png.height()), (800, 500));
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn resume_continues_exactly() {
        let c = tiny_config();
        let d = data();
        let (a, b) = (tmp("full"), tmp("resumed"));
        let full = train(&d, &c, &a, Options::default()).unwrap();
        let first = train(
            &d,
            &c,
            &b,
            Options {
                stop_after: Some(2),
                ..Options::default()
            },
        )
        .unwrap();
        assert_eq!(first.step, 2);
        let resumed = train(
            &d,
            &c,
            &b,
            Options {
                resume: true,
                ..Options::default()
            },
        )
        .unwrap();
        assert_eq!(resumed.step, 4);
        assert_eq!(resumed.train_curve, full.train_curve);
        assert_eq!(resumed.dev_curve, full.dev_curve);
        let wa = checkpoint::load_tensors(&a.join("last.safetensors"), &Device::Cpu).unwrap();
        let wb = checkpoint::load_tensors(&b.join("last.safetensors"), &Device::Cpu).unwrap();
        assert_eq!(wa.len(), wb.len());
        for (name, ta) in &wa {
            let x = ta.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let y = wb[name].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(x, y, "{name}");
        }
        std::fs::remove_dir_all(&a).unwrap();
        std::fs::remove_dir_all(&b).unwrap();
    }

    #[test]
    fn an_init_only_checkpoint_resumes_into_the_uninterrupted_run() {
        let c = tiny_config();
        let d = data();
        let (a, b) = (tmp("init-full"), tmp("init-only"));
        let full = train(&d, &c, &a, Options::default()).unwrap();
        let init = Options {
            init_only: true,
            ..Options::default()
        };
        assert_eq!(train(&d, &c, &b, init).unwrap().step, 0);
        let saved: State =
            serde_json::from_str(&std::fs::read_to_string(b.join("state.json")).unwrap()).unwrap();
        assert_eq!(saved, State::default());
        let resume = Options {
            resume: true,
            ..Options::default()
        };
        let resumed = train(&d, &c, &b, resume).unwrap();
        assert_eq!(resumed.train_curve, full.train_curve);
        assert_eq!(resumed.dev_curve, full.dev_curve);
        std::fs::remove_dir_all(&a).unwrap();
        std::fs::remove_dir_all(&b).unwrap();
    }

    #[test]
    fn the_pytorch_only_terms_are_refused_but_their_step_0_checkpoint_is_written() {
        let d = data();
        for name in ["hand_bones", "letter_head", "back_translation"] {
            let mut c = tiny_config();
            match name {
                "hand_bones" => c.train.hand_bones = 0.5,
                "letter_head" => c.train.letter_head = 0.5,
                _ => c.train.back_translation = 0.5,
            }
            let out = tmp(&format!("pytorch-only-{name}"));
            let init = Options {
                init_only: true,
                ..Options::default()
            };
            assert_eq!(train(&d, &c, &out, init).unwrap().step, 0);
            let resume = Options {
                resume: true,
                ..Options::default()
            };
            let err = train(&d, &c, &out, resume).unwrap_err();
            assert!(
                format!("{err:#}").contains(&format!("train.{name}")),
                "{err:#}"
            );
            std::fs::remove_dir_all(&out).unwrap();
        }
    }

    #[test]
    fn resume_rejects_another_config() {
        let c = tiny_config();
        let d = data();
        let out = tmp("reject");
        train(
            &d,
            &c,
            &out,
            Options {
                stop_after: Some(2),
                ..Options::default()
            },
        )
        .unwrap();
        let mut other = c.clone();
        other.train.lr_max = 1.0;
        let err = train(
            &d,
            &other,
            &out,
            Options {
                resume: true,
                ..Options::default()
            },
        )
        .unwrap_err();
        assert!(
            format!("{err:#}").contains("train config differs"),
            "{err:#}"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
