//! The float STGT in candle (CPU): gloss encoder, decoder variants, incremental decoding, checkpoints.
//!
//! Contract:
//! - [`Stgt::forward`] is teacher-forced and causal: outputs at frame t depend on inputs ≤ t only.
//! - [`Stgt::step`] decodes one frame from the previous one with KV caches and equals `forward`
//!   up to float rounding (tested to 1e-5).
//! - Parameter names and shapes are stable and documented in docs/TENSORS.md; fixed buffers
//!   (`buffers.*`: graph operator, Laplacian PE, rest frame) live in the same safetensors file.
//! - Initialisation is a pure function of config, vocabulary size and seed.

pub mod adam;
pub mod attention;
pub mod checkpoint;
pub mod config;
pub mod decoder;
pub mod encoder;
pub mod ffn;
pub mod gate;
pub mod graph;
pub mod kv_cache;
pub mod layer_norm;
pub mod linear;
pub mod params;
pub mod pe;
pub mod pt;
pub mod rows;
pub mod schema;
pub mod spatial;
pub mod temporal;

use anyhow::Context;
use candle_core::{DType, Device, Tensor};
use stgt_core::graph::JOINTS;
use stgt_core::model::TensorName;

pub use config::{BiasInit, Config, DecoderVariant, GraphKind, ModelConfig, TrainConfig};
pub use params::Store;

use attention::MASKED;

/// Vocabulary entry 0: padding of gloss batches.
pub const PAD: &str = "<pad>";

/// Fixed tensors of a model that are not trained.
#[derive(Debug, Clone)]
pub struct Buffers {
    /// Spatial `L_sym` of eq. 3, `G × G`.
    pub lsym: Tensor,
    /// Laplacian eigenvector PE, `G × k`.
    pub laplacian_pe: Tensor,
    /// The frame decoding starts from, `G × 3`: mean first frame of the training set.
    pub rest_frame: Tensor,
    /// 1 for joints observed somewhere in training, 0 for joints never observed (`G`).
    pub joint_observed: Tensor,
}

impl Buffers {
    /// Graph buffers for `cfg`; a rest frame of zeros with every joint observed.
    pub fn from_graph(cfg: &ModelConfig, device: &Device) -> anyhow::Result<Self> {
        let l = graph::lsym(cfg.graph);
        let pe = graph::laplacian_pe(cfg.graph, cfg.laplacian_pe)?;
        let lsym = Tensor::from_vec(l.concat(), (JOINTS, JOINTS), device)?;
        let k = pe.len();
        let pe_values: Vec<f32> = (0..JOINTS)
            .flat_map(|j| pe.iter().map(move |v| v[j]))
            .collect();
        Ok(Buffers {
            lsym,
            laplacian_pe: Tensor::from_vec(pe_values, (JOINTS, k), device)?,
            rest_frame: Tensor::zeros((JOINTS, 3), DType::F32, device)?,
            joint_observed: Tensor::ones(JOINTS, DType::F32, device)?,
        })
    }

    /// Buffers by their names in checkpoint and model file (the decoder's, `stgt_core::model`).
    pub fn named(&self) -> Vec<(TensorName, &Tensor)> {
        vec![
            (TensorName::LSYM, &self.lsym),
            (TensorName::LAPLACIAN_PE, &self.laplacian_pe),
            (TensorName::REST_FRAME, &self.rest_frame),
            (TensorName::JOINT_OBSERVED, &self.joint_observed),
        ]
    }
}

#[derive(Debug, Clone)]
enum Decoder {
    Joint(decoder::JointDecoder),
    Frame(pt::FrameDecoder),
}

/// Encoded glosses.
#[derive(Debug, Clone)]
pub struct Encoded {
    /// `B × S × d`.
    pub memory: Tensor,
    /// `B × 1 × 1 × S`: 0 for glosses, a large negative value for padding.
    pub key_add: Tensor,
}

/// State of incremental decoding.
#[derive(Debug, Clone)]
pub struct DecodeState {
    t: usize,
    caches: Caches,
}

#[derive(Debug, Clone)]
enum Caches {
    Joint(Vec<decoder::LayerCache>),
    Frame(Vec<pt::LayerCache>),
}

impl DecodeState {
    /// Frames decoded so far.
    pub fn frames(&self) -> usize {
        self.t
    }
}

/// The whole model.
#[derive(Debug, Clone)]
pub struct Stgt {
    /// Architecture.
    pub config: ModelConfig,
    /// Gloss vocabulary; index 0 is [`PAD`].
    pub vocab: Vec<String>,
    /// Fixed tensors.
    pub buffers: Buffers,
    store: Store,
    encoder: encoder::Encoder,
    decoder: Decoder,
    device: Device,
}

impl Stgt {
    /// A freshly initialised model.
    pub fn new(
        config: &ModelConfig,
        vocab: Vec<String>,
        buffers: Buffers,
        seed: u64,
        device: &Device,
    ) -> anyhow::Result<Self> {
        config.validate()?;
        anyhow::ensure!(
            vocab.first().map(String::as_str) == Some(PAD),
            "vocabulary must start with {PAD}"
        );
        let store = Store::new(seed, device);
        let root = store.root();
        let d = config.d_model;
        let encoder = encoder::Encoder::new(
            &root.pp("encoder"),
            vocab.len(),
            d,
            config.heads,
            config.ffn,
            config.encoder_layers,
        )?;
        let decoder = match config.variant {
            DecoderVariant::Pt => {
                Decoder::Frame(pt::FrameDecoder::new(&root.pp("decoder"), config, JOINTS)?)
            }
            _ => {
                let chain = graph::temporal_offsets(config.max_offset);
                Decoder::Joint(decoder::JointDecoder::new(
                    &root.pp("decoder"),
                    config,
                    &buffers.lsym,
                    &buffers.laplacian_pe,
                    &chain,
                )?)
            }
        };
        Ok(Stgt {
            config: config.clone(),
            vocab,
            buffers,
            store,
            encoder,
            decoder,
            device: device.clone(),
        })
    }

    /// The trainable parameters.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Device of every tensor.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Token ids of `glosses`; an unknown gloss is an error that lists the vocabulary.
    pub fn tokens(&self, glosses: &[String]) -> anyhow::Result<Vec<u32>> {
        glosses
            .iter()
            .map(|g| {
                self.vocab
                    .iter()
                    .skip(1)
                    .position(|v| v == g)
                    .map(|i| i as u32 + 1)
                    .with_context(|| {
                        format!(
                            "unknown gloss {g:?}; the model knows: {}",
                            self.vocab[1..].join(" ")
                        )
                    })
            })
            .collect()
    }

    /// Encodes a padded gloss batch: `tokens` `B × S` (u32), `mask` `B × S` (1 gloss, 0 padding).
    pub fn encode(&self, tokens: &Tensor, mask: &Tensor) -> candle_core::Result<Encoded> {
        let (b, s) = mask.dims2()?;
        let key_add = mask
            .affine(-f64::from(MASKED), f64::from(MASKED))?
            .reshape((b, 1, 1, s))?;
        Ok(Encoded {
            memory: self.encoder.forward(tokens, &key_add)?,
            key_add,
        })
    }

    /// Encodes one gloss sequence.
    pub fn encode_one(&self, tokens: &[u32]) -> candle_core::Result<Encoded> {
        let t = Tensor::from_vec(tokens.to_vec(), (1, tokens.len()), &self.device)?;
        self.encode(
            &t,
            &Tensor::ones((1, tokens.len()), DType::F32, &self.device)?,
        )
    }

    /// Teacher-forced decoding: joints `(B, T, G, 3)` and counter `(B, T)` from inputs `(B, T, G, 3)`,
    /// where input t is the frame before output t.
    pub fn forward(&self, enc: &Encoded, inputs: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        self.forward_aligned(enc, inputs, &mut Vec::new())
    }

    /// [`Stgt::forward`], also pushing every decoder layer's encoder–decoder attention weights to
    /// `alignment`, each `(B, K, T, S)` with K the attending rows per frame (heads, × joints for
    /// the joint-token decoder).
    pub fn forward_aligned(
        &self,
        enc: &Encoded,
        inputs: &Tensor,
        alignment: &mut Vec<Tensor>,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        match &self.decoder {
            Decoder::Joint(d) => d.forward(&enc.memory, &enc.key_add, inputs, alignment),
            Decoder::Frame(d) => d.forward(&enc.memory, &enc.key_add, inputs, alignment),
        }
    }

    /// A fresh incremental decoding state for `enc`.
    pub fn start(&self, enc: &Encoded) -> candle_core::Result<DecodeState> {
        let caches = match &self.decoder {
            Decoder::Joint(d) => Caches::Joint(d.start(&enc.memory)?),
            Decoder::Frame(d) => Caches::Frame(d.start(&enc.memory)?),
        };
        Ok(DecodeState { t: 0, caches })
    }

    /// Decodes the next frame from the previous one `(B, G, 3)`: joints `(B, G, 3)`, counter `(B)`.
    pub fn step(
        &self,
        enc: &Encoded,
        state: &mut DecodeState,
        prev: &Tensor,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        let t = state.t;
        let out = match (&self.decoder, &mut state.caches) {
            (Decoder::Joint(d), Caches::Joint(c)) => d.step(&enc.key_add, prev, t, c)?,
            (Decoder::Frame(d), Caches::Frame(c)) => d.step(&enc.key_add, prev, t, c)?,
            _ => candle_core::bail!("decode state belongs to another decoder"),
        };
        state.t += 1;
        Ok(out)
    }
}

#[cfg(test)]
pub(crate) mod tests;
