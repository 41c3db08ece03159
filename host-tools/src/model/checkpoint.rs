//! Checkpoint directory: `config.json` (model + train config), `meta.json` (vocabulary, fps),
//! `model.safetensors` (parameters and `buffers.*`, names in docs/TENSORS.md). Every file is written
//! to a temporary name and renamed, so a crash never leaves a half-written checkpoint.
//!
//! [`load`] is the one reader every command uses (infer, eval, check, convert-weights, forward,
//! bench, train `--resume`). Before it builds a model it checks the config's ranges
//! ([`super::ModelConfig::validate`]), meta.json (a vocabulary that starts with the padding token,
//! an fps in [`FPS_RANGE`]) and that the weights file is large enough to hold the config's
//! parameters; after reading the tensors it checks that they are exactly the set the config
//! requires (names and shapes, so no trained layer is silently ignored), all `f32` and all finite.
//! An error names the file and the tensor.

use std::collections::{BTreeMap, HashMap};
use std::ops::RangeInclusive;
use std::path::Path;

use anyhow::Context;
use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};
use stgt_core::model::TensorName;

use super::{Buffers, Config, ModelConfig, PAD, Stgt};

/// Frame rates a checkpoint may declare.
pub const FPS_RANGE: RangeInclusive<f32> = 1.0..=240.0;
/// Most glosses in a vocabulary (the device file indexes them with a `u16`).
pub const MAX_VOCAB: usize = u16::MAX as usize;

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
        let text = crate::input::text(&path, crate::input::MAX_META_BYTES, "meta")?;
        let meta: Meta = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: expected {{\"vocab\": [...], \"fps\": ...}}",
                path.display()
            )
        })?;
        meta.validate()
            .with_context(|| format!("{}: invalid meta", path.display()))?;
        Ok(meta)
    }

    /// Rejects an fps outside [`FPS_RANGE`] (NaN included) and a vocabulary that does not start
    /// with the padding token, exceeds [`MAX_VOCAB`], or holds an empty, over-long
    /// ([`stgt_weights::model::MAX_GLOSS_LEN`] bytes) or repeated gloss: the device file's own
    /// rules, so every checkpoint that loads also converts.
    pub fn validate(&self) -> anyhow::Result<()> {
        let mut seen = std::collections::HashSet::new();
        for (i, g) in self.vocab.iter().enumerate() {
            anyhow::ensure!(
                (1..=stgt_weights::model::MAX_GLOSS_LEN).contains(&g.len()),
                "gloss #{i} {}: a gloss is 1 to {} bytes",
                crate::spell::excerpt(g),
                stgt_weights::model::MAX_GLOSS_LEN
            );
            anyhow::ensure!(seen.insert(g), "gloss #{i} {g:?} appears twice");
        }
        anyhow::ensure!(
            FPS_RANGE.contains(&self.fps),
            "fps {} is outside {}..={}",
            self.fps,
            FPS_RANGE.start(),
            FPS_RANGE.end()
        );
        anyhow::ensure!(
            self.vocab.first().map(String::as_str) == Some(PAD),
            "the vocabulary must start with {PAD}"
        );
        anyhow::ensure!(
            self.vocab.len() <= MAX_VOCAB,
            "{} glosses exceed the limit of {MAX_VOCAB}",
            self.vocab.len()
        );
        Ok(())
    }
}

/// Saves named tensors as safetensors, atomically.
pub fn save_tensors(path: &Path, tensors: &[(String, Tensor)]) -> anyhow::Result<()> {
    let bytes = safetensors::serialize(tensors.iter().map(|(n, t)| (n.as_str(), t)), None)
        .with_context(|| format!("serialising {}", path.display()))?;
    crate::output::write_atomic(path, &bytes)
}

/// Loads a safetensors file.
pub fn load_tensors(path: &Path, device: &Device) -> anyhow::Result<HashMap<String, Tensor>> {
    crate::input::regular(path, "tensors")?;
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
    let get = |n: TensorName| {
        tensors
            .get(&n.to_string())
            .cloned()
            .with_context(|| format!("{}: missing buffer {n}", origin.display()))
    };
    Ok(Buffers {
        lsym: get(TensorName::LSYM)?,
        laplacian_pe: get(TensorName::LAPLACIAN_PE)?,
        rest_frame: get(TensorName::REST_FRAME)?,
        joint_observed: get(TensorName::JOINT_OBSERVED)?,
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
    // What the loader will check, checked before anything is written: a checkpoint that is saved
    // also loads.
    let origin = dir.join(weights).display().to_string();
    meta.validate()
        .with_context(|| format!("{origin}: invalid meta"))?;
    let named = named_tensors(model);
    let tensors: HashMap<String, Tensor> = named.iter().cloned().collect();
    check(&expected(&config.model, &meta.vocab), &tensors, &origin)
        .context("refusing to save the checkpoint")?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    crate::output::write_atomic(
        &dir.join("config.json"),
        serde_json::to_string_pretty(config)?.as_bytes(),
    )?;
    crate::output::write_atomic(
        &dir.join("meta.json"),
        serde_json::to_string_pretty(meta)?.as_bytes(),
    )?;
    save_tensors(&dir.join(weights), &named)
}

/// Name → shape of every tensor a checkpoint of `config` with `vocab` must hold: the network's
/// table (stgt-core `model::schema`), which the float model registers exactly (a test in
/// [`super::schema`]) and the PyTorch trainer too, so this check and the trainers cannot disagree.
pub fn expected(config: &ModelConfig, vocab: &[String]) -> BTreeMap<String, Vec<usize>> {
    let net = super::schema::network(config, vocab.len());
    super::schema::tensors(&net)
        .iter()
        .filter(|t| t.checkpoint())
        .map(|t| (t.name.to_string(), t.shape.dims().to_vec()))
        .collect()
}

/// Rejects a tensor set that is not exactly `expected`: the first missing, mis-shaped or extra
/// tensor (in name order, missing and mis-shaped first) is named with both shapes; then any tensor
/// that is not `f32` or holds a NaN or an infinity.
pub fn check(
    expected: &BTreeMap<String, Vec<usize>>,
    actual: &HashMap<String, Tensor>,
    origin: &str,
) -> anyhow::Result<()> {
    for (name, shape) in expected {
        match actual.get(name) {
            None => anyhow::bail!(
                "{origin}: missing tensor {name} (expected shape {shape:?}, found none)"
            ),
            Some(t) if t.dims() != shape.as_slice() => anyhow::bail!(
                "{origin}: tensor {name} has shape {:?}, expected {shape:?}",
                t.dims()
            ),
            Some(_) => {}
        }
    }
    let mut extra: Vec<&String> = actual
        .keys()
        .filter(|n| !expected.contains_key(*n))
        .collect();
    extra.sort();
    if let Some(name) = extra.first() {
        anyhow::bail!(
            "{origin}: unexpected tensor {name} with shape {:?} (expected shape: none, the config has no such tensor)",
            actual[*name].dims()
        );
    }
    for name in expected.keys() {
        let t = &actual[name];
        anyhow::ensure!(
            t.dtype() == DType::F32,
            "{origin}: tensor {name} is {:?}, expected f32",
            t.dtype()
        );
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            anyhow::bail!(
                "{origin}: tensor {name} holds {} at flat index {i}; every value must be finite",
                values[i]
            );
        }
    }
    Ok(())
}

/// The warning eval and check print when a corpus is not at the fps the checkpoint was trained at
/// (decoded frames then run at another speed than the ground truth they are scored against).
pub fn fps_mismatch(meta: &Meta, dir: &Path, corpus_fps: f32) -> Option<String> {
    (meta.fps != corpus_fps).then(|| {
        format!(
            "warning: the corpus is at {corpus_fps} fps but checkpoint {} was trained at {} fps",
            dir.display(),
            meta.fps
        )
    })
}

/// The files [`load`] reads from `dir`: config, meta and `weights`.
pub fn files(dir: &Path, weights: &str) -> [std::path::PathBuf; 3] {
    [
        dir.join("config.json"),
        dir.join("meta.json"),
        dir.join(weights),
    ]
}

/// Reads and checks the checkpoint saved in `dir` under `weights` (see the module doc): the model,
/// its config and meta, and the tensors as read.
pub fn load_checked(
    dir: &Path,
    weights: &str,
    device: &Device,
) -> anyhow::Result<(Stgt, Config, Meta, HashMap<String, Tensor>)> {
    let config = Config::load(&dir.join("config.json"))?;
    let meta = Meta::load(dir)?;
    let path = dir.join(weights);
    let origin = path.display().to_string();
    let bytes = crate::input::regular(&path, "weights")?.len();
    let least = config.model.least_parameters(meta.vocab.len());
    anyhow::ensure!(
        least.saturating_mul(4) <= bytes,
        "{origin}: {bytes} bytes cannot hold the at least {least} f32 parameters of {}",
        dir.join("config.json").display()
    );
    let tensors = load_tensors(&path, device)?;
    // The graph buffers feed the model's construction: check them before it is built.
    let graph = Buffers::from_graph(&config.model, device)?;
    let graph_shapes: BTreeMap<String, Vec<usize>> = graph
        .named()
        .into_iter()
        .map(|(n, t)| (n.to_string(), t.dims().to_vec()))
        .collect();
    let buffers: HashMap<String, Tensor> = tensors
        .iter()
        .filter(|(n, _)| graph_shapes.contains_key(*n))
        .map(|(n, t)| (n.clone(), t.clone()))
        .collect();
    check(&graph_shapes, &buffers, &origin)?;
    let model = Stgt::new(
        &config.model,
        meta.vocab.clone(),
        buffers_from(&tensors, &path)?,
        0,
        device,
    )
    .with_context(|| format!("{}: building the model of its config", dir.display()))?;
    check(&expected(&config.model, &meta.vocab), &tensors, &origin)?;
    assign(&model, &tensors, &path)?;
    Ok((model, config, meta, tensors))
}

/// Loads the model saved in `dir` under `weights`, checked as [`load_checked`] does.
pub fn load(dir: &Path, weights: &str, device: &Device) -> anyhow::Result<(Stgt, Config, Meta)> {
    let (model, config, meta, _) = load_checked(dir, weights, device)?;
    Ok((model, config, meta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BiasInit, DecoderVariant, GraphKind};

    fn tiny() -> ModelConfig {
        ModelConfig {
            variant: DecoderVariant::StGsaGcn,
            graph: GraphKind::CM,
            d_model: 8,
            heads: 2,
            encoder_layers: 1,
            decoder_layers: 1,
            ffn: 16,
            laplacian_pe: 4,
            max_offset: 8,
            bias_init: BiasInit::Lsym,
        }
    }

    fn vocab() -> Vec<String> {
        ["<pad>", "A", "B"].map(String::from).to_vec()
    }

    fn full_set(exp: &BTreeMap<String, Vec<usize>>) -> HashMap<String, Tensor> {
        exp.iter()
            .map(|(n, s)| {
                (
                    n.clone(),
                    Tensor::zeros(s.as_slice(), DType::F32, &Device::Cpu).unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn the_expected_set_has_the_documented_shapes() {
        let exp = expected(&tiny(), &vocab());
        assert_eq!(exp["encoder.embed.weight"], [3, 8]);
        assert_eq!(exp["decoder.layers.0.spatial.bias"], [2, 50, 50]);
        assert_eq!(exp["decoder.layers.0.temporal.bias"], [2, 8]);
        assert_eq!(exp["decoder.layers.0.ffn.fc1.weight"], [16, 8]);
        assert_eq!(exp["decoder.joint_out.weight"], [3, 8]);
        assert_eq!(exp["buffers.laplacian_pe"], [50, 4]);
        let exp_set = full_set(&exp);
        check(&exp, &exp_set, "ckpt").unwrap();
    }

    #[test]
    fn a_missing_tensor_is_named_with_its_shape() {
        let exp = expected(&tiny(), &vocab());
        let mut set = full_set(&exp);
        set.remove("decoder.layers.0.ffn.fc2.weight");
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: missing tensor decoder.layers.0.ffn.fc2.weight (expected shape [8, 16], found none)"
        );
    }

    #[test]
    fn a_misshaped_tensor_is_named_with_both_shapes() {
        let exp = expected(&tiny(), &vocab());
        let mut set = full_set(&exp);
        set.insert(
            "decoder.layers.0.cross_attn.q.weight".into(),
            Tensor::zeros((8, 7), DType::F32, &Device::Cpu).unwrap(),
        );
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: tensor decoder.layers.0.cross_attn.q.weight has shape [8, 7], expected [8, 8]"
        );
    }

    #[test]
    fn an_extra_tensor_is_named_with_its_shape() {
        let exp = expected(&tiny(), &vocab());
        let mut set = full_set(&exp);
        set.insert(
            "decoder.layers.1.norm_f.weight".into(),
            Tensor::zeros(8, DType::F32, &Device::Cpu).unwrap(),
        );
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: unexpected tensor decoder.layers.1.norm_f.weight with shape [8] (expected shape: none, the config has no such tensor)"
        );
    }

    /// A saved tiny checkpoint in its own directory (two decoder layers).
    fn saved(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("stgt-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let dev = Device::Cpu;
        let mut model_cfg = tiny();
        model_cfg.decoder_layers = 2;
        let config = Config {
            model: model_cfg.clone(),
            train: crate::train::tests::tiny_train(),
        };
        let meta = Meta {
            vocab: vocab(),
            fps: 25.0,
        };
        let b = Buffers::from_graph(&model_cfg, &dev).unwrap();
        let model = Stgt::new(&model_cfg, vocab(), b, 1, &dev).unwrap();
        save(&dir, &config, &meta, &model, "model.safetensors").unwrap();
        dir
    }

    fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        edit(&mut v);
        std::fs::write(path, v.to_string()).unwrap();
    }

    fn load_err(dir: &Path) -> String {
        let e = load(dir, "model.safetensors", &Device::Cpu).unwrap_err();
        let _ = std::fs::remove_dir_all(dir);
        format!("{e:#}")
    }

    #[test]
    fn a_saved_checkpoint_loads() {
        let dir = saved("ok");
        let (m, c, meta) = load(&dir, "model.safetensors", &Device::Cpu).unwrap();
        assert_eq!((c.model.decoder_layers, meta.fps), (2, 25.0));
        assert_eq!(m.vocab, vocab());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn config_ranges_are_checked_before_the_model_is_built() {
        for (field, value, want) in [
            ("d_model", 100_000u64, "d_model 100000 is outside 1..=2048"),
            ("ffn", 1_000_000_000, "ffn 1000000000 is outside 1..=8192"),
            (
                "encoder_layers",
                1_000_000,
                "encoder_layers 1000000 is outside 0..=32",
            ),
            ("decoder_layers", 0, "decoder_layers 0 is outside 1..=32"),
            ("heads", 1000, "heads 1000 is outside 1..=64"),
            ("max_offset", 1 << 40, "is outside 2..=4096"),
            ("laplacian_pe", 50, "laplacian_pe 50 is outside 1..=49"),
        ] {
            let dir = saved(field);
            edit_json(&dir.join("config.json"), |v| {
                v["model"][field] = value.into()
            });
            let e = load_err(&dir);
            assert!(e.contains(want) && e.contains("config.json"), "{e}");
        }
        // Within the limits, a config far larger than the file is refused before it is built.
        let dir = saved("large");
        edit_json(&dir.join("config.json"), |v| {
            v["model"]["d_model"] = 2048.into();
            v["model"]["ffn"] = 8192.into();
        });
        let e = load_err(&dir);
        assert!(e.contains("cannot hold the at least"), "{e}");
    }

    #[test]
    fn fewer_decoder_layers_than_trained_is_an_error_not_a_silent_drop() {
        let dir = saved("layers");
        edit_json(&dir.join("config.json"), |v| {
            v["model"]["decoder_layers"] = 1.into()
        });
        let e = load_err(&dir);
        assert!(
            e.contains("model.safetensors: unexpected tensor decoder.layers.1."),
            "{e}"
        );
    }

    fn edit_tensor(dir: &Path, name: &str, value: Tensor) {
        let path = dir.join("model.safetensors");
        let mut t = load_tensors(&path, &Device::Cpu).unwrap();
        t.insert(name.to_string(), value);
        let v: Vec<(String, Tensor)> = t.into_iter().collect();
        save_tensors(&path, &v).unwrap();
    }

    #[test]
    fn non_finite_tensors_are_named() {
        let dev = Device::Cpu;
        for (name, bad) in [
            ("buffers.rest_frame", f32::NAN),
            ("decoder.joint_out.weight", f32::INFINITY),
            ("decoder.counter_out.bias", f32::NEG_INFINITY),
        ] {
            let dir = saved(&name.replace('.', "-"));
            let path = dir.join("model.safetensors");
            let t = load_tensors(&path, &dev).unwrap()[name].clone();
            let mut v: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
            v[0] = bad;
            edit_tensor(&dir, name, Tensor::from_vec(v, t.shape(), &dev).unwrap());
            let e = load_err(&dir);
            assert!(
                e.contains(&format!("model.safetensors: tensor {name} holds {bad}")),
                "{e}"
            );
        }
    }

    #[test]
    fn a_misshaped_buffer_names_the_file_and_tensor() {
        let dir = saved("shape");
        let t = Tensor::zeros((50, 2), DType::F32, &Device::Cpu).unwrap();
        edit_tensor(&dir, "buffers.rest_frame", t);
        let e = load_err(&dir);
        assert!(
            e.contains(
                "model.safetensors: tensor buffers.rest_frame has shape [50, 2], expected [50, 3]"
            ),
            "{e}"
        );
    }

    #[test]
    fn a_corpus_at_another_fps_is_warned_about() {
        let meta = Meta {
            vocab: vocab(),
            fps: 25.0,
        };
        assert_eq!(fps_mismatch(&meta, Path::new("ck"), 25.0), None);
        assert_eq!(
            fps_mismatch(&meta, Path::new("ck"), 30.0).unwrap(),
            "warning: the corpus is at 30 fps but checkpoint ck was trained at 25 fps"
        );
    }

    #[test]
    fn a_checkpoint_the_loader_would_refuse_is_never_written() {
        // `train --init-only` once wrote a NaN rest frame that every loader then refused.
        let dir = std::env::temp_dir().join(format!("stgt-ckpt-unsaved-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let dev = Device::Cpu;
        let config = Config {
            model: tiny(),
            train: crate::train::tests::tiny_train(),
        };
        let mut b = Buffers::from_graph(&config.model, &dev).unwrap();
        b.rest_frame = b.rest_frame.affine(f64::NAN, 0.0).unwrap();
        let model = Stgt::new(&config.model, vocab(), b, 1, &dev).unwrap();
        let meta = Meta {
            vocab: vocab(),
            fps: 25.0,
        };
        let e = format!(
            "{:#}",
            save(&dir, &config, &meta, &model, "model.safetensors").unwrap_err()
        );
        assert!(e.contains("buffers.rest_frame holds NaN"), "{e}");
        assert!(!dir.exists());
    }

    #[test]
    fn empty_long_or_repeated_glosses_are_refused_as_the_device_file_refuses_them() {
        for (vocab, want) in [
            (vec!["<pad>", "A", "A"], "appears twice"),
            (vec!["<pad>", "", "B"], "1 to 64 bytes"),
            (vec!["<pad>", &"X".repeat(65)], "1 to 64 bytes"),
        ] {
            let dir = saved("vocab");
            edit_json(&dir.join("meta.json"), |v| {
                v["vocab"] = serde_json::json!(vocab)
            });
            let e = load_err(&dir);
            assert!(
                e.contains("meta.json") && e.contains(want),
                "{vocab:?}: {e}"
            );
        }
    }

    #[test]
    fn meta_fps_must_be_finite_and_sane() {
        for fps in [
            serde_json::json!(0.0),
            serde_json::json!(-25.0),
            serde_json::json!(1e39),
            serde_json::json!(1000.0),
        ] {
            let dir = saved("fps");
            edit_json(&dir.join("meta.json"), |v| v["fps"] = fps.clone());
            let e = load_err(&dir);
            assert!(
                e.contains("meta.json") && e.contains("outside 1..=240"),
                "{fps}: {e}"
            );
        }
    }

    /// `fuzz/corpus/checkpoint/pt_tiny.bin`: a frame-token checkpoint of width 8 in the fuzz
    /// target's framing (`u16 config length | u16 meta length | config | meta | safetensors`).
    /// `STGT_WRITE_SEEDS=1` rewrites it; otherwise it must load as it is.
    #[test]
    fn writes_the_checkpoint_fuzz_seed() {
        let seed =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/checkpoint/pt_tiny.bin");
        if std::env::var_os("STGT_WRITE_SEEDS").is_some() {
            let dir = std::env::temp_dir().join(format!("stgt-ckpt-seed-{}", std::process::id()));
            let dev = Device::Cpu;
            let mut cfg = tiny();
            cfg.variant = DecoderVariant::Pt;
            cfg.encoder_layers = 1;
            cfg.decoder_layers = 1;
            let config = Config {
                model: cfg.clone(),
                train: crate::train::tests::tiny_train(),
            };
            let meta = Meta {
                vocab: vocab(),
                fps: 25.0,
            };
            let b = Buffers::from_graph(&cfg, &dev).unwrap();
            let model = Stgt::new(&cfg, vocab(), b, 1, &dev).unwrap();
            save(&dir, &config, &meta, &model, "model.safetensors").unwrap();
            let c = serde_json::to_vec(&config).unwrap();
            let m = serde_json::to_vec(&meta).unwrap();
            let mut out = Vec::new();
            out.extend_from_slice(&(c.len() as u16).to_le_bytes());
            out.extend_from_slice(&(m.len() as u16).to_le_bytes());
            out.extend(c);
            out.extend(m);
            out.extend(std::fs::read(dir.join("model.safetensors")).unwrap());
            std::fs::create_dir_all(seed.parent().unwrap()).unwrap();
            std::fs::write(&seed, out).unwrap();
            let _ = std::fs::remove_dir_all(&dir);
        }
        let bytes = std::fs::read(&seed).unwrap();
        let (c, m) = (
            usize::from(u16::from_le_bytes([bytes[0], bytes[1]])),
            usize::from(u16::from_le_bytes([bytes[2], bytes[3]])),
        );
        let dir = std::env::temp_dir().join(format!("stgt-ckpt-seedload-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("config.json"), &bytes[4..4 + c]).unwrap();
        std::fs::write(dir.join("meta.json"), &bytes[4 + c..4 + c + m]).unwrap();
        std::fs::write(dir.join("model.safetensors"), &bytes[4 + c + m..]).unwrap();
        let loaded = load(&dir, "model.safetensors", &Device::Cpu);
        let _ = std::fs::remove_dir_all(&dir);
        loaded.unwrap();
    }
}
