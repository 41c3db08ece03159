//! Goldens of the device decoder (docs/DESIGN.md §5): fixed-seed model files of the
//! default shape, one per decoder variant, decoded free-running from fixed glosses; an FNV-1a 64
//! hash over the f32 bits of every output frame and counter must equal the committed value in
//! `tests/goldens/decode.txt`, in debug and in release (`cargo test -p stgt-tests --test goldens`
//! and `cargo test --release -p stgt-tests --test goldens` both pass) and across runs.
//!
//! The model file's own bytes are hashed too (the converter is deterministic). Re-blessing is the
//! one golden mechanism's (`core/tests/golden/mod.rs`):
//! `STGT_BLESS=1 cargo test --release -p stgt-tests --test goldens`.

#[path = "../../core/tests/golden/mod.rs"]
mod golden;

use std::collections::HashMap;
use std::fmt::Write as _;

use candle_core::{Device, Tensor};
use host_tools::convert::{self, Limits, calibrate::InputScale};
use host_tools::model::checkpoint::{self, Meta};
use host_tools::model::{BiasInit, Buffers, DecoderVariant, GraphKind, ModelConfig};
use host_tools::rng::Rng;
use stgt_core::decode::{Decoder, DecoderStorage, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::model::{DType, ModelView};

/// The input glosses (ids into the synthetic vocabulary).
const GLOSSES: [u16; 8] = [3, 1, 4, 1, 5, 9, 2, 6];
/// Frames cap (the header's `max_frames`): small so that the debug build stays fast.
const MAX_FRAMES: u16 = 12;

/// The default config's shape (configs/models/default.json at the time of writing), fixed here so that
/// tuning the default model does not move the goldens.
fn config(variant: DecoderVariant) -> ModelConfig {
    ModelConfig {
        variant,
        graph: GraphKind::CM,
        d_model: 64,
        heads: 4,
        encoder_layers: 2,
        decoder_layers: 2,
        ffn: 256,
        laplacian_pe: 8,
        max_offset: 256,
        bias_init: BiasInit::Lsym,
    }
}

/// A model file with SplitMix64 weights: linear weights uniform in ±1/√in, LayerNorm γ near 1,
/// biases and graph biases small; real graph buffers; scales fixed (4/127 for activations, 1/127
/// for attention probabilities) so that calibration code cannot move the goldens.
fn model_file(variant: DecoderVariant) -> Vec<u8> {
    let cfg = config(variant);
    let mut vocab = vec!["<pad>".to_string()];
    vocab.extend(('A'..='Z').map(String::from));
    let expected = checkpoint::expected(&cfg, &vocab);
    let graph = Buffers::from_graph(&cfg, &Device::Cpu).unwrap();
    let mut rng = Rng::new(0x5EED_0004);
    let mut tensors = HashMap::new();
    for (name, shape) in &expected {
        let n: usize = shape.iter().product();
        let mut u = |scale: f32| -> Vec<f32> {
            (0..n)
                .map(|_| (rng.uniform() * 2.0 - 1.0) * scale)
                .collect()
        };
        let t = match name.as_str() {
            "buffers.lsym" => graph.lsym.clone(),
            "buffers.laplacian_pe" => graph.laplacian_pe.clone(),
            "buffers.rest_frame" => {
                Tensor::from_vec(u(0.5), shape.as_slice(), &Device::Cpu).unwrap()
            }
            // A low counter bias keeps random counters below the stop, so every variant decodes the
            // full frame cap and the hashes cover all of it (decode.txt: frames 12).
            "decoder.counter_out.bias" => Tensor::from_vec(vec![-2.0f32], 1, &Device::Cpu).unwrap(),
            "buffers.joint_observed" => {
                // Joint 9 never observed: exercises the rest-frame substitution.
                let v: Vec<f32> = (0..JOINTS)
                    .map(|j| if j == 9 { 0.0 } else { 1.0 })
                    .collect();
                Tensor::from_vec(v, JOINTS, &Device::Cpu).unwrap()
            }
            _ => {
                let values = if shape.len() == 2 && name.ends_with(".weight") {
                    u(1.0 / (shape[1] as f32).sqrt())
                } else if name.contains("norm") && name.ends_with(".weight") {
                    u(0.1).into_iter().map(|v| 1.0 + v).collect()
                } else if name.ends_with(".bias") && shape.len() == 1 {
                    u(0.1)
                } else {
                    u(0.5)
                };
                Tensor::from_vec(values, shape.as_slice(), &Device::Cpu).unwrap()
            }
        };
        tensors.insert(name.clone(), t);
    }
    let meta = Meta { vocab, fps: 25.0 };
    let limits = Limits {
        max_glosses: 16,
        max_frames: MAX_FRAMES,
        window: MAX_FRAMES,
        counter_stop: 0.97,
    };
    let (mut file, _) = convert::build_from(&cfg, &meta, &tensors, limits).unwrap();
    let scales: Vec<InputScale> = file
        .tensors
        .iter()
        .filter(|t| {
            (t.dtype == DType::I8 && t.name != "encoder.embed.weight") || t.name.ends_with("_scale")
        })
        .map(|t| {
            let clip = if t.name.ends_with(".p_scale") {
                1.0
            } else {
                4.0
            };
            InputScale {
                name: t.name.clone(),
                observed: 0,
                max: clip,
                clip,
                scale: (clip / 127.0) as f32,
                clipped: 0.0,
            }
        })
        .collect();
    convert::apply_scales(&mut file, &scales).unwrap();
    file.to_bytes().unwrap()
}

/// (frames decoded, hash over every frame's f32 bits and counter).
fn decode_hash(bytes: &[u8]) -> (usize, u64) {
    let view = ModelView::parse(bytes).unwrap();
    let plan = MemoryPlan::for_model(&view, GLOSSES.len()).unwrap();
    // The plan from the config alone is the same (the device checks its buffers with it).
    assert_eq!(MemoryPlan::for_config(&view, GLOSSES.len()).unwrap(), plan);
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let mut dec = Decoder::start(&view, &GLOSSES, &mut f, &mut i).unwrap();
    hash_frames(|out| dec.next_frame(out).unwrap())
}

/// [`decode_hash`] with the blocks bound into caller storage (`Decoder::start_in`), which the
/// caller reuses from model to model.
fn decode_hash_in<'m>(view: &'m ModelView<'m>, storage: &mut DecoderStorage<'m>) -> (usize, u64) {
    let plan = MemoryPlan::for_model(view, GLOSSES.len()).unwrap();
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let mut dec = Decoder::start_in(storage, view, &GLOSSES, &mut f, &mut i).unwrap();
    hash_frames(|out| dec.next_frame(out).unwrap())
}

/// Frames from `next` until it returns `None`, and their hash.
fn hash_frames(mut next: impl FnMut(&mut [[f32; 3]; JOINTS]) -> Option<f32>) -> (usize, u64) {
    let mut out = [[0f32; 3]; JOINTS];
    let (mut h, mut frames) = (golden::Fnv1a::default(), 0);
    while let Some(counter) = next(&mut out) {
        h.f32s(out.iter().flatten().copied());
        h.f32s([counter]);
        frames += 1;
    }
    (frames, h.finish())
}

/// `ModelView` parsing and model building take more than a default test thread's stack in the
/// unoptimised build (the decoder's own tests found > 1 MiB), so the work runs on a 64 MiB thread.
#[test]
fn decoded_frames_match_the_committed_hashes() {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(goldens)
        .unwrap()
        .join()
        .unwrap();
}

fn goldens() {
    let mut actual = String::new();
    let files: Vec<Vec<u8>> = DecoderVariant::ALL.iter().map(|&v| model_file(v)).collect();
    let views: Vec<ModelView<'_>> = files.iter().map(|b| ModelView::parse(b).unwrap()).collect();
    // One storage for every variant, in order: frame-token and joint-token blocks bound in turn.
    let mut storage = DecoderStorage::new();
    for (k, v) in DecoderVariant::ALL.into_iter().enumerate() {
        let bytes = &files[k];
        assert_eq!(
            decode_hash_in(&views[k], &mut storage),
            decode_hash(bytes),
            "{v:?}: decoding in caller storage differs"
        );
        let mut fh = golden::Fnv1a::default();
        fh.bytes(bytes);
        let fh = fh.finish();
        let (frames, h) = decode_hash(bytes);
        // Across runs within one process: a second decode from fresh buffers is identical.
        assert_eq!(decode_hash(bytes), (frames, h), "{v:?}: second run differs");
        let name = v.name();
        writeln!(
            actual,
            "{name} file {fh:016x} frames {frames} output {h:016x}"
        )
        .unwrap();
    }
    golden::check("decode.txt", &actual);
}
