//! The device decoder (`stgt_core::decode`) against a plain f64 reference of the same math
//! (docs/TENSORS.md, host-tools `model/`), for every variant, on small random-weight model files
//! built with `ModelFile`; plus capacity errors, determinism and the ring buffer.
//!
//! The reference is written independently of the device code: whole teacher-forced sequences
//! (no KV caches), attention as explicit masked softmax over all frames, weights dequantised from
//! the file (`q · scale`), f64 everywhere. Activation scales come from the decoder's own calibration
//! mode (max |x| / 127), the flow `host-tools convert-weights` follows.

mod golden;

use std::collections::HashMap;
use std::fmt::Write as _;

use stgt_core::Error;
use stgt_core::decode::{Decoder, MemoryPlan, Observer, Tap};
use stgt_core::graph::{JOINTS, spatial_lsym};
use stgt_core::quant::quantize_per_channel;
use stgt_weights::{
    DecoderVariant, GraphKind, ModelConfig, ModelFile, ModelView, NormPlacement, TensorData,
};

/// f32 calibration path vs f64 reference: only float rounding differs (f32 sums over ≤ 64 terms,
/// five post-LN sub-layers per block), so outputs of magnitude ~1 agree to about 1e-6 (measured: ≤ 6e-7).
const CALIB_TOL: f64 = 1e-5;
/// Quantized path vs f64 reference: mean |error| relative to the mean |output| over all frames and
/// joints. Int8 activations (127 levels at max-abs scales) at ~20 products per block give errors of
/// about 1 % per product that LayerNorm does not amplify; 5 % leaves room for unlucky seeds.
const QUANT_REL_TOL: f64 = 0.05;
/// Counter of the quantized path vs reference, absolute.
const QUANT_COUNTER_TOL: f64 = 0.1;

const G: usize = JOINTS;

// ---------------------------------------------------------------- random weights and model files

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn uniform(&mut self, bound: f64) -> f32 {
        ((self.next() * 2.0 - 1.0) * bound) as f32
    }
}

#[derive(Clone, Copy)]
struct Spec {
    variant: DecoderVariant,
    d: usize,
    heads: usize,
    ffn: usize,
    enc: usize,
    dec: usize,
    pe_k: usize,
    vocab: usize,
    max_glosses: usize,
    max_frames: usize,
    window: usize,
    offsets: usize,
}

fn spec(variant: DecoderVariant) -> Spec {
    Spec {
        variant,
        d: 16,
        heads: 2,
        ffn: 32,
        enc: 1,
        dec: 2,
        pe_k: 4,
        vocab: 6,
        max_glosses: 6,
        max_frames: 8,
        window: 8,
        offsets: 3,
    }
}

enum Kind {
    /// Linear weight: I8 per channel, input scale from calibration.
    Linear,
    /// F32 as is.
    Plain,
    /// Attention activation scale (F32 [1]) from calibration.
    Scale,
}

struct Float {
    name: String,
    shape: Vec<usize>,
    values: Vec<f32>,
    kind: Kind,
}

fn branches(v: DecoderVariant) -> ((bool, bool), (bool, bool)) {
    match v {
        DecoderVariant::Pt => ((false, false), (false, false)),
        DecoderVariant::SGsaGcn => ((true, false), (false, true)),
        DecoderVariant::GcnTGsa => ((false, true), (true, false)),
        DecoderVariant::StGsa => ((true, false), (true, false)),
        DecoderVariant::StGsaGcn => ((true, true), (true, true)),
    }
}

fn floats(s: &Spec, seed: u64) -> Vec<Float> {
    let mut r = Rng(seed);
    let mut out = Vec::new();
    let d = s.d;
    let mut push = |name: String, shape: Vec<usize>, values: Vec<f32>, kind| {
        out.push(Float {
            name,
            shape,
            values,
            kind,
        })
    };
    let mut t = Vec::new();
    // (name, out, in, bias)
    let linear =
        |t: &mut Vec<(String, usize, usize, bool)>, p: String, o, i, b| t.push((p, o, i, b));
    let attn = |t: &mut Vec<(String, usize, usize, bool)>, p: &str| {
        for x in ["q", "k", "v", "o"] {
            t.push((format!("{p}.{x}"), d, d, true));
        }
    };
    let mut attns = Vec::new();
    let mut norms = Vec::new();
    for i in 0..s.enc {
        let p = format!("encoder.layers.{i}");
        attn(&mut t, &format!("{p}.self_attn"));
        attns.push(format!("{p}.self_attn"));
        linear(&mut t, format!("{p}.ffn.fc1"), s.ffn, d, true);
        linear(&mut t, format!("{p}.ffn.fc2"), d, s.ffn, true);
        norms.push(format!("{p}.norm1"));
        norms.push(format!("{p}.norm2"));
    }
    let joint = s.variant != DecoderVariant::Pt;
    let ((sa, sg), (ta, tg)) = branches(s.variant);
    let mut extra: Vec<(String, Vec<usize>, f64)> = Vec::new();
    if joint {
        linear(&mut t, "decoder.joint_in".into(), d, 3, true);
        linear(&mut t, "decoder.pe_proj".into(), d, s.pe_k, false);
        linear(&mut t, "decoder.joint_out".into(), 3, d, true);
    } else {
        linear(&mut t, "decoder.frame_in".into(), d, 3 * G, true);
        linear(&mut t, "decoder.joint_out".into(), 3 * G, d, true);
    }
    linear(&mut t, "decoder.counter_out".into(), 1, d, true);
    for i in 0..s.dec {
        let p = format!("decoder.layers.{i}");
        if joint {
            for (sub, a, g) in [("spatial", sa, sg), ("temporal", ta, tg)] {
                if a {
                    attn(&mut t, &format!("{p}.{sub}.attn"));
                    attns.push(format!("{p}.{sub}.attn"));
                    let shape = if sub == "spatial" {
                        vec![s.heads, G, G]
                    } else {
                        vec![s.heads, s.offsets]
                    };
                    extra.push((format!("{p}.{sub}.bias"), shape, 1.0));
                }
                if g {
                    linear(&mut t, format!("{p}.{sub}.gcn"), d, d, true);
                }
                if a && g {
                    linear(&mut t, format!("{p}.{sub}.gate.w1"), d, d, true);
                    linear(&mut t, format!("{p}.{sub}.gate.w2"), d, d, false);
                    linear(&mut t, format!("{p}.{sub}.gate.w3"), d, d, false);
                }
            }
            for n in ["norm_s", "norm_t", "norm_c", "norm_f"] {
                norms.push(format!("{p}.{n}"));
            }
        } else {
            attn(&mut t, &format!("{p}.self_attn"));
            attns.push(format!("{p}.self_attn"));
            for n in ["norm1", "norm2", "norm3"] {
                norms.push(format!("{p}.{n}"));
            }
        }
        attn(&mut t, &format!("{p}.cross_attn"));
        attns.push(format!("{p}.cross_attn"));
        linear(&mut t, format!("{p}.ffn.fc1"), s.ffn, d, true);
        linear(&mut t, format!("{p}.ffn.fc2"), d, s.ffn, true);
    }
    for (name, o, i, b) in t {
        let bound = 1.0 / (i as f64).sqrt();
        let w = (0..o * i).map(|_| r.uniform(bound)).collect();
        push(format!("{name}.weight"), vec![o, i], w, Kind::Linear);
        if b {
            let bv = (0..o).map(|_| r.uniform(bound)).collect();
            push(format!("{name}.bias"), vec![o], bv, Kind::Plain);
        }
    }
    for a in attns {
        for sc in ["q_scale", "k_scale", "v_scale", "p_scale"] {
            push(format!("{a}.{sc}"), vec![1], vec![0.0], Kind::Scale);
        }
    }
    for n in norms {
        push(
            format!("{n}.weight"),
            vec![d],
            (0..d).map(|_| 1.0 + r.uniform(0.2)).collect(),
            Kind::Plain,
        );
        push(
            format!("{n}.bias"),
            vec![d],
            (0..d).map(|_| r.uniform(0.2)).collect(),
            Kind::Plain,
        );
    }
    for (name, shape, bound) in extra {
        let n = shape.iter().product();
        push(
            name,
            shape,
            (0..n).map(|_| r.uniform(bound)).collect(),
            Kind::Plain,
        );
    }
    push(
        "encoder.embed.weight".into(),
        vec![s.vocab, d],
        (0..s.vocab * d).map(|_| r.uniform(0.25)).collect(),
        Kind::Plain,
    );
    let lsym: Vec<f32> = spatial_lsym(GraphKind::CM)
        .iter()
        .flatten()
        .copied()
        .collect();
    push("buffers.lsym".into(), vec![G, G], lsym, Kind::Plain);
    push(
        "buffers.rest_frame".into(),
        vec![G, 3],
        (0..3 * G).map(|_| r.uniform(1.0)).collect(),
        Kind::Plain,
    );
    let observed = (0..G)
        .map(|j| if j % 17 == 5 { 0.0 } else { 1.0 })
        .collect();
    push(
        "buffers.joint_observed".into(),
        vec![G],
        observed,
        Kind::Plain,
    );
    out
}

fn config(s: &Spec) -> ModelConfig {
    ModelConfig {
        variant: s.variant,
        graph: GraphKind::CM,
        norm: NormPlacement::Post,
        d_model: s.d as u16,
        heads: s.heads as u8,
        encoder_layers: s.enc as u8,
        decoder_layers: s.dec as u8,
        ffn_dim: s.ffn as u16,
        vocab_size: s.vocab as u16,
        joints: G as u8,
        pe_k: s.pe_k as u8,
        max_glosses: s.max_glosses as u16,
        max_frames: s.max_frames as u16,
        window: s.window as u16,
        fps: 25.0,
        layer_norm_eps: 1e-5,
        counter_stop: 0.97,
    }
}

/// The model file; activation scales from `scales` (0 where absent).
fn file(s: &Spec, fl: &[Float], scales: &HashMap<String, f32>) -> Vec<u8> {
    let mut r = Rng(99);
    let tensors = fl
        .iter()
        .map(|f| {
            let shape: Vec<u32> = f.shape.iter().map(|&v| v as u32).collect();
            match f.kind {
                Kind::Linear => {
                    let (o, i) = (f.shape[0], f.shape[1]);
                    let mut q = vec![0i8; o * i];
                    let mut sc = vec![0f32; o];
                    quantize_per_channel(&f.values, o, i, &mut q, &mut sc).unwrap();
                    let xs = scales.get(&f.name).copied().unwrap_or(0.0);
                    TensorData::i8(&f.name, &shape, &q, &sc, xs)
                }
                Kind::Plain => TensorData::f32(&f.name, &shape, &f.values),
                Kind::Scale => {
                    let v = scales.get(&f.name).copied().unwrap_or(0.0);
                    TensorData::f32(&f.name, &shape, &[v])
                }
            }
        })
        .collect();
    ModelFile {
        config: config(s),
        vocab: (0..s.vocab).map(|i| format!("G{i}")).collect(),
        edges: vec![],
        laplacian_pe: (0..G * s.pe_k).map(|_| r.uniform(0.3)).collect(),
        tensors,
    }
    .to_bytes()
    .unwrap()
}

#[derive(Default)]
struct MaxAbs(HashMap<String, f32>);

impl Observer for MaxAbs {
    fn observe(&mut self, tensor: &str, input: &[f32]) {
        let m = self.0.entry(tensor.to_string()).or_insert(0.0);
        for v in input {
            *m = m.max(v.abs());
        }
    }
}

use stgt_core::graph::Frame;

/// Teacher-forcing inputs: the rest frame, then frames near it.
fn inputs(view: &ModelView<'_>, n: usize, seed: u64) -> Vec<Frame> {
    let rest: Vec<f32> = view
        .tensor("buffers.rest_frame")
        .unwrap()
        .f32s()
        .unwrap()
        .iter()
        .collect();
    let mut r = Rng(seed);
    (0..n)
        .map(|t| {
            let mut f = [[0f32; 3]; G];
            for (j, xyz) in f.iter_mut().enumerate() {
                for (c, v) in xyz.iter_mut().enumerate() {
                    *v = rest[j * 3 + c] + if t == 0 { 0.0 } else { r.uniform(0.3) };
                }
            }
            f
        })
        .collect()
}

const GLOSSES: [u16; 4] = [1, 4, 2, 5];

/// Calibrates on teacher-forced decoding and returns the final file bytes.
fn calibrated(s: &Spec, seed: u64) -> Vec<u8> {
    let fl = floats(s, seed);
    let raw = file(s, &fl, &HashMap::new());
    let view = ModelView::parse(&raw).unwrap();
    let plan = MemoryPlan::for_calibration(&view, s.max_glosses).unwrap();
    let mut obs = MaxAbs::default();
    {
        let mut f = vec![0f32; plan.f32_words];
        let mut i = vec![0i8; plan.i8_bytes];
        let mut dec =
            Decoder::start_calibrating(&view, &GLOSSES, &mut f, &mut i, &mut obs).unwrap();
        let mut out = [[0f32; 3]; G];
        for p in inputs(&view, s.max_frames, 7) {
            dec.next_frame_forced(&p, &mut out).unwrap();
        }
    }
    let scales = obs
        .0
        .into_iter()
        .map(|(k, v)| (k, if v > 0.0 { v / 127.0 } else { 1e-3 }))
        .collect();
    file(s, &fl, &scales)
}

/// Teacher-forced device outputs: (frames, counters).
fn device(view: &ModelView<'_>, calib: bool, ins: &[Frame]) -> (Vec<Frame>, Vec<f32>) {
    let plan = if calib {
        MemoryPlan::for_calibration(view, GLOSSES.len()).unwrap()
    } else {
        MemoryPlan::for_model(view, GLOSSES.len()).unwrap()
    };
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let mut obs = MaxAbs::default();
    let mut dec = if calib {
        Decoder::start_calibrating(view, &GLOSSES, &mut f, &mut i, &mut obs).unwrap()
    } else {
        Decoder::start(view, &GLOSSES, &mut f, &mut i).unwrap()
    };
    let mut frames = Vec::new();
    let mut counters = Vec::new();
    for p in ins {
        let mut out = [[0f32; 3]; G];
        counters.push(dec.next_frame_forced(p, &mut out).unwrap());
        frames.push(out);
    }
    (frames, counters)
}

// ---------------------------------------------------------------- the f64 reference

struct Reference<'a> {
    view: &'a ModelView<'a>,
    d: usize,
    heads: usize,
    eps: f64,
}

type Mat = Vec<Vec<f64>>;

impl Reference<'_> {
    fn values(&self, name: &str) -> Vec<f64> {
        let t = self.view.tensor(name).unwrap_or_else(|| panic!("{name}"));
        match t.f32s() {
            Some(v) => v.iter().map(f64::from).collect(),
            None => {
                let cols = t.elements() / t.shape()[0] as usize;
                t.data()
                    .iter()
                    .enumerate()
                    .map(|(k, &b)| {
                        f64::from(b as i8) * f64::from(t.scales().get(k / cols).unwrap())
                    })
                    .collect()
            }
        }
    }

    fn lin(&self, p: &str, x: &Mat) -> Mat {
        let t = self.view.tensor(&format!("{p}.weight")).unwrap();
        let (o, i) = (t.shape()[0] as usize, t.shape()[1] as usize);
        let w = self.values(&format!("{p}.weight"));
        let b = self
            .view
            .tensor(&format!("{p}.bias"))
            .map(|_| self.values(&format!("{p}.bias")));
        x.iter()
            .map(|xr| {
                (0..o)
                    .map(|r| {
                        let s: f64 = (0..i).map(|c| w[r * i + c] * xr[c]).sum();
                        s + b.as_ref().map_or(0.0, |b| b[r])
                    })
                    .collect()
            })
            .collect()
    }

    fn add_ln(&self, p: &str, x: &Mat, f: &Mat) -> Mat {
        let g = self.values(&format!("{p}.weight"));
        let b = self.values(&format!("{p}.bias"));
        x.iter()
            .zip(f)
            .map(|(a, c)| {
                let s: Vec<f64> = a.iter().zip(c).map(|(a, c)| a + c).collect();
                let n = s.len() as f64;
                let mean = s.iter().sum::<f64>() / n;
                let var = s.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
                s.iter()
                    .enumerate()
                    .map(|(k, v)| (v - mean) / (var + self.eps).sqrt() * g[k] + b[k])
                    .collect()
            })
            .collect()
    }

    /// `softmax((q kᵀ + B)/√d_k) v` with `bias(h, i, j)` = `Some(B)` or `None` for masked.
    fn attn(
        &self,
        p: &str,
        xq: &Mat,
        xkv: &Mat,
        bias: &dyn Fn(usize, usize, usize) -> Option<f64>,
    ) -> Mat {
        let q = self.lin(&format!("{p}.q"), xq);
        let k = self.lin(&format!("{p}.k"), xkv);
        let v = self.lin(&format!("{p}.v"), xkv);
        let dk = self.d / self.heads;
        let scale = 1.0 / (dk as f64).sqrt();
        let mut out = vec![vec![0.0; self.d]; xq.len()];
        for h in 0..self.heads {
            let r = h * dk..(h + 1) * dk;
            for i in 0..xq.len() {
                let logits: Vec<Option<f64>> = (0..xkv.len())
                    .map(|j| {
                        bias(h, i, j).map(|b| {
                            let dot: f64 = r.clone().map(|c| q[i][c] * k[j][c]).sum();
                            (dot + b) * scale
                        })
                    })
                    .collect();
                let m = logits
                    .iter()
                    .flatten()
                    .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
                let e: Vec<f64> = logits
                    .iter()
                    .map(|l| l.map_or(0.0, |l| (l - m).exp()))
                    .collect();
                let z: f64 = e.iter().sum();
                for c in r.clone() {
                    out[i][c] = (0..xkv.len()).map(|j| e[j] / z * v[j][c]).sum();
                }
            }
        }
        self.lin(&format!("{p}.o"), &out)
    }

    fn ffn(&self, p: &str, x: &Mat) -> Mat {
        let h: Mat = self
            .lin(&format!("{p}.ffn.fc1"), x)
            .into_iter()
            .map(|r| r.into_iter().map(|v| v.max(0.0)).collect())
            .collect();
        self.lin(&format!("{p}.ffn.fc2"), &h)
    }

    fn pe(&self, p: usize) -> Vec<f64> {
        (0..self.d)
            .map(|c| {
                let a = p as f64 / 10000f64.powf((c - c % 2) as f64 / self.d as f64);
                // The float model rounds the PE to f32.
                f64::from(if c % 2 == 0 { a.sin() } else { a.cos() } as f32)
            })
            .collect()
    }

    fn encode(&self, glosses: &[u16]) -> Mat {
        let e = self.values("encoder.embed.weight");
        let mut x: Mat = glosses
            .iter()
            .enumerate()
            .map(|(i, &g)| {
                let pe = self.pe(i);
                (0..self.d)
                    .map(|c| e[g as usize * self.d + c] * (self.d as f64).sqrt() + pe[c])
                    .collect()
            })
            .collect();
        for l in 0..self.view.config().encoder_layers {
            let p = format!("encoder.layers.{l}");
            let a = self.attn(&format!("{p}.self_attn"), &x, &x, &|_, _, _| Some(0.0));
            x = self.add_ln(&format!("{p}.norm1"), &x, &a);
            let f = self.ffn(&p, &x);
            x = self.add_ln(&format!("{p}.norm2"), &x, &f);
        }
        x
    }

    fn sigmoid(m: Mat) -> Mat {
        m.into_iter()
            .map(|r| r.into_iter().map(|v| 1.0 / (1.0 + (-v).exp())).collect())
            .collect()
    }

    /// `(1 − g) gcn + g gsa`, `g = σ(w1 y + w2 gcn + w3 gsa + b)`.
    fn fuse(&self, p: &str, y: &Mat, gsa: Option<Mat>, gcn: Option<Mat>) -> Mat {
        match (gsa, gcn) {
            (Some(a), Some(c)) => {
                let w1 = self.lin(&format!("{p}.gate.w1"), y);
                let w2 = self.lin(&format!("{p}.gate.w2"), &c);
                let w3 = self.lin(&format!("{p}.gate.w3"), &a);
                (0..y.len())
                    .map(|i| {
                        (0..self.d)
                            .map(|k| {
                                let g = 1.0 / (1.0 + (-(w1[i][k] + w2[i][k] + w3[i][k])).exp());
                                (1.0 - g) * c[i][k] + g * a[i][k]
                            })
                            .collect()
                    })
                    .collect()
            }
            (Some(a), None) => a,
            (None, Some(c)) => c,
            _ => unreachable!(),
        }
    }

    /// Teacher-forced decoding of `ins` (input t is the frame before output t).
    #[allow(clippy::needless_range_loop)] // x[t][g] reads clearer than zipped iterators here
    fn decode(&self, glosses: &[u16], ins: &[Frame]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mem = self.encode(glosses);
        let cfg = self.view.config();
        let w = cfg.window as usize;
        let tn = ins.len();
        let causal = |i: usize, j: usize| j <= i && i - j < w;
        let mut joints = Vec::new();
        let mut counters = Vec::new();
        if cfg.variant == DecoderVariant::Pt {
            let flat: Mat = ins
                .iter()
                .map(|f| f.iter().flatten().map(|&v| f64::from(v)).collect())
                .collect();
            let mut x = self.lin("decoder.frame_in", &flat);
            for (t, r) in x.iter_mut().enumerate() {
                for (v, p) in r.iter_mut().zip(self.pe(t)) {
                    *v += p;
                }
            }
            for l in 0..cfg.decoder_layers {
                let p = format!("decoder.layers.{l}");
                let a = self.attn(&format!("{p}.self_attn"), &x, &x, &|_, i, j| {
                    causal(i, j).then_some(0.0)
                });
                x = self.add_ln(&format!("{p}.norm1"), &x, &a);
                let c = self.attn(&format!("{p}.cross_attn"), &x, &mem, &|_, _, _| Some(0.0));
                x = self.add_ln(&format!("{p}.norm2"), &x, &c);
                let f = self.ffn(&p, &x);
                x = self.add_ln(&format!("{p}.norm3"), &x, &f);
            }
            joints = self.lin("decoder.joint_out", &x);
            counters = self
                .lin("decoder.counter_out", &x)
                .into_iter()
                .map(|r| r[0])
                .collect();
            return (joints, counters);
        }
        let ((sa, sg), (ta, tg)) = branches(cfg.variant);
        let lpe = self.view.laplacian_pe();
        let k = cfg.pe_k as usize;
        let pe_rows: Mat = (0..G)
            .map(|g| {
                (0..k)
                    .map(|c| f64::from(lpe.get(g * k + c).unwrap()))
                    .collect()
            })
            .collect();
        let spatial_pe = self.lin("decoder.pe_proj", &pe_rows);
        let lsym = self.values("buffers.lsym");
        // x[t][g]
        let mut x: Vec<Mat> = ins
            .iter()
            .enumerate()
            .map(|(t, f)| {
                let inp: Mat = f
                    .iter()
                    .map(|j| j.iter().map(|&v| f64::from(v)).collect())
                    .collect();
                let mut e = self.lin("decoder.joint_in", &inp);
                let pe = self.pe(t);
                for (g, r) in e.iter_mut().enumerate() {
                    for c in 0..self.d {
                        r[c] += spatial_pe[g][c] + pe[c];
                    }
                }
                e
            })
            .collect();
        for l in 0..cfg.decoder_layers {
            let p = format!("decoder.layers.{l}");
            // Spatial, per frame.
            for xt in x.iter_mut() {
                let gsa = sa.then(|| {
                    let b = self.values(&format!("{p}.spatial.bias"));
                    self.attn(&format!("{p}.spatial.attn"), xt, xt, &|h, i, j| {
                        Some(b[(h * G + i) * G + j])
                    })
                });
                let gcn = sg.then(|| {
                    let z: Mat = (0..G)
                        .map(|i| {
                            (0..self.d)
                                .map(|c| (0..G).map(|j| lsym[i * G + j] * xt[j][c]).sum())
                                .collect()
                        })
                        .collect();
                    Self::sigmoid(self.lin(&format!("{p}.spatial.gcn"), &z))
                });
                let f = self.fuse(&format!("{p}.spatial"), xt, gsa, gcn);
                *xt = self.add_ln(&format!("{p}.norm_s"), xt, &f);
            }
            // Temporal, per joint.
            for g in 0..G {
                let y: Mat = (0..tn).map(|t| x[t][g].clone()).collect();
                let gsa = ta.then(|| {
                    let b = self.values(&format!("{p}.temporal.bias"));
                    let off = b.len() / self.heads;
                    self.attn(&format!("{p}.temporal.attn"), &y, &y, &|h, i, j| {
                        causal(i, j).then(|| b[h * off + (i - j).min(off - 1)])
                    })
                });
                let gcn = tg.then(|| {
                    let z: Mat = (0..tn)
                        .map(|t| {
                            (0..self.d)
                                .map(|c| y[t][c] - 0.5 * if t > 0 { y[t - 1][c] } else { 0.0 })
                                .collect()
                        })
                        .collect();
                    Self::sigmoid(self.lin(&format!("{p}.temporal.gcn"), &z))
                });
                let f = self.fuse(&format!("{p}.temporal"), &y, gsa, gcn);
                let y = self.add_ln(&format!("{p}.norm_t"), &y, &f);
                for t in 0..tn {
                    x[t][g] = y[t].clone();
                }
            }
            for xt in x.iter_mut() {
                let c = self.attn(&format!("{p}.cross_attn"), xt, &mem, &|_, _, _| Some(0.0));
                *xt = self.add_ln(&format!("{p}.norm_c"), xt, &c);
                let f = self.ffn(&p, xt);
                *xt = self.add_ln(&format!("{p}.norm_f"), xt, &f);
            }
        }
        for xt in &x {
            joints.push(
                self.lin("decoder.joint_out", xt)
                    .into_iter()
                    .flatten()
                    .collect(),
            );
            let mean: Vec<f64> = (0..self.d)
                .map(|c| xt.iter().map(|r| r[c]).sum::<f64>() / G as f64)
                .collect();
            counters.push(self.lin("decoder.counter_out", &vec![mean])[0][0]);
        }
        (joints, counters)
    }
}

fn reference(view: &ModelView<'_>, ins: &[Frame]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let r = Reference {
        view,
        d: view.config().d_model as usize,
        heads: view.config().heads as usize,
        eps: f64::from(view.config().layer_norm_eps),
    };
    r.decode(&GLOSSES, ins)
}

/// (max abs error, mean abs error, mean |reference|) over every joint coordinate.
fn errors(dev: &[Frame], re: &[Vec<f64>]) -> (f64, f64, f64) {
    let (mut max, mut sum, mut mag, mut n) = (0f64, 0f64, 0f64, 0f64);
    for (a, b) in dev.iter().zip(re) {
        for (x, y) in a.iter().flatten().zip(b) {
            let e = (f64::from(*x) - y).abs();
            max = max.max(e);
            sum += e;
            mag += y.abs();
            n += 1.0;
        }
    }
    (max, sum / n, mag / n)
}

// ---------------------------------------------------------------- tests

/// Runs `f` on a thread with `bytes` of stack. Building and parsing model files keeps several
/// copies of the ~90 KB postcard payload on the stack in unoptimised builds, more than a test
/// thread's default 2 MiB; the decoder itself is run on a small stack in the golden test.
fn with_stack<T: Send + 'static>(bytes: usize, f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(bytes)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap()
}

const BIG: usize = 64 << 20;

#[test]
fn every_variant_matches_the_reference() {
    with_stack(BIG, every_variant_matches_the_reference_body);
}

fn every_variant_matches_the_reference_body() {
    for (k, v) in DecoderVariant::ALL.into_iter().enumerate() {
        // The full STGT attends over all frames (W = max_frames); every other variant uses a
        // window shorter than the sequence, so the ring buffer wraps.
        let mut s = spec(v);
        if v != DecoderVariant::StGsaGcn {
            s.window = 3;
        }
        let bytes = calibrated(&s, 11 + k as u64);
        let view = ModelView::parse(&bytes).unwrap();
        let ins = inputs(&view, s.max_frames, 5);
        let (rj, rc) = reference(&view, &ins);

        let (cj, cc) = device(&view, true, &ins);
        let (cmax, _, mag) = errors(&cj, &rj);
        let cce = cc
            .iter()
            .zip(&rc)
            .map(|(a, b)| (f64::from(*a) - b).abs())
            .fold(0.0, f64::max);
        assert!(
            cmax < CALIB_TOL && cce < CALIB_TOL,
            "{v:?} calibration path: joints {cmax}, counter {cce}"
        );
        assert!(mag > 0.1, "{v:?}: outputs are not trivially small ({mag})");

        let (qj, qc) = device(&view, false, &ins);
        let (qmax, qmean, mag) = errors(&qj, &rj);
        let qce = qc
            .iter()
            .zip(&rc)
            .map(|(a, b)| (f64::from(*a) - b).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{:>10} W={}: f32 max {cmax:.2e}; int8 max {qmax:.4} mean {qmean:.4} (|y| {mag:.3}), counter {qce:.4}",
            v.name(),
            s.window
        );
        assert!(
            qmean / mag < QUANT_REL_TOL,
            "{v:?} quantized: mean error {qmean} vs magnitude {mag}"
        );
        assert!(
            qce < QUANT_COUNTER_TOL,
            "{v:?} quantized counter error {qce}"
        );
    }
}

#[test]
fn a_short_window_differs_from_full_attention() {
    with_stack(BIG, a_short_window_differs_from_full_attention_body);
}

fn a_short_window_differs_from_full_attention_body() {
    // Same weights, W = 3 vs W = 8: frames beyond the third must change (the ring forgets).
    let s = spec(DecoderVariant::StGsa);
    let bytes = calibrated(&s, 3);
    let mut short = ModelFile::from_view(&ModelView::parse(&bytes).unwrap());
    short.config.window = 3;
    let short = short.to_bytes().unwrap();
    let (a, b) = (
        ModelView::parse(&bytes).unwrap(),
        ModelView::parse(&short).unwrap(),
    );
    let ins = inputs(&a, s.max_frames, 5);
    let (fa, _) = device(&a, false, &ins);
    let (fb, _) = device(&b, false, &ins);
    assert_eq!(fa[..3], fb[..3], "the first W frames see the same keys");
    assert_ne!(fa[5], fb[5]);
}

#[derive(Default)]
struct Blocks(Vec<(String, usize)>);

impl Tap for Blocks {
    fn tap(&mut self, name: &str, values: &[f32]) {
        self.0.push((name.to_string(), values.len()));
    }
}

#[test]
fn free_running_is_deterministic_stops_and_keeps_unobserved_joints_at_rest() {
    with_stack(
        BIG,
        free_running_is_deterministic_stops_and_keeps_unobserved_joints_at_rest_body,
    );
}

fn free_running_is_deterministic_stops_and_keeps_unobserved_joints_at_rest_body() {
    let s = spec(DecoderVariant::StGsaGcn);
    let bytes = calibrated(&s, 21);
    let view = ModelView::parse(&bytes).unwrap();
    let plan = MemoryPlan::for_model(&view, GLOSSES.len()).unwrap();
    let run = || {
        let mut f = vec![0f32; plan.f32_words];
        let mut i = vec![0i8; plan.i8_bytes];
        let mut dec = Decoder::start(&view, &GLOSSES, &mut f, &mut i).unwrap();
        let rest = *dec.rest_frame();
        let mut frames = Vec::new();
        let mut out = [[0f32; 3]; G];
        while let Some(c) = dec.next_frame(&mut out).unwrap() {
            frames.push((out, c));
        }
        assert_eq!(dec.frames_decoded(), frames.len());
        (frames, rest)
    };
    let (a, rest) = run();
    let (b, _) = run();
    assert_eq!(
        a.len(),
        s.max_frames,
        "an untrained counter never reaches 0.97"
    );
    let bits = |v: &[(Frame, f32)]| -> Vec<u32> {
        v.iter()
            .flat_map(|(f, c)| f.iter().flatten().chain([c]).map(|x| x.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    for (f, _) in &a {
        assert_eq!(f[5], rest[5], "joint 5 is marked unobserved");
        assert_ne!(f[6], rest[6]);
    }

    // The counter ends the sequence: a counter bias of +10 passes any stop threshold at frame 1.
    let mut m = ModelFile::from_view(&view);
    for t in &mut m.tensors {
        if t.name == "decoder.counter_out.bias" {
            t.data = 10f32.to_le_bytes().to_vec();
        }
    }
    let stop = m.to_bytes().unwrap();
    let view = ModelView::parse(&stop).unwrap();
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let mut taps = Blocks::default();
    let mut dec =
        Decoder::start_with(&view, &GLOSSES, &mut f, &mut i, None, Some(&mut taps)).unwrap();
    let mut out = [[0f32; 3]; G];
    assert!(dec.next_frame(&mut out).unwrap().unwrap() > 0.97);
    assert_eq!(dec.next_frame(&mut out).unwrap(), None);
    assert_eq!(dec.frames_decoded(), 1);
    let names: Vec<&str> = taps.0.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "encoder.layers.0",
            "decoder.embed",
            "decoder.layers.0.spatial",
            "decoder.layers.0.temporal",
            "decoder.layers.0.cross",
            "decoder.layers.0",
            "decoder.layers.1.spatial",
            "decoder.layers.1.temporal",
            "decoder.layers.1.cross",
            "decoder.layers.1",
            "decoder.joint_out",
            "decoder.counter_out"
        ]
    );
    assert_eq!(taps.0[1].1, G * s.d);
}

#[test]
fn capacities_and_bad_input_are_typed_errors() {
    with_stack(BIG, capacities_and_bad_input_are_typed_errors_body);
}

fn capacities_and_bad_input_are_typed_errors_body() {
    let s = spec(DecoderVariant::GcnTGsa);
    let bytes = calibrated(&s, 31);
    let view = ModelView::parse(&bytes).unwrap();
    let plan = MemoryPlan::for_model(&view, GLOSSES.len()).unwrap();
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let short =
        |e: Result<Decoder<'_, '_>, Error>| matches!(e, Err(Error::CapacityExceeded { .. }));
    assert!(short(Decoder::start(&view, &GLOSSES, &mut f[1..], &mut i)));
    assert!(short(Decoder::start(&view, &GLOSSES, &mut f, &mut i[1..])));
    assert!(short(Decoder::start(&view, &GLOSSES, &mut [], &mut [])));
    assert!(matches!(
        Decoder::start(&view, &[1, 6], &mut f, &mut i),
        Err(Error::UnknownGloss { id: 6, vocab: 6 })
    ));
    assert!(matches!(
        Decoder::start(&view, &[], &mut f, &mut i),
        Err(Error::NoGlosses)
    ));
    assert!(matches!(
        MemoryPlan::for_model(&view, s.max_glosses + 1),
        Err(Error::CapacityExceeded { needed: 7, max: 6 })
    ));
    // The plan for more glosses is larger and serves fewer.
    let big = MemoryPlan::for_model(&view, s.max_glosses).unwrap();
    assert!(big.f32_words >= plan.f32_words && big.i8_bytes > plan.i8_bytes);
    assert!(Decoder::start(&view, &[3], &mut f, &mut i).is_ok());

    // Forced decoding past max_frames is a capacity error; NaN/∞ joints give finite output.
    let mut dec = Decoder::start(&view, &GLOSSES, &mut f, &mut i).unwrap();
    let mut bad = [[f32::NAN; 3]; G];
    bad[3] = [f32::INFINITY, f32::NEG_INFINITY, 1e30];
    let mut out = [[0f32; 3]; G];
    for _ in 0..s.max_frames {
        let c = dec.next_frame_forced(&bad, &mut out).unwrap();
        assert!(c.is_finite() && out.iter().flatten().all(|v| v.is_finite()));
    }
    assert!(matches!(
        dec.next_frame_forced(&bad, &mut out),
        Err(Error::CapacityExceeded { needed: 9, max: 8 })
    ));

    // A file still waiting for calibration (scales 0) is refused by the quantized path.
    let raw = file(&s, &floats(&s, 31), &HashMap::new());
    let raw = ModelView::parse(&raw).unwrap();
    assert!(matches!(
        Decoder::start(&raw, &GLOSSES, &mut f, &mut i),
        Err(Error::InvalidScale)
    ));

    // Missing and mis-shaped tensors name the tensor.
    let mut m = ModelFile::from_view(&view);
    m.tensors
        .retain(|t| t.name != "decoder.layers.1.spatial.gcn.bias");
    let b = m.to_bytes().unwrap();
    let e = MemoryPlan::for_model(&ModelView::parse(&b).unwrap(), 2).unwrap_err();
    assert_eq!(
        e.to_string(),
        "model file has no tensor decoder.layers.1.spatial.gcn.bias"
    );
    let mut m = ModelFile::from_view(&view);
    for t in &mut m.tensors {
        if t.name == "buffers.rest_frame" {
            t.shape = vec![3, 50];
        }
    }
    let b = m.to_bytes().unwrap();
    let e = MemoryPlan::for_model(&ModelView::parse(&b).unwrap(), 2).unwrap_err();
    assert!(
        matches!(
            e,
            Error::TensorShape {
                dim: 0,
                expected: 50,
                actual: 3,
                ..
            }
        ),
        "{e}"
    );
    let mut m = ModelFile::from_view(&view);
    for t in &mut m.tensors {
        if t.name == "buffers.rest_frame" {
            t.shape = vec![150];
        }
    }
    let b = m.to_bytes().unwrap();
    let e = MemoryPlan::for_model(&ModelView::parse(&b).unwrap(), 2).unwrap_err();
    assert_eq!(
        e.to_string(),
        "tensor buffers.rest_frame has 1 dimensions, expected 2"
    );
    assert!(
        matches!(
            e,
            Error::TensorRank {
                expected: 2,
                actual: 1,
                ..
            }
        ),
        "{e}"
    );

    // More decoder layers than the decoder binds is a capacity error before anything runs.
    let mut deep = spec(DecoderVariant::Pt);
    deep.dec = stgt_core::model::MAX_DECODER_LAYERS + 1;
    let b = file(&deep, &floats(&deep, 32), &HashMap::new());
    assert_eq!(
        MemoryPlan::for_model(&ModelView::parse(&b).unwrap(), 2),
        Err(Error::CapacityExceeded {
            needed: stgt_core::model::MAX_DECODER_LAYERS + 1,
            max: stgt_core::model::MAX_DECODER_LAYERS
        })
    );
}

#[test]
fn golden_hashes_of_free_running_output() {
    // Fixed seeds, every variant: the hash of all frames and counters. Any change to the numerics
    // (kernel, rounding, operation order) changes these; debug and release must agree.
    let files = with_stack(BIG, || {
        DecoderVariant::ALL
            .into_iter()
            .enumerate()
            .map(|(k, v)| {
                let mut s = spec(v);
                s.window = 5;
                calibrated(&s, 40 + k as u64)
            })
            .collect::<Vec<_>>()
    });
    let mut hashes = String::new();
    for (v, bytes) in DecoderVariant::ALL.into_iter().zip(files) {
        // Parsing and decoding on a bounded stack (the view itself is ~74 KB of it).
        let h = with_stack(DECODE_STACK, move || {
            let view = ModelView::parse(&bytes).unwrap();
            let plan = MemoryPlan::for_model(&view, GLOSSES.len()).unwrap();
            let mut f = vec![0f32; plan.f32_words];
            let mut i = vec![0i8; plan.i8_bytes];
            let mut dec = Decoder::start(&view, &GLOSSES, &mut f, &mut i).unwrap();
            let mut h = golden::Fnv1a::default();
            let mut out = [[0f32; 3]; G];
            while let Some(c) = dec.next_frame(&mut out).unwrap() {
                h.f32s(out.iter().flatten().copied());
                h.f32s([c]);
            }
            h.finish()
        });
        writeln!(hashes, "{} output {h:016x}", v.name()).unwrap();
    }
    golden::check("decoder_reference.txt", &hashes);
}

/// Stack for parsing a model and decoding, in debug and release: unoptimised, `ModelView::parse`
/// alone needs more than 1 MiB; 4 MiB leaves room.
const DECODE_STACK: usize = 4 << 20;

#[test]
fn memory_plan_of_the_default_config() {
    with_stack(BIG, memory_plan_of_the_default_config_body);
}

fn memory_plan_of_the_default_config_body() {
    // d 64, 4 heads, 2 + 2 layers, FFN 256, 8 PE vectors, 32 glosses, 400 frames (W = 400).
    let s = Spec {
        variant: DecoderVariant::StGsaGcn,
        d: 64,
        heads: 4,
        ffn: 256,
        enc: 2,
        dec: 2,
        pe_k: 8,
        vocab: 40,
        max_glosses: 32,
        max_frames: 400,
        window: 400,
        offsets: 256,
    };
    let bytes = file(&s, &floats(&s, 1), &HashMap::new());
    let view = ModelView::parse(&bytes).unwrap();
    let plan = MemoryPlan::for_model(&view, 32).unwrap();
    // f32: spatial PE 50·64 + temporal-GCN inputs 2·50·64 + 7 work areas 50·64 + FFN 50·256
    //      + logits max(32, 50, 400) + staging max(150, 50·8) + a row 64 + LayerNorm γβ 128
    //      + per-token input scales max(32, 50).
    let f32_words = 3200 + 6400 + 7 * 3200 + 12800 + 400 + 400 + 64 + 128 + 50;
    // i8: keys and values of cross-attention 2·32·64, temporal rings 2·50·400·64 and a per-frame
    //     bank 50·64, then quantised inputs max(50·64, 50·256, 400), one query 64, one row 400,
    //     and the PE divisors, 32 f64.
    let i8_bytes = 2 * (2 * 32 * 64 + 2 * 50 * 400 * 64 + 50 * 64) + 12800 + 64 + 400 + 32 * 8;
    assert_eq!(
        plan,
        MemoryPlan {
            f32_words,
            i8_bytes
        }
    );
    eprintln!(
        "default config: {plan:?}, calibration {:?}",
        MemoryPlan::for_calibration(&view, 32).unwrap()
    );
}
