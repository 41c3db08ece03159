//! Float checkpoints and int8 model files as rows, each decoded honestly.

use std::collections::HashSet;
use std::path::Path;

use anyhow::Context;
use stgt_core::graph::JOINTS;
use stgt_weights::model::ModelView;

use super::{Frame, Prediction, Row, score_method};
use crate::backtranslate::Recogniser;
use crate::data::motion::Motion;
use crate::dataset::Sample;

/// What scores a model row.
pub(crate) struct Model<'a> {
    /// The checkpoint folder or model file.
    pub(crate) path: &'a Path,
    /// Its glosses: a word with any other is left out of every row.
    vocab: HashSet<String>,
    /// Per joint, 1 where training ever observed it. The model outputs the others at rest, and
    /// the recogniser takes them as unknown, as in the `.pose` files `infer` writes.
    observed: [f32; JOINTS],
    /// `(model, data)` frame rates where they differ: the output is resampled to the data's rate,
    /// as `sign` plays a model at its output rate, so DTW-MJE and length compare like with like.
    rates: Option<(f32, f32)>,
    kind: Kind,
}

/// `(model, data)` when the rates differ, with the note that says so.
fn rates(what: &Path, model_fps: f32, data_fps: f32) -> Option<(f32, f32)> {
    (model_fps != data_fps).then(|| {
        eprintln!(
            "note: {} decodes at {model_fps} fps; its output is resampled to the data's {data_fps} fps",
            what.display()
        );
        (model_fps, data_fps)
    })
}

enum Kind {
    Float(Box<crate::model::Stgt>),
    /// The file's bytes (parsed again, once, to decode).
    Int8(Vec<u8>),
}

impl<'a> Model<'a> {
    /// The float checkpoint in `dir`, for a corpus at `fps`.
    pub(crate) fn float(dir: &'a Path, fps: f32) -> anyhow::Result<Model<'a>> {
        let (model, _, meta) =
            crate::model::checkpoint::load(dir, "model.safetensors", &candle_core::Device::Cpu)
                .with_context(|| format!("loading checkpoint {}", dir.display()))?;
        let obs: Vec<f32> = model.buffers.joint_observed.to_vec1()?;
        Ok(Model {
            path: dir,
            vocab: model.vocab.iter().cloned().collect(),
            observed: std::array::from_fn(|j| obs.get(j).copied().unwrap_or(1.0)),
            rates: rates(dir, meta.fps, fps),
            kind: Kind::Float(Box::new(model)),
        })
    }

    /// The int8 model file at `path`, for a corpus at `fps`.
    pub(crate) fn int8(path: &'a Path, fps: f32) -> anyhow::Result<Model<'a>> {
        let bytes =
            std::fs::read(path).with_context(|| format!("reading model {}", path.display()))?;
        let (model_fps, vocab, observed) = {
            let v = view(&bytes).with_context(|| path.display().to_string())?;
            let vocab: HashSet<String> = v.vocab().iter().map(|g| g.to_string()).collect();
            let observed = crate::device::observed_joints(&v).map(f32::from);
            (v.config().fps, vocab, observed)
        };
        Ok(Model {
            path,
            vocab,
            observed,
            rates: rates(path, model_fps, fps),
            kind: Kind::Int8(bytes),
        })
    }

    /// Whether it knows every one of `glosses`.
    pub(crate) fn knows_all(&self, glosses: &[String]) -> bool {
        glosses.iter().all(|g| self.vocab.contains(g))
    }

    /// Its output at the data's rate, with the joints it never saw marked unknown.
    fn prediction(&self, frames: Vec<Frame>) -> Prediction {
        let frames = match self.rates {
            Some((model, data)) => {
                let motion = Motion {
                    conf: vec![self.observed; frames.len()],
                    frames,
                };
                motion.resample(model, data, 1.0).frames
            }
            None => frames,
        };
        Prediction {
            confidence: Some(vec![self.observed; frames.len()]),
            frames,
        }
    }
}

/// The model file's view (checked once when it was read, so this cannot fail afterwards in practice).
fn view(bytes: &[u8]) -> anyhow::Result<ModelView<'_>> {
    ModelView::parse(bytes).map_err(|e| anyhow::anyhow!("not a valid model file: {e}"))
}

/// The last component of `p`, to name a row.
fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Scores a float checkpoint (honest decoding, [`crate::infer::decode`]) or an int8 model file
/// (the stgt-core decoder, [`crate::sign::decode_int8`], to its own counter stop).
pub(crate) fn model_row(
    samples: &[Sample],
    judge: Option<&Recogniser>,
    model: &Model<'_>,
    max_frames: usize,
    stop_at: f32,
) -> anyhow::Result<Row> {
    let path = model.path;
    match &model.kind {
        Kind::Float(m) => {
            let variant = m.config.variant.name();
            let name = format!("float checkpoint ({}, {variant})", file_name(path));
            score_method(samples, judge, &name, &mut |g| {
                let frames = crate::infer::decode(m, g, max_frames, stop_at)?.0;
                Ok(model.prediction(frames))
            })
            .with_context(|| format!("checkpoint {}", path.display()))
        }
        Kind::Int8(bytes) => {
            let v = view(bytes)?;
            let name = format!(
                "int8 model ({}, {})",
                file_name(path),
                v.config().variant.name()
            );
            score_method(samples, judge, &name, &mut |g| {
                Ok(model.prediction(crate::sign::decode_int8(&v, g)?.0))
            })
            .with_context(|| format!("model {}", path.display()))
        }
    }
}
