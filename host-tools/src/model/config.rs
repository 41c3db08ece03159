//! The one JSON configuration of a model and its training run (docs/DESIGN.md §4).
//!
//! `configs/models/default.json` is the bundled device model (the frame-token decoder: the one
//! that trains to a useful model within 45 minutes on a 2-core CPU, docs/RESULTS.md),
//! `configs/models/stgt.json` the small joint-token STGT, `configs/models/paper.json` the paper's
//! hyper-parameters (§IV-A-3) and `tiny.json` the CI smoke run; `configs/experiments/` holds the
//! experiments' configs (`pt.json`, the 3,000-step recipe of the ablations, and the bases of the
//! drivers in `train/stgt_train/experiments/`). Unknown fields are rejected so that a typo never silently falls back to a default.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

/// The decoder variant (Table 2) and the spatial edge set (Table 1) are the model file's own types:
/// the JSON spells them as [`DecoderVariant::name`] and [`GraphKind::name`] (`"st-gsa+gcn"`, `"c+m"`).
pub use stgt_weights::{DecoderVariant, GraphKind};

/// How the learnable attention biases start (docs/DESIGN.md §4 on the sign of `L_sym`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BiasInit {
    /// `L_sym` as eq. 6 and eq. 8 say: favours the token itself, disfavours its neighbours.
    #[serde(rename = "lsym")]
    Lsym,
    /// The normalised adjacency `I − L_sym = D^-1/2 A D^-1/2`: favours neighbours.
    #[serde(rename = "adjacency")]
    Adjacency,
    /// All zeros: plain attention at the start.
    #[serde(rename = "zero")]
    Zero,
}

/// Architecture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Decoder configuration.
    pub variant: DecoderVariant,
    /// Spatial graph.
    pub graph: GraphKind,
    /// Width of every token.
    pub d_model: usize,
    /// Attention heads (divides `d_model`).
    pub heads: usize,
    /// Gloss encoder blocks.
    pub encoder_layers: usize,
    /// Decoder blocks.
    pub decoder_layers: usize,
    /// Hidden width of every FFN.
    pub ffn: usize,
    /// Laplacian eigenvectors in the spatial positional encoding.
    pub laplacian_pe: usize,
    /// Length of the learnable relative-offset temporal bias; older offsets share its last entry.
    pub max_offset: usize,
    /// Initialisation of the S-GSA and T-GSA biases.
    pub bias_init: BiasInit,
}

/// Optimisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Samples per step.
    pub batch: usize,
    /// Peak learning rate, reached at the end of warm-up.
    pub lr_max: f64,
    /// Final learning rate of the cosine decay.
    pub lr_min: f64,
    /// Linear warm-up steps.
    pub warmup: usize,
    /// Decoupled weight decay (AdamW); 0 gives Adam.
    pub weight_decay: f64,
    /// Standard deviation of the Gaussian noise on teacher-forced decoder inputs, in shoulder widths.
    pub input_noise: f32,
    /// Scheduled sampling against exposure bias: the share of decoder input frames replaced by the
    /// model's own (detached) prediction of that frame from a teacher-forced pass, ramped up linearly
    /// from 0 over the run. 0 (the default) is plain teacher forcing.
    #[serde(default)]
    pub self_feed: f32,
    /// Teacher-forced passes behind each self-fed input: pass k feeds on pass k−1's predictions, so
    /// with k passes an input can carry up to k steps of the model's own drift (1 if absent).
    #[serde(default = "one")]
    pub self_feed_passes: usize,
    /// Weight of the guided-attention loss (Tachibana et al., ICASSP 2018, "DC-TTS"): the
    /// encoder–decoder attention of frame t on gloss n is penalised by
    /// `1 − exp(−(n/N − t/T)² / 2g²)`, so alignments far from the diagonal of a spelled word cost
    /// loss from the first step instead of being found late. 0 (the default) disables it.
    #[serde(default)]
    pub guided_attention: f32,
    /// Width g of that diagonal as a share of the sequence (DC-TTS's 0.2 if absent).
    #[serde(default = "guided_width")]
    pub guided_width: f32,
    /// Weight of the hand bone-length and bone-direction loss (issue 9 item 6). Trained only by the
    /// PyTorch trainer (`train/stgt_train/auxiliary.py`); `host-tools train` refuses a nonzero
    /// weight. 0 (the default) leaves it out.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub hand_bones: f32,
    /// Weight of the per-frame letter classification of a training-only head on the decoder's
    /// hidden state (PyTorch trainer only, as `hand_bones`; the head is never in the checkpoint).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub letter_head: f32,
    /// Weight of the CTC loss of a frozen letter recogniser reading the teacher-forced joints
    /// (PyTorch trainer only, as `hand_bones`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub back_translation: f32,
    /// Weight of the counter MSE next to the joint MSE.
    pub counter_weight: f32,
    /// Dev evaluation and checkpoint every this many steps.
    pub eval_every: usize,
    /// Seed of initialisation, batching and noise.
    pub seed: u64,
    /// Longer training sequences are cut to this many frames.
    pub max_frames: usize,
}

fn one() -> usize {
    1
}

// serde's `skip_serializing_if` passes a reference.
#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_zero(w: &f32) -> bool {
    *w == 0.0
}

impl TrainConfig {
    /// The training-only terms of the PyTorch trainer (`train/stgt_train/auxiliary.py`), by their
    /// JSON names, with their weights.
    pub fn pytorch_only_terms(&self) -> [(&'static str, f32); 3] {
        [
            ("hand_bones", self.hand_bones),
            ("letter_head", self.letter_head),
            ("back_translation", self.back_translation),
        ]
    }
}

fn guided_width() -> f32 {
    0.2
}

/// A model and its training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Architecture.
    pub model: ModelConfig,
    /// Optimisation.
    pub train: TrainConfig,
}

/// Largest token width a config may declare (the paper's is 512).
pub const MAX_D_MODEL: usize = 2048;
/// Most attention heads.
pub const MAX_HEADS: usize = 64;
/// Largest FFN hidden width (the paper's is 4 × 512).
pub const MAX_FFN: usize = 8192;
/// Most encoder or decoder blocks (the paper has 4 + 4).
pub const MAX_LAYERS: usize = 32;
/// Longest relative-offset temporal bias (the device counts frames in a `u16`).
pub const MAX_OFFSET: usize = 4096;

impl ModelConfig {
    /// Rejects configurations no model can be built from, and any width, depth or length beyond
    /// its stated limit, before a single tensor is allocated.
    pub fn validate(&self) -> anyhow::Result<()> {
        for (name, v, lo, hi) in [
            ("d_model", self.d_model, 1, MAX_D_MODEL),
            ("heads", self.heads, 1, MAX_HEADS),
            ("ffn", self.ffn, 1, MAX_FFN),
            ("encoder_layers", self.encoder_layers, 0, MAX_LAYERS),
            ("decoder_layers", self.decoder_layers, 1, MAX_LAYERS),
            ("max_offset", self.max_offset, 2, MAX_OFFSET),
            (
                "laplacian_pe",
                self.laplacian_pe,
                1,
                stgt_core::graph::JOINTS - 1,
            ),
        ] {
            anyhow::ensure!((lo..=hi).contains(&v), "{name} {v} is outside {lo}..={hi}");
        }
        anyhow::ensure!(
            self.d_model.is_multiple_of(self.heads),
            "d_model {} is not divisible by heads {}",
            self.d_model,
            self.heads
        );
        Ok(())
    }

    /// A lower bound on the parameters of this config: every block holds at least an attention's
    /// four `d × d` projections and the FFN's two `d × ffn` matrices, the embedding `vocab × d`. A
    /// checkpoint file with fewer values than this cannot match, so it is refused before building.
    pub fn least_parameters(&self, vocab: usize) -> u64 {
        let (d, f) = (self.d_model as u64, self.ffn as u64);
        let layers = (self.encoder_layers + self.decoder_layers) as u64;
        layers * (4 * d * d + 2 * d * f) + vocab as u64 * d
    }
}

impl Config {
    /// Reads and validates a config file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = crate::input::text(path, crate::input::MAX_CONFIG_BYTES, "config")?;
        let config: Config = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: expected a model+train config JSON (see configs/models/default.json)",
                path.display()
            )
        })?;
        config
            .model
            .validate()
            .with_context(|| format!("{}: invalid model config", path.display()))?;
        anyhow::ensure!(
            config.train.batch > 0,
            "{}: batch must be positive",
            path.display()
        );
        anyhow::ensure!(
            (0.0..=1.0).contains(&config.train.self_feed),
            "{}: self_feed must be in 0..=1",
            path.display()
        );
        anyhow::ensure!(
            config.train.guided_attention >= 0.0 && config.train.guided_attention.is_finite(),
            "{}: guided_attention must be a finite weight ≥ 0",
            path.display()
        );
        anyhow::ensure!(
            config.train.guided_width > 0.0 && config.train.guided_width.is_finite(),
            "{}: guided_width must be positive",
            path.display()
        );
        for (name, w) in config.train.pytorch_only_terms() {
            anyhow::ensure!(
                w >= 0.0 && w.is_finite(),
                "{}: {name} must be a finite weight ≥ 0",
                path.display()
            );
        }
        anyhow::ensure!(
            config.train.max_frames > 0,
            "{}: max_frames must be positive",
            path.display()
        );
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configs_spell_variants_and_graphs_as_the_model_file_names_them() {
        for v in DecoderVariant::ALL {
            assert_eq!(serde_json::to_value(v).unwrap(), v.name());
            let back: DecoderVariant = serde_json::from_value(v.name().into()).unwrap();
            assert_eq!(back, v);
        }
        for g in GraphKind::ALL {
            assert_eq!(serde_json::to_value(g).unwrap(), g.name());
        }
    }

    fn with_train_field(field: &str, value: &str) -> anyhow::Result<Config> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/models");
        let text = std::fs::read_to_string(dir.join("default.json")).unwrap();
        let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
        json["train"][field] = serde_json::from_str(value).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("c.json");
        std::fs::write(&path, json.to_string()).unwrap();
        Config::load(&path)
    }

    #[test]
    fn the_pytorch_only_weights_default_to_zero_and_are_checked() {
        let plain = with_train_field("seed", "1").unwrap();
        assert_eq!(plain.train.pytorch_only_terms().map(|(_, w)| w), [0.0; 3]);
        // At 0 they are not written, so a plain run's config.json is unchanged.
        let written = serde_json::to_string(&plain).unwrap();
        assert!(!written.contains("hand_bones") && !written.contains("back_translation"));
        for name in ["hand_bones", "letter_head", "back_translation"] {
            let c = with_train_field(name, "0.25").unwrap();
            assert!(c.train.pytorch_only_terms().contains(&(name, 0.25)));
            assert!(serde_json::to_string(&c).unwrap().contains(name));
            let err = with_train_field(name, "-1").unwrap_err();
            assert!(format!("{err:#}").contains(name), "{err:#}");
        }
    }

    #[test]
    fn every_bundled_config_still_parses() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let mut n = 0;
        for sub in ["models", "experiments"] {
            for e in std::fs::read_dir(dir.join(sub)).unwrap() {
                let path = e.unwrap().path();
                if path.extension().is_some_and(|x| x == "json") {
                    Config::load(&path).unwrap();
                    n += 1;
                }
            }
        }
        assert!(n >= 5, "{n} configs in {}", dir.display());
    }
}
