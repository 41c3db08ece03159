//! `host-tools convert-weights`: a float checkpoint (docs/TENSORS.md) → the device model file
//! (weights-format/SPEC.md) under the numeric contract of docs/DESIGN.md §5.
//!
//! Steps: read `config.json`, `meta.json`, `model.safetensors`; reject a tensor set that is not exactly
//! the config's (naming the tensor and both shapes); quantise every linear weight per output channel;
//! calibrate the static activation scales by decoding real training data with the device decoder in
//! its float calibration mode (see [`calibrate`] for method and data); write the file atomically.

pub mod calibrate;
pub mod quantize;

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, Result};
use candle_core::{Device, Tensor};
use stgt_core::graph::JOINTS;
use stgt_core::model::schema::Presence;
use stgt_core::model::{Leaf, TensorName, is_attention_scale, takes_input_scale};
use stgt_weights::DType;
use stgt_weights::model::{ModelConfig as FileConfig, ModelFile, NormPlacement, TensorData};

use crate::model::checkpoint::{self, Meta};
use crate::model::{Config, ModelConfig, schema};
use calibrate::Method;
use quantize::WeightError;

/// A checkpoint read from disk and checked against its config.
#[derive(Debug)]
pub struct Checkpoint {
    /// Model + train config.
    pub config: Config,
    /// Vocabulary and fps.
    pub meta: Meta,
    /// Every tensor, exactly the set the config requires.
    pub tensors: HashMap<String, Tensor>,
}

impl Checkpoint {
    /// Reads and validates `dir`.
    pub fn load(dir: &Path) -> Result<Self> {
        let (_, config, meta, tensors) =
            checkpoint::load_checked(dir, "model.safetensors", &Device::Cpu)?;
        Ok(Checkpoint {
            config,
            meta,
            tensors,
        })
    }

    /// Number of scalar parameters (buffers excluded).
    pub fn parameters(&self) -> usize {
        self.tensors
            .iter()
            .filter(|(n, _)| !n.starts_with("buffers."))
            .map(|(_, t)| t.elem_count())
            .sum()
    }
}

/// Header fields a checkpoint does not determine.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// `max_glosses`.
    pub max_glosses: u16,
    /// `max_frames`.
    pub max_frames: u16,
    /// `window` (W).
    pub window: u16,
    /// `counter_stop`.
    pub counter_stop: f32,
}

fn file_config(m: &ModelConfig, meta: &Meta, limits: Limits) -> Result<FileConfig> {
    // `pt` has frame tokens: no joint positional encoding in the file.
    let pe_k = if m.variant.joint_tokens() {
        m.laplacian_pe
    } else {
        0
    };
    let small = |v: usize, what: &str| -> Result<u8> {
        u8::try_from(v).with_context(|| format!("{what} {v} does not fit the model header"))
    };
    let wide = |v: usize, what: &str| -> Result<u16> {
        u16::try_from(v).with_context(|| format!("{what} {v} does not fit the model header"))
    };
    anyhow::ensure!(
        meta.fps <= stgt_weights::model::MAX_FPS,
        "fps {} does not fit the model header (at most {})",
        meta.fps,
        stgt_weights::model::MAX_FPS
    );
    Ok(FileConfig {
        variant: m.variant,
        graph: m.graph,
        // The candle model is post-LN (docs/TENSORS.md).
        norm: NormPlacement::Post,
        d_model: wide(m.d_model, "d_model")?,
        heads: small(m.heads, "heads")?,
        encoder_layers: small(m.encoder_layers, "encoder_layers")?,
        decoder_layers: small(m.decoder_layers, "decoder_layers")?,
        ffn_dim: wide(m.ffn, "ffn")?,
        vocab_size: wide(meta.vocab.len(), "vocabulary size")?,
        joints: small(JOINTS, "joints")?,
        pe_k: small(pe_k, "laplacian_pe")?,
        max_glosses: limits.max_glosses,
        max_frames: limits.max_frames,
        window: limits.window,
        fps: meta.fps,
        layer_norm_eps: 1e-5,
        counter_stop: limits.counter_stop,
    })
}

/// The model file of a validated checkpoint with every activation input scale still 0, and the
/// weight quantisation error of every int8 tensor (name order).
pub fn build(ckpt: &Checkpoint, limits: Limits) -> Result<(ModelFile, Vec<WeightError>)> {
    build_from(&ckpt.config.model, &ckpt.meta, &ckpt.tensors, limits)
}

/// [`build`] from the parts of a checkpoint (`tensors` already validated against `model`).
pub fn build_from(
    model: &ModelConfig,
    meta: &Meta,
    tensors_in: &HashMap<String, Tensor>,
    limits: Limits,
) -> Result<(ModelFile, Vec<WeightError>)> {
    let config = file_config(model, meta, limits)?;
    let edges = stgt_core::graph::edges_of(model.graph).to_vec();
    let laplacian_pe: Vec<f32> = if config.pe_k == 0 {
        Vec::new()
    } else {
        let name = TensorName::LAPLACIAN_PE.to_string();
        tensors_in
            .get(&name)
            .with_context(|| format!("missing tensor {name}"))?
            .flatten_all()?
            .to_vec1()?
    };
    // The network's table (stgt-core `model::schema`) says which tensors the file holds and how:
    // the checkpoint's own, int8 where the table says so, and the attention scales it adds.
    let table = schema::tensors(&schema::network(model, meta.vocab.len()));
    let mut tensors = Vec::with_capacity(table.len());
    let mut errors = Vec::new();
    for spec in &table {
        let name = spec.name.to_string();
        if !spec.checkpoint() {
            // Activation scales (and optional refine scales) are written by calibration; the
            // attention scales are one-element F32 tensors, 0 until calibrated.
            if spec.presence == Presence::Device {
                tensors.push(TensorData::f32(&name, &[1], &[0.0]));
            }
            continue;
        }
        let t = tensors_in
            .get(&name)
            .with_context(|| format!("missing tensor {name}"))?;
        anyhow::ensure!(
            t.dims() == spec.shape.dims(),
            "tensor {name} has shape {:?}, the network's table {:?}",
            t.dims(),
            spec.shape.dims()
        );
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        match (spec.dtype, t.dims()) {
            (DType::I8, &[rows, cols]) => {
                let (td, e) = quantize::linear(&name, [rows, cols], &values)?;
                tensors.push(td);
                errors.push(e);
            }
            _ => tensors.push(quantize::float(&name, t.dims(), &values)?),
        }
    }
    let known: std::collections::HashSet<String> = table
        .iter()
        .filter(|t| t.checkpoint())
        .map(|t| t.name.to_string())
        .collect();
    if let Some(extra) = tensors_in.keys().filter(|n| !known.contains(*n)).min() {
        anyhow::bail!("tensor {extra} is not in the network's table for this config");
    }
    tensors.sort_by(|a, b| a.name.cmp(&b.name));
    errors.sort_by(|a, b| a.name.cmp(&b.name));
    Ok((
        ModelFile {
            config,
            vocab: meta.vocab.clone(),
            edges,
            laplacian_pe,
            tensors,
        },
        errors,
    ))
}

/// Bias correction (Nagel et al. 2019, "Data-free quantization through weight equalization and
/// bias correction", §4.2): int8 weight rounding leaves each layer a systematic output error
/// `(W − Ŵ)·E[x]`, which a decoder that feeds on its own frames accumulates as drift. Adding it to
/// the layer's bias removes it on average. `E[x]` is the per-channel input mean from calibration;
/// layers without a bias or never observed are left alone. Returns how many biases changed.
///
/// Only the weights' rounding error is corrected: the activations' `Ŵ·E[x − x̂]` is near
/// zero-mean, so its estimate is mostly noise and correcting it made free running worse
/// (docs/CALIBRATION.md).
pub fn correct_biases(
    file: &mut ModelFile,
    tensors_in: &HashMap<String, Tensor>,
    cal: &calibrate::Calibration,
) -> Result<usize> {
    let mut deltas: Vec<(String, Vec<f64>)> = Vec::new();
    for t in &file.tensors {
        let Some(prefix) = t.name.strip_suffix(".weight") else {
            continue;
        };
        if t.dtype != DType::I8 {
            continue;
        }
        let (Some(mean), Some(w)) = (cal.input_mean(&t.name), tensors_in.get(&t.name)) else {
            continue;
        };
        let w: Vec<f32> = w.flatten_all()?.to_vec1()?;
        let cols = mean.len();

        anyhow::ensure!(
            cols > 0 && w.len() == t.data.len() && w.len().is_multiple_of(cols),
            "{}: calibration width {cols} does not match the weight",
            t.name
        );
        let delta = w
            .chunks_exact(cols)
            .zip(t.data.chunks_exact(cols))
            .zip(&t.scales)
            .map(|((wr, qr), &s)| {
                wr.iter()
                    .zip(qr)
                    .zip(&mean)
                    .map(|((&a, &q), m)| {
                        (f64::from(a) - f64::from(q.cast_signed()) * f64::from(s)) * m
                    })
                    .sum()
            })
            .collect();
        deltas.push((format!("{prefix}.bias"), delta));
    }
    let mut changed = 0;
    for (bias, delta) in deltas {
        let Some(t) = file.tensors.iter_mut().find(|t| t.name == bias) else {
            continue;
        };
        anyhow::ensure!(
            t.dtype == DType::F32 && t.data.len() == 4 * delta.len(),
            "{bias}: expected {} f32 values",
            delta.len()
        );
        for (b, d) in t.data.chunks_exact_mut(4).zip(&delta) {
            let v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]) + *d as f32;
            b.copy_from_slice(&v.to_le_bytes());
        }
        changed += 1;
    }
    Ok(changed)
}

/// Sets every static activation scale from calibration: the `input_scale` of each int8 weight and
/// the value of each attention scale tensor. Every one must have been observed except the
/// embedding's (a lookup, not a product); an observed name with no such tensor is an error too, so
/// host and decoder can never silently disagree on names.
pub fn apply_scales(file: &mut ModelFile, scales: &[calibrate::InputScale]) -> Result<()> {
    // Finite but huge weights (a 1e30 norm) calibrate to finite scales and an int8 model whose
    // outputs are 1e30: refuse them here, naming the first product they overflow.
    if let Some(s) = scales
        .iter()
        .find(|s| !s.max.is_finite() || s.max > MAX_ACTIVATION || !s.scale.is_finite())
    {
        anyhow::bail!(
            "the calibrated input of {} reaches |x| = {:e}, beyond {MAX_ACTIVATION:e}: the float \
             model's weights overflow (check the checkpoint)",
            s.name,
            s.max
        );
    }
    let by_name: HashMap<&str, f32> = scales.iter().map(|s| (s.name.as_str(), s.scale)).collect();
    let mut used = 0;
    for t in &mut file.tensors {
        let is_weight = takes_input_scale(&t.name, t.dtype);
        let is_scale = is_attention_scale(&t.name);
        if !(is_weight || is_scale) {
            continue;
        }
        let &s = by_name.get(t.name.as_str()).with_context(|| {
            format!(
                "calibration never observed the input of {} (does the decoder report every product?)",
                t.name
            )
        })?;
        anyhow::ensure!(
            s > 0.0 && s.is_finite(),
            "calibrated scale of {} is {s}: its input was all zeros on the calibration data",
            t.name
        );
        used += 1;
        if is_weight {
            t.input_scale = s;
        } else {
            t.data = s.to_le_bytes().to_vec();
        }
    }
    if used != by_name.len() {
        let known: std::collections::HashSet<&str> =
            file.tensors.iter().map(|t| t.name.as_str()).collect();
        let stray: Vec<&str> = by_name
            .keys()
            .copied()
            .filter(|n| !known.contains(n))
            .collect();
        anyhow::bail!(
            "calibration observed inputs of unknown tensors: {}",
            stray.join(", ")
        );
    }
    Ok(())
}

/// Gives every calibrated Linear a `<layer>.refine_scale` of `input_scale / 254` (the residual of
/// rounding at `input_scale` lies within half a step), keeping the table in name order. Returns
/// how many.
pub fn refine_all(file: &mut ModelFile) -> usize {
    refine_layers(file, &[""])
}

/// [`refine_all`] for the calibrated Linears whose name starts with one of `prefixes` (a layer
/// that already has a `refine_scale` keeps it). Returns how many were added.
pub fn refine_layers(file: &mut ModelFile, prefixes: &[&str]) -> usize {
    let has: std::collections::BTreeSet<String> =
        file.tensors.iter().map(|t| t.name.clone()).collect();
    let added: Vec<TensorData> = file
        .tensors
        .iter()
        .filter(|t| takes_input_scale(&t.name, t.dtype) && t.input_scale > 0.0)
        .filter(|t| prefixes.iter().any(|p| t.name.starts_with(p)))
        .filter_map(|t| {
            let prefix = t.name.strip_suffix(Leaf::Weight.suffix())?;
            let name = format!("{prefix}{}", Leaf::RefineScale.suffix());
            (!has.contains(&name)).then(|| TensorData::f32(&name, &[1], &[t.input_scale / 254.0]))
        })
        .collect();
    let n = added.len();
    file.tensors.extend(added);
    file.tensors
        .sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
    n
}

/// What `convert-weights` prints.
#[derive(Debug, serde::Serialize)]
pub struct Report {
    /// Scalar parameters of the checkpoint (buffers excluded).
    pub parameters: usize,
    /// Bytes of the written model file.
    pub file_bytes: usize,
    /// Calibration method.
    pub method: Method,
    /// Train sequences decoded for calibration.
    pub calibration_sequences: usize,
    /// Frames decoded for calibration (teacher-forced + free-running).
    pub calibration_frames: usize,
    /// Layer biases changed by [`correct_biases`] (0 with `--no-bias-correction`).
    pub biases_corrected: usize,
    /// Linears given a `refine_scale` by [`refine_all`] (0 without `--refine-all`).
    pub refined_layers: usize,
    /// Weight quantisation error per int8 tensor.
    pub weights: Vec<WeightError>,
    /// Scale and clipping per activation input.
    pub activations: Vec<calibrate::InputScale>,
}

/// Largest activation magnitude calibration accepts at any int8 product's input: a trained model's
/// are within a few hundred (coordinates in shoulder widths, normalised residuals, scores).
pub const MAX_ACTIVATION: f64 = 1e6;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BiasInit, DecoderVariant, GraphKind};
    use candle_core::DType as CDType;
    use stgt_core::decode::{Decoder, MemoryPlan};
    use stgt_weights::model::ModelView;

    fn parts() -> (ModelConfig, Meta, HashMap<String, Tensor>) {
        let cfg = ModelConfig {
            variant: DecoderVariant::StGsa,
            graph: GraphKind::C,
            d_model: 8,
            heads: 2,
            encoder_layers: 1,
            decoder_layers: 1,
            ffn: 16,
            laplacian_pe: 4,
            max_offset: 8,
            bias_init: BiasInit::Lsym,
        };
        let vocab: Vec<String> = ["<pad>", "A", "B"].map(String::from).to_vec();
        let tensors = checkpoint::expected(&cfg, &vocab)
            .into_iter()
            .map(|(n, s)| {
                let t = Tensor::ones(s.as_slice(), CDType::F32, &Device::Cpu).unwrap();
                (n, t)
            })
            .collect();
        (cfg, Meta { vocab, fps: 25.0 }, tensors)
    }

    const LIMITS: Limits = Limits {
        max_glosses: 4,
        max_frames: 8,
        window: 8,
        counter_stop: 0.97,
    };

    fn scale(name: &str, s: f32) -> calibrate::InputScale {
        calibrate::InputScale {
            name: name.into(),
            observed: 1,
            max: 1.0,
            clip: 1.0,
            scale: s,
            clipped: 0.0,
        }
    }

    /// The corrected bias is the float bias plus `(W − Ŵ)·E[x]`, recomputed here by hand from the
    /// int8 values in the file; weights with no observed mean keep their bias.
    #[test]
    fn bias_correction_adds_the_mean_weight_rounding_error() {
        let (cfg, meta, mut tensors) = parts();
        let name = "decoder.joint_out.weight";
        let dims = tensors[name].dims().to_vec();
        let (rows, cols) = (dims[0], dims[1]);
        let w: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 7919) % 1000) as f32 / 700.0 - 0.6)
            .collect();
        tensors.insert(
            name.into(),
            Tensor::from_vec(w.clone(), (rows, cols), &Device::Cpu).unwrap(),
        );
        let (mut file, _) = build_from(&cfg, &meta, &tensors, LIMITS).unwrap();
        let before = file.clone();
        let mean: Vec<f64> = (0..cols).map(|i| 0.5 - i as f64 * 0.1).collect();
        let mut cal = calibrate::Calibration::default();
        cal.widths.insert(name.into(), cols);
        let rows_seen: Vec<f32> = [mean.clone(), mean.clone()]
            .concat()
            .iter()
            .map(|&m| m as f32)
            .collect();
        cal.observe(name, &rows_seen);
        assert_eq!(correct_biases(&mut file, &tensors, &cal).unwrap(), 1);
        let get = |f: &ModelFile, n: &str| f.tensors.iter().find(|t| t.name == n).unwrap().clone();
        let q = get(&file, name);
        let f32s = |t: &TensorData| -> Vec<f32> {
            t.data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        };
        let (b0, b1) = (
            f32s(&get(&before, "decoder.joint_out.bias")),
            f32s(&get(&file, "decoder.joint_out.bias")),
        );
        let mut moved = 0.0f64;
        for o in 0..rows {
            let want: f64 = (0..cols)
                .map(|i| {
                    let wq =
                        f64::from((q.data[o * cols + i]).cast_signed()) * f64::from(q.scales[o]);
                    (f64::from(w[o * cols + i]) - wq) * mean[i] as f32 as f64
                })
                .sum();
            assert!(
                (f64::from(b1[o] - b0[o]) - want).abs() < 1e-6,
                "channel {o}: {} vs {want}",
                b1[o] - b0[o]
            );
            moved += want.abs();
        }
        assert!(moved > 1e-5, "the case must have rounding error to correct");
        // Every other tensor is untouched.
        for (a, b) in before.tensors.iter().zip(&file.tensors) {
            if a.name != "decoder.joint_out.bias" {
                assert_eq!(a, b);
            }
        }
    }

    #[test]
    fn the_file_has_int8_weights_and_zeroed_attention_scales() {
        let (cfg, meta, tensors) = parts();
        let (file, errors) = build_from(&cfg, &meta, &tensors, LIMITS).unwrap();
        let get = |n: &str| file.tensors.iter().find(|t| t.name == n).unwrap();
        let q = get("decoder.layers.0.temporal.attn.q.weight");
        assert_eq!(q.dtype, DType::I8);
        // All ones: scale 1/127, every value 127, no error.
        assert_eq!(q.scales, vec![1.0 / 127.0; 8]);
        assert!(q.data.iter().all(|&b| b as i8 == 127));
        assert!(errors.iter().all(|e| e.rel_rms < 1e-6));
        let p = get("decoder.layers.0.temporal.attn.p_scale");
        assert_eq!(
            (p.shape.as_slice(), p.data.as_slice()),
            (&[1u32][..], &[0u8; 4][..])
        );
        assert_eq!(get("decoder.layers.0.norm_s.weight").dtype, DType::F32);
        assert_eq!(file.config.vocab_size, 3);
        assert_eq!(file.laplacian_pe.len(), 50 * 4);
    }

    /// The checkpoint's frame rate goes into the header exactly; one above the format's limit is
    /// refused by name rather than by the format's range check.
    #[test]
    fn the_frame_rate_is_kept_exactly_and_bounded() {
        let (cfg, mut meta, tensors) = parts();
        meta.fps = 12.5;
        let (file, _) = build_from(&cfg, &meta, &tensors, LIMITS).unwrap();
        assert_eq!(file.config.fps, 12.5);
        meta.fps = 200.0;
        let e = build_from(&cfg, &meta, &tensors, LIMITS).unwrap_err();
        assert_eq!(
            e.to_string(),
            "fps 200 does not fit the model header (at most 120)"
        );
    }

    #[test]
    fn scales_must_cover_every_product_and_name_nothing_else() {
        let (cfg, meta, tensors) = parts();
        let (mut file, _) = build_from(&cfg, &meta, &tensors, LIMITS).unwrap();
        let wanted: Vec<String> = file
            .tensors
            .iter()
            .filter(|t| takes_input_scale(&t.name, t.dtype) || is_attention_scale(&t.name))
            .map(|t| t.name.clone())
            .collect();
        let all: Vec<_> = wanted.iter().map(|n| scale(n, 0.5)).collect();
        let missing = &all[1..];
        let e = apply_scales(&mut file.clone(), missing)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&wanted[0]), "{e}");
        let mut stray = all.clone();
        stray.push(scale("decoder.nonsense.weight", 0.5));
        let e = apply_scales(&mut file.clone(), &stray)
            .unwrap_err()
            .to_string();
        assert!(e.contains("decoder.nonsense.weight"), "{e}");
        // Finite but overflowing, as from a 1e30 LayerNorm weight.
        let mut huge = all.clone();
        huge[0].max = 1e30;
        huge[0].scale = (1e30 / 127.0) as f32;
        let e = apply_scales(&mut file.clone(), &huge)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&wanted[0]) && e.contains("overflow"), "{e}");
        apply_scales(&mut file, &all).unwrap();
        let p = file
            .tensors
            .iter()
            .find(|t| t.name == "decoder.layers.0.cross_attn.p_scale")
            .unwrap();
        assert_eq!(p.data, 0.5f32.to_le_bytes());
        let view_bytes = file.to_bytes().unwrap();
        let view = ModelView::parse(&view_bytes).unwrap();
        let plan = MemoryPlan::for_model(&view, 2).unwrap();
        let (mut f, mut i) = (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes]);
        Decoder::start(&view, &[1, 2], &mut f, &mut i).unwrap();
    }

    /// `--refine-all` on a calibrated file: every calibrated Linear gets `input_scale / 254`, the
    /// table stays in name order, and the int8 decode moves closer to the f32 mode of the same
    /// weights (the activations' rounding is what the residual pass removes).
    #[test]
    fn refining_every_linear_brings_int8_closer_to_f32_activations() {
        use crate::dataset::Sample;
        use stgt_core::decode::{Frame, Observer};
        let (mut cfg, meta, _) = parts();
        cfg.variant = DecoderVariant::Pt;
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        };
        let tensors: HashMap<String, Tensor> = checkpoint::expected(&cfg, &meta.vocab)
            .into_iter()
            .map(|(n, s)| {
                let len: usize = s.iter().product();
                let gain = if n.contains("norm") && n.ends_with(".weight") {
                    0.0
                } else {
                    0.6
                };
                let v: Vec<f32> = (0..len).map(|_| 1.0 - gain + gain * next()).collect();
                (n, Tensor::from_vec(v, s.as_slice(), &Device::Cpu).unwrap())
            })
            .collect();
        let frames: Vec<Frame> = (0..6)
            .map(|t| std::array::from_fn(|j| [(t + j) as f32 * 0.01, j as f32 * 0.02, 0.0]))
            .collect();
        let sample = Sample {
            id: "AB".into(),
            glosses: vec!["A".into(), "B".into()],
            confidence: vec![[1.0; JOINTS]; frames.len()],
            frames: frames.clone(),
        };
        let (mut file, _) = build_from(&cfg, &meta, &tensors, LIMITS).unwrap();
        let bytes = file.to_bytes().unwrap();
        let view = ModelView::parse(&bytes).unwrap();
        let (cal, _, _) = calibrate::Calibration::decode(&view, &[sample]).unwrap();
        apply_scales(&mut file, &calibrate::scales(&cal, Method::Percentile)).unwrap();
        let mut refined = file.clone();
        let linears = refined
            .tensors
            .iter()
            .filter(|t| takes_input_scale(&t.name, t.dtype))
            .count();
        assert_eq!(refine_all(&mut refined), linears);
        let names: Vec<&str> = refined.tensors.iter().map(|t| t.name.as_str()).collect();
        assert!(names.windows(2).all(|w| w[0].as_bytes() < w[1].as_bytes()));
        let fc1 = |f: &ModelFile, leaf: Leaf| {
            let name = format!("decoder.layers.0.ffn.fc1{}", leaf.suffix());
            f.tensors.iter().find(|t| t.name == name).cloned()
        };
        let w = fc1(&refined, Leaf::Weight).unwrap();
        assert_eq!(
            fc1(&refined, Leaf::RefineScale).unwrap().data,
            (w.input_scale / 254.0).to_le_bytes()
        );
        assert!(fc1(&file, Leaf::RefineScale).is_none());
        // `--refine PREFIX` gives the pass to those layers only, and never a second tensor.
        let mut some = file.clone();
        let ffn = ["decoder.layers.0.ffn."];
        assert_eq!(refine_layers(&mut some, &ffn), 2);
        assert_eq!(refine_layers(&mut some, &ffn), 0);
        let refined_names: Vec<&str> = some
            .tensors
            .iter()
            .filter_map(|t| t.name.strip_suffix(Leaf::RefineScale.suffix()))
            .collect();
        assert_eq!(
            refined_names,
            ["decoder.layers.0.ffn.fc1", "decoder.layers.0.ffn.fc2"]
        );
        assert_eq!(refine_layers(&mut some, &["no.such."]), 0);

        struct Ignore;
        impl Observer for Ignore {
            fn observe(&mut self, _: &str, _: &[f32]) {}
        }
        // Teacher-forced error of the int8 path against the f32 mode, summed over the frames.
        let error = |f: &ModelFile| {
            let bytes = f.to_bytes().unwrap();
            let view = ModelView::parse(&bytes).unwrap();
            let (plan, cplan) = (
                MemoryPlan::for_model(&view, 2).unwrap(),
                MemoryPlan::for_calibration(&view, 2).unwrap(),
            );
            let (mut b1, mut i1) = (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes]);
            let (mut b2, mut i2) = (vec![0f32; cplan.f32_words], vec![0i8; cplan.i8_bytes]);
            let mut q = Decoder::start(&view, &[1, 2], &mut b1, &mut i1).unwrap();
            let mut ignore = Ignore;
            let mut r =
                Decoder::start_with(&view, &[1, 2], &mut b2, &mut i2, Some(&mut ignore), None)
                    .unwrap();
            let (mut a, mut b) = ([[0f32; 3]; JOINTS], [[0f32; 3]; JOINTS]);
            let mut sum = 0.0f64;
            for prev in &frames {
                q.next_frame_forced(prev, &mut a).unwrap();
                r.next_frame_forced(prev, &mut b).unwrap();
                for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
                    sum += f64::from(x - y).abs();
                }
            }
            sum
        };
        // The pass removes the Linear inputs' rounding; the int8 KV caches' and probabilities'
        // remain, which is why the refined error is about half, not near zero (0.55 here).
        let (plain, fine) = (error(&file), error(&refined));
        assert!(fine < 0.7 * plain, "refined {fine} vs plain {plain}");

        // A residual scale that is not positive is refused before decoding (the format itself
        // refuses a NaN or an infinity).
        for bad in [0.0f32, -1.0] {
            let mut broken = refined.clone();
            let t = broken
                .tensors
                .iter_mut()
                .find(|t| t.name == "decoder.layers.0.ffn.fc1.refine_scale")
                .unwrap();
            t.data = bad.to_le_bytes().to_vec();
            let bytes = broken.to_bytes().unwrap();
            let view = ModelView::parse(&bytes).unwrap();
            assert_eq!(
                MemoryPlan::for_model(&view, 2).unwrap_err(),
                stgt_core::Error::InvalidScale,
                "{bad}"
            );
        }
    }
}
