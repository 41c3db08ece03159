//! Shapes of every variant, causality, step-vs-forward equivalence, checkpoint round trip.

use candle_core::{D, DType, Device, IndexOp, Tensor};
use stgt_core::graph::JOINTS;

use super::*;
use crate::rng::Rng;

/// Largest |step − forward| accepted: both are f32 sums of the same terms in different orders.
const STEP_TOLERANCE: f32 = 1e-5;

pub(crate) fn tiny(variant: DecoderVariant) -> ModelConfig {
    ModelConfig {
        variant,
        graph: GraphKind::CM,
        d_model: 16,
        heads: 2,
        encoder_layers: 1,
        decoder_layers: 2,
        ffn: 32,
        laplacian_pe: 4,
        max_offset: 8,
        bias_init: BiasInit::Lsym,
    }
}

fn vocab() -> Vec<String> {
    [PAD, "A", "B", "C"].iter().map(|s| s.to_string()).collect()
}

pub(crate) fn model(variant: DecoderVariant) -> Stgt {
    let dev = Device::Cpu;
    let cfg = tiny(variant);
    Stgt::new(
        &cfg,
        vocab(),
        Buffers::from_graph(&cfg, &dev).unwrap(),
        7,
        &dev,
    )
    .unwrap()
}

fn inputs(b: usize, t: usize, seed: u64) -> Tensor {
    let mut rng = Rng::new(seed);
    let v: Vec<f32> = (0..b * t * JOINTS * 3)
        .map(|_| rng.normal() * 0.3)
        .collect();
    Tensor::from_vec(v, (b, t, JOINTS, 3), &Device::Cpu).unwrap()
}

fn encoded(m: &Stgt) -> Encoded {
    let dev = Device::Cpu;
    // Second sequence is padded: its third gloss must be ignored.
    let tokens = Tensor::new(&[[1u32, 2, 3], [3, 1, 0]], &dev).unwrap();
    let mask = Tensor::new(&[[1f32, 1., 1.], [1., 1., 0.]], &dev).unwrap();
    m.encode(&tokens, &mask).unwrap()
}

fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

#[test]
fn every_variant_has_the_documented_shapes() {
    for v in DecoderVariant::ALL {
        let m = model(v);
        let (joints, counter) = m.forward(&encoded(&m), &inputs(2, 5, 1)).unwrap();
        assert_eq!(joints.dims(), &[2, 5, JOINTS, 3], "{v:?}");
        assert_eq!(counter.dims(), &[2, 5], "{v:?}");
    }
}

#[test]
fn outputs_never_depend_on_later_frames() {
    for v in DecoderVariant::ALL {
        let m = model(v);
        let enc = encoded(&m);
        let a = inputs(2, 6, 1);
        // Change frames 3..6 only.
        let b = Tensor::cat(&[a.narrow(1, 0, 3).unwrap(), inputs(2, 3, 9)], 1).unwrap();
        let (ja, ca) = m.forward(&enc, &a).unwrap();
        let (jb, cb) = m.forward(&enc, &b).unwrap();
        assert_eq!(
            max_abs_diff(&ja.narrow(1, 0, 3).unwrap(), &jb.narrow(1, 0, 3).unwrap()),
            0.0,
            "{v:?}"
        );
        assert_eq!(
            max_abs_diff(&ca.narrow(1, 0, 3).unwrap(), &cb.narrow(1, 0, 3).unwrap()),
            0.0,
            "{v:?}"
        );
        // And the change is visible from frame 3 on, so the test can fail.
        assert!(
            max_abs_diff(&ja.narrow(1, 3, 3).unwrap(), &jb.narrow(1, 3, 3).unwrap()) > 1e-4,
            "{v:?}"
        );
    }
}

#[test]
fn padding_glosses_are_ignored() {
    let m = model(DecoderVariant::StGsaGcn);
    let dev = Device::Cpu;
    let x = inputs(1, 3, 2);
    let short = m.encode_one(&[3, 1]).unwrap();
    let padded = m
        .encode(
            &Tensor::new(&[[3u32, 1, 2]], &dev).unwrap(),
            &Tensor::new(&[[1f32, 1., 0.]], &dev).unwrap(),
        )
        .unwrap();
    let (a, _) = m.forward(&short, &x).unwrap();
    let (b, _) = m.forward(&padded, &x).unwrap();
    assert!(max_abs_diff(&a, &b) < STEP_TOLERANCE);
}

#[test]
fn step_decoding_matches_teacher_forcing() {
    // 10 frames exceed max_offset = 8, so the clamped offsets are exercised too.
    for v in DecoderVariant::ALL {
        let m = model(v);
        let enc = encoded(&m);
        let x = inputs(2, 10, 3);
        let (jf, cf) = m.forward(&enc, &x).unwrap();
        let mut state = m.start(&enc).unwrap();
        for t in 0..10 {
            let (js, cs) = m.step(&enc, &mut state, &x.i((.., t)).unwrap()).unwrap();
            let dj = max_abs_diff(&js, &jf.i((.., t)).unwrap());
            let dc = max_abs_diff(&cs, &cf.i((.., t)).unwrap());
            assert!(
                dj < STEP_TOLERANCE && dc < STEP_TOLERANCE,
                "{v:?} frame {t}: {dj} {dc}"
            );
        }
        assert_eq!(state.frames(), 10);
    }
}

#[test]
fn bias_starts_from_lsym_and_gcn_uses_it() {
    let m = model(DecoderVariant::StGsaGcn);
    let vars: std::collections::HashMap<_, _> = m.store().vars().into_iter().collect();
    let bias = vars["decoder.layers.0.spatial.bias"].as_tensor();
    assert_eq!(bias.dims(), &[2, JOINTS, JOINTS]);
    // Head 1 equals L_sym: 1 on the diagonal, −1/√(dᵢdⱼ) for an edge (nose 0 – neck 1: degrees 1 and 3).
    assert_eq!(bias.i((1, 0, 0)).unwrap().to_scalar::<f32>().unwrap(), 1.0);
    let v = bias.i((1, 0, 1)).unwrap().to_scalar::<f32>().unwrap();
    assert!((v + 1.0 / 3f32.sqrt()).abs() < 1e-6, "{v}");
    let t = vars["decoder.layers.1.temporal.bias"].as_tensor();
    assert_eq!(
        t.i(0).unwrap().to_vec1::<f32>().unwrap(),
        vec![1.0, -0.5, 0., 0., 0., 0., 0., 0.]
    );
}

#[test]
fn same_seed_same_weights() {
    let a = checkpoint::named_tensors(&model(DecoderVariant::StGsa));
    let b = checkpoint::named_tensors(&model(DecoderVariant::StGsa));
    assert_eq!(a.len(), b.len());
    for ((na, ta), (nb, tb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert_eq!(max_abs_diff(ta, tb), 0.0, "{na}");
    }
}

#[test]
fn checkpoint_round_trips_exactly() {
    let dir = std::env::temp_dir().join(format!("stgt-ckpt-{}", std::process::id()));
    let m = model(DecoderVariant::StGsaGcn);
    let config = Config {
        model: m.config.clone(),
        train: crate::train::tests::tiny_train(),
    };
    let meta = checkpoint::Meta {
        vocab: m.vocab.clone(),
        fps: 25.0,
    };
    checkpoint::save(&dir, &config, &meta, &m, "model.safetensors").unwrap();
    let (back, config_back, meta_back) =
        checkpoint::load(&dir, "model.safetensors", &Device::Cpu).unwrap();
    assert_eq!(config_back, config);
    assert_eq!(meta_back, meta);
    let a = checkpoint::named_tensors(&m);
    let b = checkpoint::named_tensors(&back);
    for ((na, ta), (nb, tb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert_eq!(
            ta.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            tb.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            "{na}"
        );
    }
    let enc = encoded(&m);
    let (j1, _) = m.forward(&enc, &inputs(2, 3, 4)).unwrap();
    let (j2, _) = back.forward(&encoded(&back), &inputs(2, 3, 4)).unwrap();
    assert_eq!(max_abs_diff(&j1, &j2), 0.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_gloss_lists_the_vocabulary() {
    let m = model(DecoderVariant::Pt);
    let err = m.tokens(&["A".into(), "Q".into()]).unwrap_err().to_string();
    assert_eq!(err, "unknown gloss \"Q\"; the model knows: A B C");
    assert_eq!(m.tokens(&["C".into(), "A".into()]).unwrap(), vec![3, 1]);
}

#[test]
fn counter_is_one_value_per_frame() {
    let m = model(DecoderVariant::StGsaGcn);
    let (_, c) = m.forward(&encoded(&m), &inputs(2, 4, 5)).unwrap();
    assert_eq!(c.dtype(), DType::F32);
    assert_eq!(c.sum(D::Minus1).unwrap().dims(), &[2]);
}
