//! `host-tools convert-weights`: a float checkpoint (docs/TENSORS.md) → the device model file
//! (weights-format/SPEC.md) under the numeric contract of DESIGN §5.
//!
//! Steps: read `config.json`, `meta.json`, `model.safetensors`; reject a tensor set that is not exactly
//! the config's (naming the tensor and both shapes); quantise every linear weight per output channel;
//! calibrate the static activation scales by decoding real training data with the device decoder in
//! its float calibration mode (see [`calibrate`] for method and data); write the file atomically.

pub mod calibrate;
pub mod quantize;
pub mod validate;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use candle_core::{Device, Tensor};
use stgt_weights::model::{
    DecoderVariant, GraphKind as FileGraph, ModelConfig as FileConfig, ModelFile, NormPlacement,
    TensorData,
};

use crate::model::checkpoint::{self, Meta};
use crate::model::{Config, Variant};
use calibrate::Method;
use quantize::WeightError;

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
    #[arg(long, value_enum, default_value_t = Method::Mse)]
    pub method: Method,
    /// Train-split sequences decoded for calibration (the first N in manifest order).
    #[arg(long, default_value_t = 64)]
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
    /// Decoding ends at the first frame whose counter reaches this (as `infer --stop-at`).
    #[arg(long, default_value_t = 0.97)]
    pub counter_stop: f32,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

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
        let config = Config::load(&dir.join("config.json"))?;
        let meta_path = dir.join("meta.json");
        let meta: Meta = serde_json::from_str(
            &std::fs::read_to_string(&meta_path)
                .with_context(|| format!("reading {}", meta_path.display()))?,
        )
        .with_context(|| {
            format!(
                "{}: expected {{\"vocab\": [...], \"fps\": ...}}",
                meta_path.display()
            )
        })?;
        let path = dir.join("model.safetensors");
        let tensors = checkpoint::load_tensors(&path, &Device::Cpu)?;
        let expected = validate::expected(&config.model, &meta.vocab)
            .with_context(|| format!("{}: building the model of its config", dir.display()))?;
        validate::check(&expected, &tensors, &path.display().to_string())?;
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

fn file_config(c: &Config, meta: &Meta, limits: Limits) -> Result<FileConfig> {
    let m = &c.model;
    let name = serde_json::to_value(m.variant)?;
    let variant = name
        .as_str()
        .and_then(DecoderVariant::from_name)
        .with_context(|| format!("variant {name} has no model-file encoding"))?;
    let gname = serde_json::to_value(m.graph)?;
    let graph = gname
        .as_str()
        .and_then(FileGraph::from_name)
        .with_context(|| format!("graph {gname} has no model-file encoding"))?;
    let pe_k = if m.variant == Variant::Pt {
        0
    } else {
        m.laplacian_pe
    };
    let small = |v: usize, what: &str| -> Result<u8> {
        u8::try_from(v).with_context(|| format!("{what} {v} does not fit the model header"))
    };
    let wide = |v: usize, what: &str| -> Result<u16> {
        u16::try_from(v).with_context(|| format!("{what} {v} does not fit the model header"))
    };
    Ok(FileConfig {
        variant,
        graph,
        // The candle model is post-LN (docs/TENSORS.md).
        norm: NormPlacement::Post,
        d_model: wide(m.d_model, "d_model")?,
        heads: small(m.heads, "heads")?,
        encoder_layers: small(m.encoder_layers, "encoder_layers")?,
        decoder_layers: small(m.decoder_layers, "decoder_layers")?,
        ffn_dim: wide(m.ffn, "ffn")?,
        vocab_size: wide(meta.vocab.len(), "vocabulary size")?,
        joints: small(stgt_core::graph::JOINTS, "joints")?,
        pe_k: small(pe_k, "laplacian_pe")?,
        max_glosses: limits.max_glosses,
        max_frames: limits.max_frames,
        window: limits.window,
        fps: small(meta.fps.round() as usize, "fps")?,
        layer_norm_eps: 1e-5,
        counter_stop: limits.counter_stop,
    })
}

/// The model file of a validated checkpoint with every activation input scale still 0, and the
/// weight quantisation error of every int8 tensor (name order).
pub fn build(ckpt: &Checkpoint, limits: Limits) -> Result<(ModelFile, Vec<WeightError>)> {
    let config = file_config(&ckpt.config, &ckpt.meta, limits)?;
    let edges = match ckpt.config.model.graph {
        crate::model::GraphKind::C => stgt_core::graph::EdgeSet::Connectivity,
        crate::model::GraphKind::CM => stgt_core::graph::EdgeSet::ConnectivityMotion,
    }
    .edges()
    .to_vec();
    let laplacian_pe: Vec<f32> = if config.pe_k == 0 {
        Vec::new()
    } else {
        ckpt.tensors["buffers.laplacian_pe"]
            .flatten_all()?
            .to_vec1()?
    };
    let mut names: Vec<&String> = ckpt.tensors.keys().collect();
    names.sort();
    let mut tensors = Vec::with_capacity(names.len());
    let mut errors = Vec::new();
    for name in names {
        let t = &ckpt.tensors[name];
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        if let [rows, cols] = *t.dims()
            && quantize::is_linear_weight(name, t.dims())
        {
            let (td, e) = quantize::linear(name, [rows, cols], &values)?;
            tensors.push(td);
            errors.push(e);
        } else {
            tensors.push(quantize::float(name, t.dims(), &values)?);
        }
        // Attention products multiply two activations: their static scales are one-element F32
        // tensors beside the block's weights (stgt-core `model`), 0 until calibrated.
        if let Some(prefix) = name.strip_suffix(".q.weight") {
            for s in ATTENTION_SCALES {
                tensors.push(TensorData::f32(&format!("{prefix}{s}"), &[1], &[0.0]));
            }
        }
    }
    Ok((
        ModelFile {
            config,
            vocab: ckpt.meta.vocab.clone(),
            edges,
            laplacian_pe,
            tensors,
        },
        errors,
    ))
}

/// Suffixes of the attention scale tensors (stgt-core `model`): query, key, value, probabilities.
pub const ATTENTION_SCALES: [&str; 4] = [".q_scale", ".k_scale", ".v_scale", ".p_scale"];

/// Sets every static activation scale from calibration: the `input_scale` of each int8 weight and
/// the value of each attention scale tensor. Every one must have been observed except the
/// embedding's (a lookup, not a product); an observed name with no such tensor is an error too, so
/// host and decoder can never silently disagree on names.
pub fn apply_scales(file: &mut ModelFile, scales: &[calibrate::InputScale]) -> Result<()> {
    let by_name: HashMap<&str, f32> = scales.iter().map(|s| (s.name.as_str(), s.scale)).collect();
    let mut used = 0;
    for t in &mut file.tensors {
        let is_weight = t.dtype == stgt_weights::model::DType::I8 && t.name != "encoder.embed.weight";
        let is_scale = ATTENTION_SCALES.iter().any(|s| t.name.ends_with(s));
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
        let stray: Vec<&str> = by_name.keys().copied().filter(|n| !known.contains(n)).collect();
        anyhow::bail!("calibration observed inputs of unknown tensors: {}", stray.join(", "));
    }
    Ok(())
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let _ = &args;
    anyhow::bail!("convert-weights: not wired yet")
}
