//! Checkpoint directory: `config.json` (model + train config), `meta.json` (vocabulary, fps),
//! `model.safetensors` (parameters and `buffers.*`, names in docs/TENSORS.md). Every file is written
//! to a temporary name and renamed, so a crash never leaves a half-written checkpoint.

use std::collections::HashMap;
use std::path::Path;

use anyhow::Context;
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::{Buffers, Config, Stgt};

/// Everything besides tensors and config that decoding needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Gloss vocabulary; index 0 is padding.
    pub vocab: Vec<String>,
    /// Frames per second of the training data (and so of decoded output).
    pub fps: f32,
}

impl Meta {
    /// Reads `dir/meta.json`.
    pub fn load(dir: &Path) -> anyhow::Result<Meta> {
        let path = dir.join("meta.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: expected {{\"vocab\": [...], \"fps\": ...}}",
                path.display()
            )
        })
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

/// Saves named tensors as safetensors, atomically.
pub fn save_tensors(path: &Path, tensors: &[(String, Tensor)]) -> anyhow::Result<()> {
    let map: HashMap<String, Tensor> = tensors.iter().cloned().collect();
    let tmp = path.with_extension("tmp");
    candle_core::safetensors::save(&map, &tmp)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

/// Loads a safetensors file.
pub fn load_tensors(path: &Path, device: &Device) -> anyhow::Result<HashMap<String, Tensor>> {
    candle_core::safetensors::load(path, device)
        .with_context(|| format!("reading {}: expected a safetensors file", path.display()))
}

/// Parameters and buffers of `model` by name.
pub fn named_tensors(model: &Stgt) -> Vec<(String, Tensor)> {
    let mut out: Vec<(String, Tensor)> = model
        .store()
        .vars()
        .into_iter()
        .map(|(n, v)| (n, v.as_tensor().clone()))
        .collect();
    out.extend(
        model
            .buffers
            .named()
            .into_iter()
            .map(|(n, t)| (n.to_string(), t.clone())),
    );
    out
}

/// Copies saved parameters into `model`; every parameter must be present with its shape.
pub fn assign(
    model: &Stgt,
    tensors: &HashMap<String, Tensor>,
    origin: &Path,
) -> anyhow::Result<()> {
    for (name, var) in model.store().vars() {
        let t = tensors
            .get(&name)
            .with_context(|| format!("{}: missing tensor {name}", origin.display()))?;
        anyhow::ensure!(
            t.shape() == var.shape(),
            "{}: tensor {name} has shape {:?}, expected {:?}",
            origin.display(),
            t.shape().dims(),
            var.shape().dims()
        );
        var.set(t)?;
    }
    Ok(())
}

fn buffers_from(tensors: &HashMap<String, Tensor>, origin: &Path) -> anyhow::Result<Buffers> {
    let get = |n: &str| {
        tensors
            .get(n)
            .cloned()
            .with_context(|| format!("{}: missing buffer {n}", origin.display()))
    };
    Ok(Buffers {
        lsym: get("buffers.lsym")?,
        laplacian_pe: get("buffers.laplacian_pe")?,
        rest_frame: get("buffers.rest_frame")?,
        joint_observed: get("buffers.joint_observed")?,
    })
}

/// Writes `config.json`, `meta.json` and `weights` (a file name inside `dir`).
pub fn save(
    dir: &Path,
    config: &Config,
    meta: &Meta,
    model: &Stgt,
    weights: &str,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(
        &dir.join("config.json"),
        serde_json::to_string_pretty(config)?.as_bytes(),
    )?;
    write_atomic(
        &dir.join("meta.json"),
        serde_json::to_string_pretty(meta)?.as_bytes(),
    )?;
    save_tensors(&dir.join(weights), &named_tensors(model))
}

/// Loads the model saved in `dir` under `weights`.
pub fn load(dir: &Path, weights: &str, device: &Device) -> anyhow::Result<(Stgt, Config, Meta)> {
    let config = Config::load(&dir.join("config.json"))?;
    let meta = Meta::load(dir)?;
    let path = dir.join(weights);
    let tensors = load_tensors(&path, device)?;
    let buffers = buffers_from(&tensors, &path)?;
    let model = Stgt::new(&config.model, meta.vocab.clone(), buffers, 0, device)
        .with_context(|| format!("{}: building the model of its config", dir.display()))?;
    assign(&model, &tensors, &path)?;
    Ok((model, config, meta))
}
