//! The model's tensors resolved once, when a decoder starts (or its memory is planned): every
//! Linear, LayerNorm, attention and buffer a decoding step reads is looked up here by the name,
//! dtype and shape the network's table gives for the config ([`super::schema`]), and kept as a
//! borrowed view of the file.
//! After binding nothing looks a tensor up: decoding steps index these views, and no per-frame
//! path can find a tensor missing or mis-shaped.
//!
//! Storage is fixed: the decoder layers go into a [`heapless::Vec`] of [`MAX_DECODER_LAYERS`]
//! (a model with more is an [`Error::CapacityExceeded`] before anything runs). Encoder layers run
//! only while the decoder starts; they are checked with the rest and bound again one at a time as
//! they run, so they take no storage.

use stgt_weights::{DType, F32Le, ModelView, TensorView, heapless};

use super::Dims;
use super::name::{Leaf, Part, TensorName};
use super::schema::{
    AttentionSpec, CrossFfnSpec, EncoderLayerSpec, F32Spec, FrameLayerSpec, JointLayerSpec,
    LinearSpec, NormSpec, SubLayerSpec,
};
use crate::Error;
use crate::quant::{QMatrix, Scales};

/// Most decoder layers a decoder binds (the paper's configuration has 4).
pub const MAX_DECODER_LAYERS: usize = 8;

/// The tensor `name`, with its dtype and shape checked.
fn tensor<'m>(
    m: &ModelView<'m>,
    name: TensorName,
    dtype: DType,
    shape: &[usize],
) -> Result<TensorView<'m>, Error> {
    let t = name
        .text()
        .and_then(|text| m.tensor(&text))
        .ok_or(Error::MissingTensor(name))?;
    if t.dtype() != dtype {
        return Err(Error::TensorDType(name));
    }
    if t.shape().len() != shape.len() {
        return Err(Error::TensorRank {
            name,
            expected: rank(shape.len()),
            actual: rank(t.shape().len()),
        });
    }
    for (dim, (&a, &e)) in (0u8..).zip(t.shape().iter().zip(shape)) {
        let a = usize::try_from(a).unwrap_or(usize::MAX);
        if a != e {
            return Err(Error::TensorShape {
                name,
                dim,
                expected: e,
                actual: a,
            });
        }
    }
    Ok(t)
}

/// A rank as the error reports it (the file's ranks are 1 to 4).
fn rank(n: usize) -> u8 {
    u8::try_from(n).unwrap_or(u8::MAX)
}

/// An F32 tensor's values.
fn f32s<'m>(m: &ModelView<'m>, name: TensorName, shape: &[usize]) -> Result<F32Le<'m>, Error> {
    tensor(m, name, DType::F32, shape)?
        .f32s()
        .ok_or(Error::TensorDType(name))
}

/// The values of the F32 tensor `spec`.
fn f32_tensor<'m>(m: &ModelView<'m>, spec: &F32Spec) -> Result<F32Le<'m>, Error> {
    f32s(m, spec.name, spec.shape.dims())
}

/// `u8` layer index of a scope (layer counts are far below 256: `MAX_LAYERS` of the file).
fn layer_index(i: usize) -> Result<u8, Error> {
    u8::try_from(i).map_err(|_| Error::CapacityExceeded {
        needed: i,
        max: usize::from(u8::MAX),
    })
}

/// A Linear `y = W x + b`: the int8 weight `[out × in]` with its per-channel scales and the static
/// scale of its input, and the bias if the layer has one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Linear<'m> {
    /// The weight tensor's name: the observer's key for this product's input.
    pub name: &'m str,
    pub w: QMatrix<'m, u8>,
    pub input_scale: f32,
    /// Whether the file asks for the second int8 pass over the input's rounding residual
    /// (`<module>.refine_scale`, F32 [1], validated; the pass derives each row's residual scale
    /// from the row's own scale, `ops::refine_product`).
    pub refine: bool,
    pub bias: Option<F32Le<'m>>,
}

impl<'m> Linear<'m> {
    /// `<module>.weight` as `I8 [out, inp]` and, if `bias`, `<module>.bias` as `F32 [out]`.
    fn bind(m: &ModelView<'m>, spec: &LinearSpec) -> Result<Self, Error> {
        let &LinearSpec {
            module,
            out,
            inp,
            bias,
        } = spec;
        let w = tensor(m, module.leaf(Leaf::Weight), DType::I8, &[out, inp])?;
        let bias = if bias {
            Some(f32s(m, module.leaf(Leaf::Bias), &[out])?)
        } else {
            None
        };
        let refine = module.leaf(Leaf::RefineScale);
        let refine_present = refine.text().and_then(|t| m.tensor(&t)).is_some();
        if refine_present {
            // Shape `[1]` is checked, so the value is there.
            let s = f32s(m, refine, &[1])?.get(0).unwrap_or(0.0);
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::InvalidScale);
            }
        }
        Ok(Linear {
            name: w.name(),
            w: QMatrix::new(w.data(), Scales::PerChannelLe(w.scales()), out, inp)?,
            input_scale: w.input_scale(),
            refine: refine_present,
            bias,
        })
    }
}

/// A LayerNorm's `γ` (`.weight`) and `β` (`.bias`), `d` each.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Norm<'m> {
    pub gamma: F32Le<'m>,
    pub beta: F32Le<'m>,
}

impl<'m> Norm<'m> {
    fn bind(m: &ModelView<'m>, spec: &NormSpec) -> Result<Self, Error> {
        let &NormSpec { module, d } = spec;
        Ok(Norm {
            gamma: f32s(m, module.leaf(Leaf::Weight), &[d])?,
            beta: f32s(m, module.leaf(Leaf::Bias), &[d])?,
        })
    }
}

/// Static activation scales of one attention (`<module>.{q,k,v}_scale`). Its `p_scale` is bound
/// for its shape only: the int8 path quantises probabilities on a fixed grid of their numerators
/// (`ops::Bank::attend`), and the file keeps the calibrated value for the format's sake.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AttnScales {
    /// Fallback for a query row with no finite maximum; rows are quantised on their own scale.
    pub q: f32,
    pub k: f32,
    pub v: f32,
}

/// Multi-head attention `<module>.{q,k,v,o}` with its four activation scales.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Attention<'m> {
    pub q: Linear<'m>,
    pub k: Linear<'m>,
    pub v: Linear<'m>,
    pub o: Linear<'m>,
    pub scales: AttnScales,
    /// The module, whose scale tensors name the observer's keys for keys, values, queries and
    /// probabilities.
    pub name: TensorName,
}

impl<'m> Attention<'m> {
    fn bind(m: &ModelView<'m>, spec: &AttentionSpec) -> Result<Self, Error> {
        let module = spec.module;
        let lin = |p| Linear::bind(m, &spec.linear(p));
        let (q, k, v, o) = (lin(Part::Q)?, lin(Part::K)?, lin(Part::V)?, lin(Part::O)?);
        // Shape `[1]` is checked, so the value is there.
        let scale = |l| f32s(m, module.leaf(l), &[1]).map(|s| s.get(0).unwrap_or(0.0));
        scale(Leaf::PScale)?;
        Ok(Attention {
            q,
            k,
            v,
            o,
            scales: AttnScales {
                q: scale(Leaf::QScale)?,
                k: scale(Leaf::KScale)?,
                v: scale(Leaf::VScale)?,
            },
            name: module,
        })
    }
}

/// The gated fusion of eq. 9–10: `<module>.w1` (with bias), `.w2`, `.w3` (without).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gate<'m> {
    pub w1: Linear<'m>,
    pub w2: Linear<'m>,
    pub w3: Linear<'m>,
}

/// One spatial or temporal sub-layer of a joint-token block: graph self-attention ‖ GCN, fused
/// by a gate when both branches exist, then residual + LayerNorm. At least one branch exists.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SubLayer<'m> {
    pub attn: Option<Attention<'m>>,
    /// The attention's learnable logit bias: `[heads, G, G]` spatial, `[heads, max_offset]`
    /// temporal; empty without attention.
    pub bias: F32Le<'m>,
    pub gcn: Option<Linear<'m>>,
    pub gate: Option<Gate<'m>>,
    pub norm: Norm<'m>,
    /// The sub-layer's block output, for taps.
    pub name: TensorName,
}

/// Cross-attention over the encoder memory and the FFN, each followed by residual + LayerNorm:
/// the end of every decoder block.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CrossFfn<'m> {
    pub cross: Attention<'m>,
    pub norm_cross: Norm<'m>,
    pub fc1: Linear<'m>,
    pub fc2: Linear<'m>,
    pub norm_ffn: Norm<'m>,
    /// Block outputs for taps: the cross-attention sub-layer's and the whole layer's.
    pub cross_out: TensorName,
    pub layer: TensorName,
}

impl<'m> CrossFfn<'m> {
    fn bind(m: &ModelView<'m>, spec: &CrossFfnSpec) -> Result<Self, Error> {
        Ok(CrossFfn {
            cross: Attention::bind(m, &spec.cross)?,
            norm_cross: Norm::bind(m, &spec.norm_cross)?,
            fc1: Linear::bind(m, &spec.fc1)?,
            fc2: Linear::bind(m, &spec.fc2)?,
            norm_ffn: Norm::bind(m, &spec.norm_ffn)?,
            cross_out: spec.cross_out,
            layer: spec.layer,
        })
    }
}

/// One encoder block: self-attention and FFN, post-LN.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EncoderLayer<'m> {
    pub attn: Attention<'m>,
    pub norm1: Norm<'m>,
    pub fc1: Linear<'m>,
    pub fc2: Linear<'m>,
    pub norm2: Norm<'m>,
    /// The block output, for taps.
    pub name: TensorName,
}

impl<'m> EncoderLayer<'m> {
    /// Encoder block `i`.
    pub fn bind(m: &ModelView<'m>, dims: &Dims, i: usize) -> Result<Self, Error> {
        let spec: EncoderLayerSpec = dims.network(0).encoder_layer(layer_index(i)?);
        Ok(EncoderLayer {
            attn: Attention::bind(m, &spec.attn)?,
            norm1: Norm::bind(m, &spec.norm1)?,
            fc1: Linear::bind(m, &spec.fc1)?,
            fc2: Linear::bind(m, &spec.fc2)?,
            norm2: Norm::bind(m, &spec.norm2)?,
            name: spec.name,
        })
    }
}

/// One block of the frame-token `pt` decoder: causal self-attention, then cross-attention and FFN.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameLayer<'m> {
    pub attn: Attention<'m>,
    pub norm1: Norm<'m>,
    pub rest: CrossFfn<'m>,
}

/// One block of a joint-token decoder: spatial, temporal, then cross-attention and FFN.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointLayer<'m> {
    pub spatial: SubLayer<'m>,
    pub temporal: SubLayer<'m>,
    pub rest: CrossFfn<'m>,
}

/// The gloss embedding table `[vocab, d]`: f32, or int8 with one scale per gloss.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Embed<'m> {
    F32(F32Le<'m>),
    I8 { data: &'m [u8], scales: F32Le<'m> },
}

/// The tensors around the decoder's blocks: the gloss embedding, the rest frame and the heads.
#[derive(Debug)]
pub(crate) struct Weights<'m> {
    pub embed: Embed<'m>,
    /// `buffers.rest_frame`, `G × 3`.
    pub rest_frame: F32Le<'m>,
    /// `buffers.joint_observed`, `G` (absent: every joint observed).
    pub observed: Option<F32Le<'m>>,
    pub joint_out: Linear<'m>,
    pub counter_out: Linear<'m>,
}

impl<'m> Weights<'m> {
    /// Binds these tensors and checks the encoder's (names, dtypes, shapes).
    pub fn bind(m: &ModelView<'m>, dims: &Dims) -> Result<Self, Error> {
        let net = dims.network(0);
        let embed_name = TensorName::EMBEDDING;
        let embed_shape = net.embedding();
        let embed = match tensor(m, embed_name, DType::F32, embed_shape.dims()) {
            Ok(t) => Embed::F32(t.f32s().ok_or(Error::TensorDType(embed_name))?),
            Err(_) => {
                let t = tensor(m, embed_name, DType::I8, embed_shape.dims())?;
                Embed::I8 {
                    data: t.data(),
                    scales: t.scales(),
                }
            }
        };
        for i in 0..dims.enc_layers {
            EncoderLayer::bind(m, dims, i)?;
        }
        let rest_frame = f32_tensor(m, &net.rest_frame())?;
        let observed = net.joint_observed();
        let observed = match observed.name.text().and_then(|t| m.tensor(&t)) {
            Some(_) => Some(f32_tensor(m, &observed)?),
            None => None,
        };
        let joint_out = Linear::bind(m, &net.joint_out())?;
        let counter_out = Linear::bind(m, &net.counter_out())?;
        Ok(Weights {
            embed,
            rest_frame,
            observed,
            joint_out,
            counter_out,
        })
    }
}

/// The joint-token decoder's input side: token embedding, spatial PE and graph buffers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointInput<'m> {
    /// `decoder.joint_in`: one joint's `(x, y, z)` → `d`.
    pub joint_in: Linear<'m>,
    /// `decoder.pe_proj`: the Laplacian PE of a joint → `d`, no bias.
    pub pe_proj: Linear<'m>,
    /// The model's spatial Laplacian PE, `G × pe_k`.
    pub laplacian_pe: F32Le<'m>,
    /// `buffers.lsym`, `G × G` (empty without a spatial GCN).
    pub lsym: F32Le<'m>,
    /// Length of the temporal offset bias (`max_offset`); 0 without T-GSA.
    pub offsets: usize,
}

impl<'m> JointInput<'m> {
    fn bind(m: &ModelView<'m>, dims: &Dims) -> Result<Self, Error> {
        let net = dims.network(0);
        let joint_in = Linear::bind(m, &net.joint_in())?;
        let pe_proj = Linear::bind(m, &net.pe_proj())?;
        let lsym = if dims.s_gcn {
            f32_tensor(m, &net.lsym())?
        } else {
            F32Le::default()
        };
        // The offset-bias length (`max_offset`) is read from layer 0 and must agree everywhere.
        let mut offsets = 0;
        if let (Some(bias), true) = (net.joint_layer(0).temporal.bias, dims.dec_layers > 0) {
            let name = bias.name;
            let t = name
                .text()
                .and_then(|text| m.tensor(&text))
                .ok_or(Error::MissingTensor(name))?;
            offsets = match t.shape() {
                [_, w] => usize::try_from(*w).unwrap_or(0),
                s => {
                    return Err(Error::TensorRank {
                        name,
                        expected: 2,
                        actual: rank(s.len()),
                    });
                }
            };
        }
        Ok(JointInput {
            joint_in,
            pe_proj,
            laplacian_pe: m.laplacian_pe(),
            lsym,
            offsets,
        })
    }
}

impl<'m> FrameLayer<'m> {
    /// Decoder block `i` of `pt`.
    fn bind(m: &ModelView<'m>, dims: &Dims, i: usize) -> Result<Self, Error> {
        let spec: FrameLayerSpec = dims.network(0).frame_layer(layer_index(i)?);
        Ok(FrameLayer {
            attn: Attention::bind(m, &spec.attn)?,
            norm1: Norm::bind(m, &spec.norm1)?,
            rest: CrossFfn::bind(m, &spec.rest)?,
        })
    }
}

impl<'m> JointLayer<'m> {
    /// Decoder block `i` of a joint-token variant; `offsets` is the temporal bias length.
    fn bind(m: &ModelView<'m>, dims: &Dims, offsets: usize, i: usize) -> Result<Self, Error> {
        let spec: JointLayerSpec = dims.network(offsets).joint_layer(layer_index(i)?);
        let sub = |s: &SubLayerSpec| {
            Ok::<_, Error>(SubLayer {
                attn: match &s.attn {
                    Some(a) => Some(Attention::bind(m, a)?),
                    None => None,
                },
                bias: match &s.bias {
                    Some(b) => f32_tensor(m, b)?,
                    None => F32Le::default(),
                },
                gcn: match &s.gcn {
                    Some(g) => Some(Linear::bind(m, g)?),
                    None => None,
                },
                gate: match &s.gate {
                    Some(g) => Some(Gate {
                        w1: Linear::bind(m, &g.linear(Part::W1))?,
                        w2: Linear::bind(m, &g.linear(Part::W2))?,
                        w3: Linear::bind(m, &g.linear(Part::W3))?,
                    }),
                    None => None,
                },
                norm: Norm::bind(m, &s.norm)?,
                name: s.name,
            })
        };
        Ok(JointLayer {
            spatial: sub(&spec.spatial)?,
            temporal: sub(&spec.temporal)?,
            rest: CrossFfn::bind(m, &spec.rest)?,
        })
    }
}

/// The decoder's blocks, by variant, with the layers that feed them.
#[derive(Debug)]
// One per decoder, held in place; without a heap the smaller variant cannot be boxed.
#[allow(clippy::large_enum_variant)]
// A one-byte tag first, `Unbound` = 0: an unbound storage is all zero (`.bss` in a `static`).
#[repr(u8)]
pub(crate) enum Blocks<'m> {
    /// Nothing bound yet (a fresh `DecoderStorage`).
    Unbound,
    /// `pt`: `decoder.frame_in` (`3·G → d`) and the frame-token blocks.
    Frame {
        frame_in: Linear<'m>,
        layers: heapless::Vec<FrameLayer<'m>, MAX_DECODER_LAYERS>,
    },
    /// Every joint-token variant.
    Joint {
        input: JointInput<'m>,
        layers: heapless::Vec<JointLayer<'m>, MAX_DECODER_LAYERS>,
    },
}

/// [`Error::CapacityExceeded`] for a model with more decoder layers than a decoder binds.
fn check_layer_count(dims: &Dims) -> Result<(), Error> {
    if dims.dec_layers > MAX_DECODER_LAYERS {
        return Err(Error::CapacityExceeded {
            needed: dims.dec_layers,
            max: MAX_DECODER_LAYERS,
        });
    }
    Ok(())
}

impl<'m> Blocks<'m> {
    /// Binds the variant's input layers in place; no blocks yet ([`Blocks::bind_layers`] adds
    /// them). Only the small inputs are values here: the layer storage is written where it is.
    pub fn bind_inputs(&mut self, m: &ModelView<'m>, dims: &Dims) -> Result<(), Error> {
        check_layer_count(dims)?;
        if dims.joint {
            let bound = JointInput::bind(m, dims)?;
            match self {
                Blocks::Joint { input, layers } => {
                    *input = bound;
                    layers.clear();
                }
                _ => {
                    *self = Blocks::Joint {
                        input: bound,
                        layers: heapless::Vec::new(),
                    }
                }
            }
        } else {
            let bound = Linear::bind(m, &dims.network(0).frame_in())?;
            match self {
                Blocks::Frame { frame_in, layers } => {
                    *frame_in = bound;
                    layers.clear();
                }
                _ => {
                    *self = Blocks::Frame {
                        frame_in: bound,
                        layers: heapless::Vec::new(),
                    }
                }
            }
        }
        Ok(())
    }

    /// Binds every decoder block, one at a time into the storage already in place (a decoder's
    /// blocks are the largest thing it holds; they are never moved as a whole).
    pub fn bind_layers(&mut self, m: &ModelView<'m>, dims: &Dims) -> Result<(), Error> {
        let full = || Error::CapacityExceeded {
            needed: dims.dec_layers,
            max: MAX_DECODER_LAYERS,
        };
        match self {
            Blocks::Unbound => {}
            Blocks::Frame { layers, .. } => {
                layers.clear();
                for i in 0..dims.dec_layers {
                    layers
                        .push(FrameLayer::bind(m, dims, i)?)
                        .map_err(|_| full())?;
                }
            }
            Blocks::Joint { input, layers } => {
                layers.clear();
                for i in 0..dims.dec_layers {
                    let layer = JointLayer::bind(m, dims, input.offsets, i)?;
                    layers.push(layer).map_err(|_| full())?;
                }
            }
        }
        Ok(())
    }

    /// Checks what [`Blocks::inputs`] and [`Blocks::bind_layers`] would bind, keeping nothing.
    pub fn check(m: &ModelView<'m>, dims: &Dims) -> Result<(), Error> {
        check_layer_count(dims)?;
        if dims.joint {
            let input = JointInput::bind(m, dims)?;
            for i in 0..dims.dec_layers {
                JointLayer::bind(m, dims, input.offsets, i)?;
            }
        } else {
            Linear::bind(m, &dims.network(0).frame_in())?;
            for i in 0..dims.dec_layers {
                FrameLayer::bind(m, dims, i)?;
            }
        }
        Ok(())
    }
}
