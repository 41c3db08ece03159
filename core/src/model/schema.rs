//! The network's tensors for a config: every name, dtype and shape, in one table.
//!
//! The decoder binds through these specs ([`super::bind`]), the host's converter writes the int8
//! file from them, the candle model and the PyTorch trainer are checked against them
//! (`host-tools schema --config C --json` exports the table), so no side keeps its own list of
//! names. A spec is a small `Copy` value built on demand from [`Network`]: nothing is stored.
//!
//! Two lists come out of one walk ([`Network::tensors`]): the float checkpoint's parameters and
//! buffers ([`Tensor::checkpoint`]), and the int8 device file's tensors, which are those and the
//! calibrated activation scales ([`Presence`]).

use stgt_weights::{DType, DecoderVariant, ModelView};

use super::Dims;
use super::name::{Leaf, Part, Scope, TensorName};
use crate::Error;
use crate::graph::JOINTS;

/// The sizes that decide a network's tensors, from a model file's config or a training config.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Network {
    /// Decoder variant (its branches decide the sub-layers' tensors).
    pub variant: DecoderVariant,
    /// Model width `d`.
    pub d: usize,
    /// Attention heads.
    pub heads: usize,
    /// Feed-forward hidden width.
    pub ffn: usize,
    /// Encoder blocks.
    pub encoder_layers: usize,
    /// Decoder blocks.
    pub decoder_layers: usize,
    /// Glosses in the vocabulary (embedding rows).
    pub vocab: usize,
    /// Laplacian eigenvectors per joint in the spatial PE (`pe_k`).
    pub pe_k: usize,
    /// Length of T-GSA's learnable offset bias (`max_offset`); unused without T-GSA.
    pub max_offset: usize,
}

/// A tensor shape, rank 1 to 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    dims: [usize; 4],
    rank: usize,
}

impl Shape {
    /// The shape `dims` (at most 4 dimensions; more are cut to 4).
    pub fn new(dims: &[usize]) -> Self {
        let mut s = Shape {
            dims: [0; 4],
            rank: 0,
        };
        for (slot, &d) in s.dims.iter_mut().zip(dims) {
            *slot = d;
            s.rank += 1;
        }
        s
    }

    /// The dimensions, outermost first.
    pub fn dims(&self) -> &[usize] {
        self.dims.get(..self.rank).unwrap_or(&[])
    }
}

/// Where a tensor is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presence {
    /// In both the float checkpoint and the int8 file (the converter carries every checkpoint
    /// tensor over, buffers included).
    Both,
    /// In the int8 file only (a calibrated activation scale).
    Device,
    /// In the int8 file if the converter chose it (`refine_scale`: `--refine-all`).
    DeviceOptional,
}

/// One tensor of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tensor {
    /// Its name, as both files spell it.
    pub name: TensorName,
    /// Its type in the int8 file (every float checkpoint tensor is f32). The embedding is I8
    /// here; the decoder also reads an f32 one.
    pub dtype: DType,
    /// Its shape (the same in both files).
    pub shape: Shape,
    /// Which files hold it.
    pub presence: Presence,
}

impl Tensor {
    /// Whether the float checkpoint holds it.
    pub fn checkpoint(&self) -> bool {
        self.presence == Presence::Both
    }
}

/// A Linear `y = W x (+ b)`: `.weight` I8 `[out, inp]`, `.bias` F32 `[out]` if it has one, and
/// the optional `.refine_scale` F32 `[1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinearSpec {
    /// The module (`decoder.joint_out`).
    pub module: TensorName,
    /// Output width.
    pub out: usize,
    /// Input width.
    pub inp: usize,
    /// Whether it has a bias.
    pub bias: bool,
}

/// A LayerNorm: `.weight` (γ) and `.bias` (β), F32 `[d]` each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NormSpec {
    /// The module (`encoder.layers.0.norm1`).
    pub module: TensorName,
    /// Width.
    pub d: usize,
}

/// Multi-head attention: the Linears `.q`, `.k`, `.v`, `.o` (`d × d`, with bias) and the four
/// activation scales `.{q,k,v,p}_scale` (F32 `[1]`, int8 file only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AttentionSpec {
    /// The module (`decoder.layers.0.cross_attn`).
    pub module: TensorName,
    /// Width.
    pub d: usize,
}

impl AttentionSpec {
    /// The projection `part` (Q, K, V or O).
    pub fn linear(&self, part: Part) -> LinearSpec {
        LinearSpec {
            module: self.module.part(part),
            out: self.d,
            inp: self.d,
            bias: true,
        }
    }
}

/// The gated fusion of eq. 9–10: `.w1` (with bias), `.w2` and `.w3` (without), `d × d`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GateSpec {
    /// The module (`decoder.layers.0.spatial.gate`).
    pub module: TensorName,
    /// Width.
    pub d: usize,
}

impl GateSpec {
    /// `.w1`, `.w2` or `.w3`.
    pub fn linear(&self, part: Part) -> LinearSpec {
        LinearSpec {
            module: self.module.part(part),
            out: self.d,
            inp: self.d,
            bias: part == Part::W1,
        }
    }
}

/// An F32 tensor that is not part of a module above (a buffer, an attention's logit bias).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct F32Spec {
    /// Its name.
    pub name: TensorName,
    /// Its shape.
    pub shape: Shape,
}

/// One spatial or temporal sub-layer of a joint-token block: attention (with its logit bias)
/// and/or GCN, the gate when both exist, then its LayerNorm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SubLayerSpec {
    /// The sub-layer's block output (`decoder.layers.0.spatial`), for taps.
    pub name: TensorName,
    /// S-GSA or T-GSA.
    pub attn: Option<AttentionSpec>,
    /// The attention's learnable logit bias: `[heads, G, G]` spatial, `[heads, max_offset]` temporal.
    pub bias: Option<F32Spec>,
    /// The GCN branch's Linear.
    pub gcn: Option<LinearSpec>,
    /// The gate, when both branches exist.
    pub gate: Option<GateSpec>,
    /// The LayerNorm after the residual.
    pub norm: NormSpec,
}

/// Cross-attention and FFN, each followed by its LayerNorm: the end of every decoder block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CrossFfnSpec {
    /// `.cross_attn`.
    pub cross: AttentionSpec,
    /// The LayerNorm after cross-attention.
    pub norm_cross: NormSpec,
    /// `.ffn.fc1`, `d → ffn`.
    pub fc1: LinearSpec,
    /// `.ffn.fc2`, `ffn → d`.
    pub fc2: LinearSpec,
    /// The LayerNorm after the FFN.
    pub norm_ffn: NormSpec,
    /// The cross-attention sub-layer's output (`.cross`), for taps.
    pub cross_out: TensorName,
    /// The whole block's output, for taps.
    pub layer: TensorName,
}

/// One encoder block: self-attention and FFN, post-LN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncoderLayerSpec {
    /// `.self_attn`.
    pub attn: AttentionSpec,
    /// `.norm1`.
    pub norm1: NormSpec,
    /// `.ffn.fc1`.
    pub fc1: LinearSpec,
    /// `.ffn.fc2`.
    pub fc2: LinearSpec,
    /// `.norm2`.
    pub norm2: NormSpec,
    /// The block output, for taps.
    pub name: TensorName,
}

/// One block of the frame-token `pt` decoder: causal self-attention, then cross-attention and FFN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLayerSpec {
    /// `.self_attn`.
    pub attn: AttentionSpec,
    /// `.norm1`.
    pub norm1: NormSpec,
    /// `.cross_attn`, `.norm2`, the FFN and `.norm3`.
    pub rest: CrossFfnSpec,
}

/// One block of a joint-token decoder: spatial, temporal, then cross-attention and FFN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointLayerSpec {
    /// `.spatial` and `.norm_s`.
    pub spatial: SubLayerSpec,
    /// `.temporal` and `.norm_t`.
    pub temporal: SubLayerSpec,
    /// `.cross_attn`, `.norm_c`, the FFN and `.norm_f`.
    pub rest: CrossFfnSpec,
}

impl Network {
    /// The network a model file holds: its config, and the two widths only its tensors say (the
    /// Laplacian PE's, which a `pt` header gives as 0, and T-GSA's offset bias).
    pub fn of_model(m: &ModelView<'_>) -> Result<Network, Error> {
        let mut net = Dims::new(m)?.network(0);
        let width = |name: TensorName, dim: usize| {
            let t = name.text().and_then(|t| m.tensor(&t));
            t.and_then(|t| t.shape().get(dim).copied())
                .map_or(0, |w| usize::try_from(w).unwrap_or(usize::MAX))
        };
        net.pe_k = width(TensorName::LAPLACIAN_PE, 1);
        if let Some(bias) = net.joint_layer(0).temporal.bias {
            net.max_offset = width(bias.name, 1);
        }
        Ok(net)
    }

    /// The gloss embedding table `[vocab, d]`.
    pub fn embedding(&self) -> Shape {
        Shape::new(&[self.vocab, self.d])
    }

    /// `buffers.rest_frame` `[G, 3]`: the decoder's input before frame 0.
    pub fn rest_frame(&self) -> F32Spec {
        F32Spec {
            name: TensorName::REST_FRAME,
            shape: Shape::new(&[JOINTS, 3]),
        }
    }

    /// `buffers.joint_observed` `[G]` (optional in the int8 file: absent, every joint observed).
    pub fn joint_observed(&self) -> F32Spec {
        F32Spec {
            name: TensorName::JOINT_OBSERVED,
            shape: Shape::new(&[JOINTS]),
        }
    }

    /// `buffers.lsym` `[G, G]`, read by the spatial GCN.
    pub fn lsym(&self) -> F32Spec {
        F32Spec {
            name: TensorName::LSYM,
            shape: Shape::new(&[JOINTS, JOINTS]),
        }
    }

    /// `buffers.laplacian_pe` `[G, pe_k]` (the int8 file also copies it into its header).
    pub fn laplacian_pe(&self) -> F32Spec {
        F32Spec {
            name: TensorName::LAPLACIAN_PE,
            shape: Shape::new(&[JOINTS, self.pe_k]),
        }
    }

    /// The spatial branches (attention, GCN); neither for `pt`.
    fn spatial(&self) -> (bool, bool) {
        self.variant
            .spatial()
            .map_or((false, false), |b| (b.attention, b.gcn))
    }

    /// The temporal branches (attention, GCN); neither for `pt`.
    fn temporal(&self) -> (bool, bool) {
        self.variant
            .temporal()
            .map_or((false, false), |b| (b.attention, b.gcn))
    }

    fn linear(&self, module: TensorName, out: usize, inp: usize, bias: bool) -> LinearSpec {
        LinearSpec {
            module,
            out,
            inp,
            bias,
        }
    }

    fn norm(&self, module: TensorName) -> NormSpec {
        NormSpec { module, d: self.d }
    }

    fn attention(&self, module: TensorName) -> AttentionSpec {
        AttentionSpec { module, d: self.d }
    }

    /// `decoder.joint_out`: `d` → a joint's `(x, y, z)`, or a whole frame's for `pt`.
    pub fn joint_out(&self) -> LinearSpec {
        let out = if self.variant.joint_tokens() {
            3
        } else {
            3 * JOINTS
        };
        self.linear(TensorName::top("decoder.joint_out"), out, self.d, true)
    }

    /// `decoder.counter_out`: `d` → the progress counter.
    pub fn counter_out(&self) -> LinearSpec {
        self.linear(TensorName::top("decoder.counter_out"), 1, self.d, true)
    }

    /// `decoder.frame_in` of `pt`: a frame's `3·G` coordinates → `d`.
    pub fn frame_in(&self) -> LinearSpec {
        self.linear(
            TensorName::top("decoder.frame_in"),
            self.d,
            3 * JOINTS,
            true,
        )
    }

    /// `decoder.joint_in` of a joint-token variant: a joint's `(x, y, z)` → `d`.
    pub fn joint_in(&self) -> LinearSpec {
        self.linear(TensorName::top("decoder.joint_in"), self.d, 3, true)
    }

    /// `decoder.pe_proj`: a joint's Laplacian PE → `d`, no bias.
    pub fn pe_proj(&self) -> LinearSpec {
        self.linear(TensorName::top("decoder.pe_proj"), self.d, self.pe_k, false)
    }

    /// Encoder block `i`.
    pub fn encoder_layer(&self, i: u8) -> EncoderLayerSpec {
        let n = |module| TensorName::in_layer(Scope::Encoder(i), module);
        EncoderLayerSpec {
            attn: self.attention(n(".self_attn")),
            norm1: self.norm(n(".norm1")),
            fc1: self.linear(n(".ffn.fc1"), self.ffn, self.d, true),
            fc2: self.linear(n(".ffn.fc2"), self.d, self.ffn, true),
            norm2: self.norm(n(".norm2")),
            name: n(""),
        }
    }

    fn cross_ffn(&self, at: Scope, norms: [&'static str; 2]) -> CrossFfnSpec {
        let n = |module| TensorName::in_layer(at, module);
        CrossFfnSpec {
            cross: self.attention(n(".cross_attn")),
            norm_cross: self.norm(n(norms[0])),
            fc1: self.linear(n(".ffn.fc1"), self.ffn, self.d, true),
            fc2: self.linear(n(".ffn.fc2"), self.d, self.ffn, true),
            norm_ffn: self.norm(n(norms[1])),
            cross_out: n(".cross"),
            layer: n(""),
        }
    }

    /// Decoder block `i` of `pt`.
    pub fn frame_layer(&self, i: u8) -> FrameLayerSpec {
        let at = Scope::Decoder(i);
        FrameLayerSpec {
            attn: self.attention(TensorName::in_layer(at, ".self_attn")),
            norm1: self.norm(TensorName::in_layer(at, ".norm1")),
            rest: self.cross_ffn(at, [".norm2", ".norm3"]),
        }
    }

    /// Decoder block `i` of a joint-token variant.
    pub fn joint_layer(&self, i: u8) -> JointLayerSpec {
        let at = Scope::Decoder(i);
        let n = |module| TensorName::in_layer(at, module);
        // `s`: the sub-layer (its block output), attention, bias, GCN, gate and LayerNorm.
        let sub = |(attn, gcn): (bool, bool), s: [&'static str; 6], bias: Shape| SubLayerSpec {
            name: n(s[0]),
            attn: attn.then(|| self.attention(n(s[1]))),
            bias: attn.then_some(F32Spec {
                name: n(s[2]),
                shape: bias,
            }),
            gcn: gcn.then(|| self.linear(n(s[3]), self.d, self.d, true)),
            gate: (attn && gcn).then_some(GateSpec {
                module: n(s[4]),
                d: self.d,
            }),
            norm: self.norm(n(s[5])),
        };
        JointLayerSpec {
            spatial: sub(
                self.spatial(),
                [
                    ".spatial",
                    ".spatial.attn",
                    ".spatial.bias",
                    ".spatial.gcn",
                    ".spatial.gate",
                    ".norm_s",
                ],
                Shape::new(&[self.heads, JOINTS, JOINTS]),
            ),
            temporal: sub(
                self.temporal(),
                [
                    ".temporal",
                    ".temporal.attn",
                    ".temporal.bias",
                    ".temporal.gcn",
                    ".temporal.gate",
                    ".norm_t",
                ],
                Shape::new(&[self.heads, self.max_offset]),
            ),
            rest: self.cross_ffn(at, [".norm_c", ".norm_f"]),
        }
    }

    /// Every tensor of the network, in a fixed order (buffers, encoder, decoder input, blocks,
    /// heads), each once.
    pub fn tensors(&self, f: &mut dyn FnMut(Tensor)) {
        let joint = self.variant.joint_tokens();
        let f32 = |f: &mut dyn FnMut(Tensor), s: F32Spec| {
            f(Tensor {
                name: s.name,
                dtype: DType::F32,
                shape: s.shape,
                presence: Presence::Both,
            })
        };
        // Every variant carries both graph buffers, whether or not its blocks read them.
        f32(f, self.joint_observed());
        f32(f, self.laplacian_pe());
        f32(f, self.lsym());
        f32(f, self.rest_frame());
        f(Tensor {
            name: TensorName::EMBEDDING,
            dtype: DType::I8,
            shape: self.embedding(),
            presence: Presence::Both,
        });
        for i in layers(self.encoder_layers) {
            let l = self.encoder_layer(i);
            attention(f, &l.attn);
            norm(f, &l.norm1);
            linear(f, &l.fc1);
            linear(f, &l.fc2);
            norm(f, &l.norm2);
        }
        if joint {
            linear(f, &self.joint_in());
            linear(f, &self.pe_proj());
        } else {
            linear(f, &self.frame_in());
        }
        for i in layers(self.decoder_layers) {
            let rest = if joint {
                let l = self.joint_layer(i);
                for s in [l.spatial, l.temporal] {
                    if let Some(a) = &s.attn {
                        attention(f, a);
                    }
                    if let Some(b) = s.bias {
                        f32(f, b);
                    }
                    if let Some(g) = &s.gcn {
                        linear(f, g);
                    }
                    if let Some(g) = &s.gate {
                        for p in [Part::W1, Part::W2, Part::W3] {
                            linear(f, &g.linear(p));
                        }
                    }
                    norm(f, &s.norm);
                }
                l.rest
            } else {
                let l = self.frame_layer(i);
                attention(f, &l.attn);
                norm(f, &l.norm1);
                l.rest
            };
            attention(f, &rest.cross);
            norm(f, &rest.norm_cross);
            linear(f, &rest.fc1);
            linear(f, &rest.fc2);
            norm(f, &rest.norm_ffn);
        }
        linear(f, &self.joint_out());
        linear(f, &self.counter_out());
    }
}

/// Layer indices `0..n` as the `u8` names use (a file holds far fewer than 256 layers).
fn layers(n: usize) -> impl Iterator<Item = u8> {
    (0..=u8::MAX).take(n)
}

fn linear(f: &mut dyn FnMut(Tensor), l: &LinearSpec) {
    f(Tensor {
        name: l.module.leaf(Leaf::Weight),
        dtype: DType::I8,
        shape: Shape::new(&[l.out, l.inp]),
        presence: Presence::Both,
    });
    if l.bias {
        f(Tensor {
            name: l.module.leaf(Leaf::Bias),
            dtype: DType::F32,
            shape: Shape::new(&[l.out]),
            presence: Presence::Both,
        });
    }
    f(Tensor {
        name: l.module.leaf(Leaf::RefineScale),
        dtype: DType::F32,
        shape: Shape::new(&[1]),
        presence: Presence::DeviceOptional,
    });
}

fn norm(f: &mut dyn FnMut(Tensor), n: &NormSpec) {
    for leaf in [Leaf::Weight, Leaf::Bias] {
        f(Tensor {
            name: n.module.leaf(leaf),
            dtype: DType::F32,
            shape: Shape::new(&[n.d]),
            presence: Presence::Both,
        });
    }
}

fn attention(f: &mut dyn FnMut(Tensor), a: &AttentionSpec) {
    for p in [Part::Q, Part::K, Part::V, Part::O] {
        linear(f, &a.linear(p));
    }
    for leaf in Leaf::ATTENTION_SCALES {
        f(Tensor {
            name: a.module.leaf(leaf),
            dtype: DType::F32,
            shape: Shape::new(&[1]),
            presence: Presence::Device,
        });
    }
}
