//! The model file: config, vocabulary, skeleton topology, Laplacian PE and the tensor table.
//!
//! Contract: [`ModelView::parse`] checks the envelope and then *everything* the accessors rely on
//! (config ranges, vocabulary size and uniqueness, edge endpoints, PE length, every tensor's byte
//! length against its shape and dtype, scale counts, finiteness of every float). After that no
//! accessor can fail or panic. The view borrows the file (zero-copy: names, glosses and tensor data
//! are sub-slices of the input, which may be unaligned flash) and never allocates; f32 and i32
//! values are read with explicit `from_le_bytes`. The encoding must also be canonical (re-encoding
//! the parsed payload reproduces it), so every accepted file is exactly what the writer emits.
//!
//! The view holds its tables in `heapless::Vec`s bounded by the `MAX_*` constants, so its size is
//! fixed at compile time (tens of KiB: a firmware puts it in a `static`). The writer
//! (`ModelFile`, `std` feature) validates its own output by parsing it before returning it.
//!
//! Tensor naming is the decoder's contract (stgt-core), not this crate's; this crate guarantees the
//! table is sorted by name bytes with no duplicates, so lookups are a binary search.

use serde::{Deserialize, Serialize};

use crate::{Error, envelope};

/// File kind tag.
pub const MAGIC: [u8; 4] = envelope::MAGIC_MODEL;
/// The model format version of a plain file (see SPEC.md, "Stability").
pub const VERSION: u16 = 2;
/// The same payload sealed (signature, key id, content version: [`crate::signed`]).
pub const SEALED_VERSION: u16 = 3;
/// The versions this reader accepts.
pub const FORMAT: envelope::Format = envelope::Format {
    magic: MAGIC,
    version: VERSION,
    sealed_version: SEALED_VERSION,
};

/// Most tensors in one file.
pub const MAX_TENSORS: usize = 512;
/// Most glosses in the vocabulary (ids are `u16`).
pub const MAX_VOCAB: usize = 2048;
/// Longest gloss, in UTF-8 bytes.
pub const MAX_GLOSS_LEN: usize = 64;
/// Longest tensor name, in UTF-8 bytes.
pub const MAX_NAME_LEN: usize = 96;
/// Most skeleton edges.
pub const MAX_EDGES: usize = 256;
/// Most tensor dimensions.
pub const MAX_RANK: usize = 4;
/// Most joints.
pub const MAX_JOINTS: u8 = 64;
/// Largest model width.
pub const MAX_D_MODEL: u16 = 1024;
/// Most attention heads.
pub const MAX_HEADS: u8 = 16;
/// Most encoder (and, separately, decoder) layers.
pub const MAX_LAYERS: u8 = 12;
/// Largest feed-forward width.
pub const MAX_FFN: u16 = 8192;
/// Most glosses in one input sentence.
pub const MAX_GLOSSES: u16 = 256;
/// Most output frames.
pub const MAX_FRAMES: u16 = 2048;
/// Most Laplacian eigenvectors in the spatial PE.
pub const MAX_PE_K: u8 = 32;
/// Highest output frame rate.
pub const MAX_FPS: f32 = 120.0;

// The paper's configuration (§IV: d = 512, 8 heads, 4 + 4 layers, FFN 4d) must fit.
const _: () = assert!(512 <= MAX_D_MODEL && 8 <= MAX_HEADS && 4 <= MAX_LAYERS && 2048 <= MAX_FFN);
// Tensor budget for the paper config: a decoder block has two attentions and a cross-attention
// (q, k, v, o weights and biases each), two GCNs, two gates, an FFN and three LayerNorms, which is
// under 64 tensors; an encoder block under 32; embeddings, projections and heads under 64.
const _: () = assert!(4 * 64 + 4 * 32 + 64 <= MAX_TENSORS);
// PHOENIX-2014T's 1,066 glosses plus special tokens; ids must fit the `u16` that `gloss_id` returns.
const _: () = assert!(1066 + 8 <= MAX_VOCAB && MAX_VOCAB <= u16::MAX as usize + 1);
// The 50-joint layout (docs/DESIGN.md §3).
const _: () = assert!(50 <= MAX_JOINTS && (MAX_PE_K as usize) < MAX_JOINTS as usize);
// On-disk scalars: f32 and i32 are four little-endian bytes, i8 one.
const _: () = assert!(size_of::<f32>() == 4 && size_of::<i32>() == 4 && size_of::<i8>() == 1);
// Byte lengths are computed in `usize`; the largest element count times 4 must not need more than
// 64 bits, and on 32-bit targets the checked multiplication reports the overflow.
const _: () = assert!(size_of::<usize>() >= 4);

/// Decoder variant (docs/DESIGN.md §4; paper Table 2).
///
/// The one definition for every crate: in the model file it is the `u8` discriminant (serde's
/// declaration index, pinned by `repr`); in JSON configs (host-tools, the PyTorch trainer) it is
/// the [`name`](Self::name), which the serde renames spell the same.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DecoderVariant {
    /// Frame-level tokens: the Progressive Transformers baseline ("Transformer" in Table 2).
    #[serde(rename = "pt")]
    Pt = 0,
    /// Spatial graph self-attention, temporal GCN.
    #[serde(rename = "s-gsa+gcn")]
    SGsaGcn = 1,
    /// Spatial GCN and temporal graph self-attention.
    #[serde(rename = "gcn+t-gsa")]
    GcnTGsa = 2,
    /// Spatial and temporal graph self-attention, no GCN branches.
    #[serde(rename = "st-gsa")]
    StGsa = 3,
    /// The full STGT: S-GSA ‖ GCN and T-GSA ‖ GCN with gated fusion.
    #[serde(rename = "st-gsa+gcn")]
    StGsaGcn = 4,
}

/// The branches one sub-layer (spatial or temporal) of a joint-token decoder block has: graph
/// self-attention, GCN, or both (then gated, eq. 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Branches {
    /// S-GSA or T-GSA.
    pub attention: bool,
    /// The spatial or temporal GCN.
    pub gcn: bool,
}

impl DecoderVariant {
    /// Every variant, in on-disk order.
    pub const ALL: [Self; 5] = [
        Self::Pt,
        Self::SGsaGcn,
        Self::GcnTGsa,
        Self::StGsa,
        Self::StGsaGcn,
    ];

    /// The name used on command lines and in configs (`pt`, `s-gsa+gcn`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Pt => "pt",
            Self::SGsaGcn => "s-gsa+gcn",
            Self::GcnTGsa => "gcn+t-gsa",
            Self::StGsa => "st-gsa",
            Self::StGsaGcn => "st-gsa+gcn",
        }
    }

    /// Inverse of [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }

    /// Whether the decoder's tokens are joints (every variant but `pt`, whose tokens are frames).
    pub const fn joint_tokens(self) -> bool {
        !matches!(self, Self::Pt)
    }

    /// The branches of the spatial sub-layer (Table 2's first column); `None` for `pt`.
    pub const fn spatial(self) -> Option<Branches> {
        let (attention, gcn) = match self {
            Self::Pt => return None,
            Self::SGsaGcn | Self::StGsa => (true, false),
            Self::GcnTGsa => (false, true),
            Self::StGsaGcn => (true, true),
        };
        Some(Branches { attention, gcn })
    }

    /// The branches of the temporal sub-layer (Table 2's second column); `None` for `pt`.
    pub const fn temporal(self) -> Option<Branches> {
        let (attention, gcn) = match self {
            Self::Pt => return None,
            Self::SGsaGcn => (false, true),
            Self::GcnTGsa | Self::StGsa => (true, false),
            Self::StGsaGcn => (true, true),
        };
        Some(Branches { attention, gcn })
    }
}

/// Which spatial edge set the graph terms use (docs/DESIGN.md §3; paper eq. 1).
///
/// As [`DecoderVariant`]: the discriminant on disk, the [`name`](Self::name) in JSON configs.
/// The edges themselves are `stgt_core::graph::edges`.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GraphKind {
    /// Connectivity edges only (C).
    #[serde(rename = "c")]
    C = 0,
    /// Connectivity and motion edges (C&M).
    #[serde(rename = "c+m")]
    CM = 1,
}

impl GraphKind {
    /// Every kind, in on-disk order.
    pub const ALL: [Self; 2] = [Self::C, Self::CM];

    /// The name used on command lines (`c`, `c+m`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::C => "c",
            Self::CM => "c+m",
        }
    }

    /// Inverse of [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// Where each block applies LayerNorm.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum NormPlacement {
    /// `x + f(LN(x))`.
    Pre = 0,
    /// `LN(x + f(x))`.
    Post = 1,
}

/// Element type of a tensor's data.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DType {
    /// Two's-complement bytes; per-output-channel scales (W8A8 weights).
    I8 = 0,
    /// Little-endian i32; per-output-channel scales (biases in the accumulator domain).
    I32 = 1,
    /// Little-endian IEEE-754 f32; no scales (LayerNorm, gates, float glue).
    F32 = 2,
}

impl DType {
    /// Bytes per element.
    pub const fn size(self) -> usize {
        match self {
            Self::I8 => 1,
            Self::I32 | Self::F32 => 4,
        }
    }
}

/// Model hyper-parameters and the capacities the decoder sizes its buffers from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ModelConfig {
    /// Decoder variant.
    pub variant: DecoderVariant,
    /// Spatial edge set.
    pub graph: GraphKind,
    /// LayerNorm placement (encoder and decoder alike).
    pub norm: NormPlacement,
    /// Model width `d`; a multiple of `heads`.
    pub d_model: u16,
    /// Attention heads.
    pub heads: u8,
    /// Encoder blocks.
    pub encoder_layers: u8,
    /// Decoder blocks.
    pub decoder_layers: u8,
    /// Feed-forward hidden width.
    pub ffn_dim: u16,
    /// Number of glosses; equals the vocabulary's length.
    pub vocab_size: u16,
    /// Skeleton joints per frame (50 for the layout of docs/DESIGN.md §3); each has x, y, z.
    pub joints: u8,
    /// Laplacian eigenvectors per joint in the spatial PE; 0 for `pt`, which has no joint tokens.
    pub pe_k: u8,
    /// Longest gloss sequence the encoder accepts.
    pub max_glosses: u16,
    /// Most frames the decoder produces before it stops regardless of the counter.
    pub max_frames: u16,
    /// Temporal attention window `W` (ring buffer length); `W >= max_frames` is full causal attention.
    pub window: u16,
    /// Output frame rate in frames per second; not always whole (the bundled models run at 12.5).
    pub fps: f32,
    /// LayerNorm epsilon.
    pub layer_norm_eps: f32,
    /// The sequence ends at the first frame whose predicted counter reaches this value, in (0, 1].
    pub counter_stop: f32,
}

impl ModelConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), Error> {
        fn range(field: &'static str, value: u32, lo: u32, hi: u32) -> Result<(), Error> {
            if (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(Error::OutOfRange { field, value })
            }
        }
        let c = self;
        range("d_model", c.d_model.into(), 1, MAX_D_MODEL.into())?;
        range("heads", c.heads.into(), 1, MAX_HEADS.into())?;
        if !c.d_model.is_multiple_of(u16::from(c.heads)) {
            return Err(Error::OutOfRange {
                field: "d_model (must be a multiple of heads)",
                value: c.d_model.into(),
            });
        }
        range(
            "encoder_layers",
            c.encoder_layers.into(),
            1,
            MAX_LAYERS.into(),
        )?;
        range(
            "decoder_layers",
            c.decoder_layers.into(),
            1,
            MAX_LAYERS.into(),
        )?;
        range("ffn_dim", c.ffn_dim.into(), 1, MAX_FFN.into())?;
        range("vocab_size", c.vocab_size.into(), 1, MAX_VOCAB as u32)?;
        range("joints", c.joints.into(), 1, MAX_JOINTS.into())?;
        // A graph on n nodes has at most n - 1 non-trivial eigenvectors.
        let pe_max = u32::from(MAX_PE_K).min(u32::from(c.joints) - 1);
        range("pe_k", c.pe_k.into(), 0, pe_max)?;
        range("max_glosses", c.max_glosses.into(), 1, MAX_GLOSSES.into())?;
        range("max_frames", c.max_frames.into(), 1, MAX_FRAMES.into())?;
        range("window", c.window.into(), 1, c.max_frames.into())?;
        if !(1.0..=MAX_FPS).contains(&c.fps) {
            return Err(Error::NonFinite {
                what: "fps (must be in [1, 120])",
                index: 0,
            });
        }
        if !(c.layer_norm_eps.is_finite() && c.layer_norm_eps > 0.0) {
            return Err(Error::NonFinite {
                what: "layer_norm_eps",
                index: 0,
            });
        }
        if !(c.counter_stop > 0.0 && c.counter_stop <= 1.0) {
            return Err(Error::NonFinite {
                what: "counter_stop (must be in (0, 1])",
                index: 0,
            });
        }
        Ok(())
    }
}

/// Defines a little-endian array view over possibly unaligned bytes (one definition for each
/// 4-byte element type, so the f32 and i32 views cannot drift apart).
macro_rules! le_array {
    ($(#[$doc:meta])* $name:ident, $elem:ty) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub struct $name<'a>(&'a [u8]);

        impl<'a> $name<'a> {
            #[doc = concat!("Views `bytes` as `", stringify!($elem), "`s; `None` unless the length is a multiple of 4.")]
            pub fn new(bytes: &'a [u8]) -> Option<Self> {
                bytes.len().is_multiple_of(4).then_some(Self(bytes))
            }
            /// Number of values.
            pub fn len(&self) -> usize {
                self.0.len() / 4
            }
            /// True when there are no values.
            pub fn is_empty(&self) -> bool {
                self.0.is_empty()
            }
            /// The `i`-th value.
            pub fn get(&self, i: usize) -> Option<$elem> {
                let at = i.checked_mul(4)?;
                let b = self.0.get(at..at.checked_add(4)?)?;
                Some(<$elem>::from_le_bytes(b.try_into().ok()?))
            }
            /// Every value in order.
            pub fn iter(&self) -> impl ExactSizeIterator<Item = $elem> + 'a {
                self.0
                    .as_chunks::<4>()
                    .0
                    .iter()
                    .map(|c| <$elem>::from_le_bytes(*c))
            }
            /// The raw bytes.
            pub fn bytes(&self) -> &'a [u8] {
                self.0
            }
        }
    };
}

le_array!(
    /// A little-endian f32 array over possibly unaligned bytes.
    F32Le,
    f32
);
le_array!(
    /// A little-endian i32 array over possibly unaligned bytes.
    I32Le,
    i32
);

/// One tensor-table entry as stored (field order is the on-disk order, SPEC.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Entry<'a> {
    name: &'a str,
    dtype: DType,
    shape: heapless::Vec<u32, MAX_RANK>,
    scales: &'a [u8],
    input_scale: f32,
    data: &'a [u8],
}

/// The postcard payload (field order is the on-disk order, SPEC.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Payload<'a> {
    config: ModelConfig,
    #[serde(borrow)]
    vocab: heapless::Vec<&'a str, MAX_VOCAB>,
    edges: heapless::Vec<(u8, u8), MAX_EDGES>,
    #[serde(borrow)]
    laplacian_pe: Bytes<'a>,
    #[serde(borrow)]
    tensors: heapless::Vec<Entry<'a>, MAX_TENSORS>,
}

/// A borrowed byte string, serialised exactly as `&[u8]`, whose empty value is all zero bytes
/// (`None`, not a dangling pointer), so an empty [`ModelSlot`] in a `static` is `.bss`, not a
/// 43.5 KB image in flash.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Bytes<'a>(Option<&'a [u8]>);

impl<'a> Bytes<'a> {
    fn get(&self) -> &'a [u8] {
        self.0.unwrap_or(&[])
    }
}

impl Serialize for Bytes<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.get().serialize(s)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for Bytes<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <&'de [u8]>::deserialize(d).map(|b| Bytes(Some(b)))
    }
}

/// A validated tensor: borrowed data plus its quantisation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensorView<'a> {
    name: &'a str,
    dtype: DType,
    shape: [u32; MAX_RANK],
    rank: usize,
    scales: F32Le<'a>,
    input_scale: f32,
    data: &'a [u8],
}

impl<'a> TensorView<'a> {
    fn from_entry(e: &Entry<'a>) -> Self {
        let mut shape = [0; MAX_RANK];
        for (d, &s) in shape.iter_mut().zip(e.shape.iter()) {
            *d = s;
        }
        Self {
            name: e.name,
            dtype: e.dtype,
            shape,
            rank: e.shape.len(),
            // Validated to be a multiple of 4 at parse time.
            scales: F32Le(e.scales),
            input_scale: e.input_scale,
            data: e.data,
        }
    }
    /// The tensor's name.
    pub fn name(&self) -> &'a str {
        self.name
    }
    /// Element type.
    pub fn dtype(&self) -> DType {
        self.dtype
    }
    /// Dimensions, outermost first (row-major; dimension 0 is the output channel), 1 to 4 of them.
    pub fn shape(&self) -> &[u32] {
        self.shape.get(..self.rank).unwrap_or(&[])
    }
    /// Number of elements (the product of the shape).
    pub fn elements(&self) -> usize {
        self.data.len() / self.dtype.size()
    }
    /// Output channels: the size of dimension 0.
    pub fn out_channels(&self) -> u32 {
        self.shape[0]
    }
    /// One scale per output channel for `I8` and `I32` tensors (finite, positive): real value =
    /// stored integer × scale. Empty for `F32`.
    pub fn scales(&self) -> F32Le<'a> {
        self.scales
    }
    /// Static scale of the int8 activation this weight multiplies (finite, >= 0; 0 when the input
    /// is not quantised, e.g. embeddings and f32 tensors).
    pub fn input_scale(&self) -> f32 {
        self.input_scale
    }
    /// Raw element bytes (`I8`: two's complement, read with `b as i8`; others little-endian).
    /// May be unaligned.
    pub fn data(&self) -> &'a [u8] {
        self.data
    }
    /// The data as f32s, if this is an `F32` tensor (every value finite).
    pub fn f32s(&self) -> Option<F32Le<'a>> {
        (self.dtype == DType::F32).then_some(F32Le(self.data))
    }
    /// The data as i32s, if this is an `I32` tensor.
    pub fn i32s(&self) -> Option<I32Le<'a>> {
        (self.dtype == DType::I32).then_some(I32Le(self.data))
    }
}

// RAM budget of one view, which a firmware keeps in a `static` (measured: 43,572 bytes on
// thumbv7em-none-eabihf, 74,312 on x86-64); growing a capacity must be a conscious choice.
#[cfg(target_pointer_width = "32")]
const _: () = assert!(size_of::<ModelView<'static>>() <= 44 * 1024);
#[cfg(target_pointer_width = "64")]
const _: () = assert!(size_of::<ModelView<'static>>() <= 76 * 1024);

/// A validated, zero-copy view of a model file.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelView<'a> {
    p: Payload<'a>,
}

/// Caller storage for a [`ModelView`], so a firmware parses its model into a `static` and the
/// stack never holds the view (43.5 KB on a 32-bit core): [`ModelSlot::parse`] fills it in place,
/// tensor by tensor, and lends the view out only once it is whole and valid.
#[derive(Debug)]
pub struct ModelSlot<'a> {
    view: ModelView<'a>,
    parsed: bool,
}

impl<'a> ModelSlot<'a> {
    /// Empty (all zero apart from empty tables: `.bss` in a `static`).
    pub const fn new() -> Self {
        ModelSlot {
            view: ModelView {
                p: Payload {
                    config: ModelConfig {
                        variant: DecoderVariant::Pt,
                        graph: GraphKind::C,
                        norm: NormPlacement::Pre,
                        d_model: 0,
                        heads: 0,
                        encoder_layers: 0,
                        decoder_layers: 0,
                        ffn_dim: 0,
                        vocab_size: 0,
                        joints: 0,
                        pe_k: 0,
                        max_glosses: 0,
                        max_frames: 0,
                        window: 0,
                        fps: 0.0,
                        layer_norm_eps: 0.0,
                        counter_stop: 0.0,
                    },
                    vocab: heapless::Vec::new(),
                    edges: heapless::Vec::new(),
                    laplacian_pe: Bytes(None),
                    tensors: heapless::Vec::new(),
                },
            },
            parsed: false,
        }
    }

    /// Checks the envelope and every invariant of `bytes` (as [`ModelView::parse`], with the same
    /// errors), building the view in this slot; on error the slot is left empty.
    pub fn parse(&mut self, bytes: &'a [u8]) -> Result<&ModelView<'a>, Error> {
        self.parsed = false;
        let p = &mut self.view.p;
        let result = parse_payload(bytes, p);
        if result.is_err() {
            p.vocab.clear();
            p.edges.clear();
            p.tensors.clear();
            p.laplacian_pe = Bytes(None);
        }
        result?;
        self.parsed = true;
        Ok(&self.view)
    }

    /// The view of the last successful [`ModelSlot::parse`], if any.
    pub fn view(&self) -> Option<&ModelView<'a>> {
        self.parsed.then_some(&self.view)
    }
}

impl Default for ModelSlot<'_> {
    fn default() -> Self {
        Self::new()
    }
}

/// Opens `bytes`, deserialises its payload into `p` in place and validates it.
fn parse_payload<'a>(bytes: &'a [u8], p: &mut Payload<'a>) -> Result<(), Error> {
    let payload = envelope::open_file(bytes, &FORMAT)?.payload;
    let mut de = postcard::Deserializer::from_bytes(payload);
    serde::de::DeserializeSeed::deserialize(in_place::PayloadSeed(p), &mut de)?;
    let rest = de.finalize()?;
    if !rest.is_empty() {
        return Err(Error::TrailingBytes {
            offset: envelope::HEADER_LEN + (payload.len() - rest.len()),
            extra: rest.len(),
        });
    }
    validate(p)?;
    if !is_canonical(&*p, payload) {
        return Err(Error::Postcard(crate::Decode::NonCanonical));
    }
    Ok(())
}

/// Serde seeds that deserialise the payload into existing storage: the tables are filled entry
/// by entry, so no table is ever a value on the stack. Postcard reads a struct as a tuple of its
/// fields and a `heapless::Vec` as a length and its elements, so these read exactly the bytes the
/// derived `Deserialize` would, with the same errors (a table past its capacity is
/// `invalid_length`, as `heapless` reports it).
mod in_place {
    use core::fmt;
    use serde::de::{DeserializeSeed, Deserializer, Error as _, SeqAccess, Visitor};

    use super::Payload;

    pub(super) struct PayloadSeed<'p, 'a>(pub &'p mut Payload<'a>);

    impl<'de: 'a, 'a> DeserializeSeed<'de> for PayloadSeed<'_, 'a> {
        type Value = ();
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
            d.deserialize_tuple(5, self)
        }
    }

    impl<'de: 'a, 'a> Visitor<'de> for PayloadSeed<'_, 'a> {
        type Value = ();
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a model payload")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
            let p = self.0;
            let missing = |i| A::Error::invalid_length(i, &"the payload's five fields");
            p.config = seq.next_element()?.ok_or_else(|| missing(0))?;
            seq.next_element_seed(VecSeed(&mut p.vocab))?
                .ok_or_else(|| missing(1))?;
            seq.next_element_seed(VecSeed(&mut p.edges))?
                .ok_or_else(|| missing(2))?;
            p.laplacian_pe = seq.next_element()?.ok_or_else(|| missing(3))?;
            seq.next_element_seed(VecSeed(&mut p.tensors))?
                .ok_or_else(|| missing(4))?;
            Ok(())
        }
    }

    /// Fills a `heapless::Vec` from a serialised sequence.
    struct VecSeed<'p, T, const N: usize>(&'p mut heapless::Vec<T, N>);

    impl<'de, T: serde::Deserialize<'de>, const N: usize> DeserializeSeed<'de> for VecSeed<'_, T, N> {
        type Value = ();
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
            d.deserialize_seq(self)
        }
    }

    impl<'de, T: serde::Deserialize<'de>, const N: usize> Visitor<'de> for VecSeed<'_, T, N> {
        type Value = ();
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "a sequence of at most {N} elements")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
            self.0.clear();
            while let Some(x) = seq.next_element()? {
                if self.0.push(x).is_err() {
                    return Err(A::Error::invalid_length(N + 1, &self));
                }
            }
            Ok(())
        }
    }
}

impl<'a> ModelView<'a> {
    /// Checks the envelope and every invariant the accessors rely on. The view is returned by
    /// value (43.5 KB on a 32-bit core, on the stack while it is built): a firmware parses into
    /// a [`ModelSlot`] instead.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        let mut p = ModelSlot::new().view.p;
        parse_payload(bytes, &mut p)?;
        Ok(Self { p })
    }
    /// Hyper-parameters and capacities.
    pub fn config(&self) -> &ModelConfig {
        &self.p.config
    }
    /// Glosses; a gloss's id is its index.
    pub fn vocab(&self) -> &[&'a str] {
        &self.p.vocab
    }
    /// The gloss with id `id`.
    pub fn gloss(&self, id: u16) -> Option<&'a str> {
        self.p.vocab.get(usize::from(id)).copied()
    }
    /// The id of `gloss` (exact, case-sensitive match).
    pub fn gloss_id(&self, gloss: &str) -> Option<u16> {
        let i = self.p.vocab.iter().position(|g| *g == gloss)?;
        u16::try_from(i).ok()
    }
    /// Undirected skeleton edges `(a, b)`, both `< joints`, no self-loops or repeats.
    pub fn edges(&self) -> &[(u8, u8)] {
        &self.p.edges
    }
    /// Spatial Laplacian PE, `joints × pe_k` f32 values row-major by joint (every value finite).
    pub fn laplacian_pe(&self) -> F32Le<'a> {
        F32Le(self.p.laplacian_pe.get())
    }
    /// The PE row of one joint (`pe_k` values).
    pub fn pe_row(&self, joint: u8) -> Option<F32Le<'a>> {
        let k = usize::from(self.p.config.pe_k) * 4;
        let at = usize::from(joint).checked_mul(k)?;
        let row = self.p.laplacian_pe.get().get(at..at.checked_add(k)?)?;
        (usize::from(joint) < usize::from(self.p.config.joints)).then_some(F32Le(row))
    }
    /// The tensor called `name` (binary search: the table is sorted by name bytes).
    pub fn tensor(&self, name: &str) -> Option<TensorView<'a>> {
        let i = self
            .p
            .tensors
            .binary_search_by(|e| e.name.as_bytes().cmp(name.as_bytes()))
            .ok()?;
        self.p.tensors.get(i).map(TensorView::from_entry)
    }
    /// Every tensor, sorted by name.
    pub fn tensors(&self) -> impl ExactSizeIterator<Item = TensorView<'a>> + '_ {
        self.p.tensors.iter().map(TensorView::from_entry)
    }
}

/// A serializer output that compares against the bytes just parsed instead of storing anything.
struct Compare<'a> {
    expected: &'a [u8],
    at: usize,
}

impl postcard::ser_flavors::Flavor for Compare<'_> {
    type Output = bool;

    fn try_push(&mut self, byte: u8) -> postcard::Result<()> {
        self.try_extend(&[byte])
    }

    fn try_extend(&mut self, bytes: &[u8]) -> postcard::Result<()> {
        let end = self.at.saturating_add(bytes.len());
        if self.expected.get(self.at..end) == Some(bytes) {
            self.at = end;
            Ok(())
        } else {
            // Any error stops serialization; `is_canonical` only needs to know that it stopped.
            Err(postcard::Error::SerializeBufferFull)
        }
    }

    fn finalize(self) -> postcard::Result<bool> {
        Ok(self.at == self.expected.len())
    }
}

/// Postcard decoding accepts over-long varints; re-encoding (without allocating) and comparing
/// rejects them, so any file that parses is exactly what the writer produces for its contents.
pub(crate) fn is_canonical<T: Serialize>(p: &T, payload: &[u8]) -> bool {
    let out = Compare {
        expected: payload,
        at: 0,
    };
    postcard::serialize_with_flavor(p, out).unwrap_or(false)
}

fn check_finite(
    what: &'static str,
    index: usize,
    bytes: &[u8],
    positive: bool,
) -> Result<(), Error> {
    let ok = F32Le(bytes)
        .iter()
        .all(|v| v.is_finite() && (!positive || v > 0.0));
    if ok {
        Ok(())
    } else {
        Err(Error::NonFinite { what, index })
    }
}

fn validate(p: &Payload<'_>) -> Result<(), Error> {
    let c = &p.config;
    c.validate()?;

    if p.vocab.len() != usize::from(c.vocab_size) {
        return Err(Error::Shape {
            what: "vocabulary entries",
            index: 0,
            expected: c.vocab_size.into(),
            actual: p.vocab.len(),
        });
    }
    for (i, g) in p.vocab.iter().enumerate() {
        if g.is_empty() || g.len() > MAX_GLOSS_LEN {
            return Err(Error::Shape {
                what: "gloss bytes (1..=MAX_GLOSS_LEN)",
                index: i,
                expected: MAX_GLOSS_LEN,
                actual: g.len(),
            });
        }
        // Quadratic, but bounded by MAX_VOCAB and done once; ids are training order, so the
        // vocabulary cannot be sorted for a linear check.
        if p.vocab.iter().take(i).any(|h| h == g) {
            return Err(Error::Duplicate {
                what: "gloss",
                index: i,
            });
        }
    }

    for (i, &(a, b)) in p.edges.iter().enumerate() {
        for j in [a, b] {
            if j >= c.joints {
                return Err(Error::OutOfRange {
                    field: "edge joint (must be < joints)",
                    value: j.into(),
                });
            }
        }
        if a == b {
            return Err(Error::OutOfRange {
                field: "edge (self-loop)",
                value: a.into(),
            });
        }
        let same = |&(x, y): &(u8, u8)| (x, y) == (a, b) || (x, y) == (b, a);
        if p.edges.iter().take(i).any(same) {
            return Err(Error::Duplicate {
                what: "edge",
                index: i,
            });
        }
    }

    let pe_len = usize::from(c.joints) * usize::from(c.pe_k) * 4;
    let laplacian_pe = p.laplacian_pe.get();
    if laplacian_pe.len() != pe_len {
        return Err(Error::Shape {
            what: "laplacian_pe bytes (joints * pe_k * 4)",
            index: 0,
            expected: pe_len,
            actual: laplacian_pe.len(),
        });
    }
    check_finite("laplacian_pe", 0, laplacian_pe, false)?;

    let mut previous: Option<&str> = None;
    for (i, t) in p.tensors.iter().enumerate() {
        validate_tensor(i, t)?;
        if previous.is_some_and(|prev| prev.as_bytes() >= t.name.as_bytes()) {
            return Err(Error::Duplicate {
                what: "tensor name (table must be strictly sorted)",
                index: i,
            });
        }
        previous = Some(t.name);
    }
    Ok(())
}

fn validate_tensor(i: usize, t: &Entry<'_>) -> Result<(), Error> {
    if t.name.is_empty() || t.name.len() > MAX_NAME_LEN {
        return Err(Error::Shape {
            what: "tensor name bytes (1..=MAX_NAME_LEN)",
            index: i,
            expected: MAX_NAME_LEN,
            actual: t.name.len(),
        });
    }
    let Some(&out) = t.shape.first() else {
        return Err(Error::Shape {
            what: "tensor rank (1..=4)",
            index: i,
            expected: 1,
            actual: 0,
        });
    };
    // Saturation stands in for overflow: no slice can be usize::MAX bytes long, so the length check
    // below then fails as it should.
    let mut elements: usize = 1;
    for &d in &t.shape {
        if d == 0 {
            return Err(Error::Shape {
                what: "tensor dimension (must be >= 1)",
                index: i,
                expected: 1,
                actual: 0,
            });
        }
        elements = elements.saturating_mul(usize::try_from(d).unwrap_or(usize::MAX));
    }
    let bytes = elements.saturating_mul(t.dtype.size());
    if t.data.len() != bytes {
        return Err(Error::Shape {
            what: "tensor data bytes (product of shape * dtype size)",
            index: i,
            expected: bytes,
            actual: t.data.len(),
        });
    }
    let scales = match t.dtype {
        DType::I8 | DType::I32 => usize::try_from(out).unwrap_or(usize::MAX).saturating_mul(4),
        DType::F32 => 0,
    };
    if t.scales.len() != scales {
        return Err(Error::Shape {
            what: "tensor scales bytes (4 per output channel; none for f32)",
            index: i,
            expected: scales,
            actual: t.scales.len(),
        });
    }
    check_finite("tensor scale", i, t.scales, true)?;
    if !(t.input_scale.is_finite() && t.input_scale >= 0.0) {
        return Err(Error::NonFinite {
            what: "tensor input_scale",
            index: i,
        });
    }
    if t.dtype == DType::F32 {
        check_finite("tensor f32 data", i, t.data, false)?;
    }
    Ok(())
}

#[cfg(any(test, feature = "std"))]
mod writer {
    use super::*;

    /// An owned tensor for [`ModelFile`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct TensorData {
        /// Unique name (the decoder's naming contract).
        pub name: String,
        /// Element type of `data`.
        pub dtype: DType,
        /// Dimensions, outermost (output channel) first.
        pub shape: Vec<u32>,
        /// Per-output-channel scales (`I8`, `I32`); empty for `F32`.
        pub scales: Vec<f32>,
        /// Static activation input scale (0 when not quantised).
        pub input_scale: f32,
        /// Little-endian element bytes.
        pub data: Vec<u8>,
    }

    impl TensorData {
        /// An f32 tensor.
        pub fn f32(name: &str, shape: &[u32], values: &[f32]) -> Self {
            Self {
                name: name.into(),
                dtype: DType::F32,
                shape: shape.into(),
                scales: Vec::new(),
                input_scale: 0.0,
                data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            }
        }
        /// An int8 weight with per-output-channel `scales` and the static `input_scale`.
        pub fn i8(
            name: &str,
            shape: &[u32],
            values: &[i8],
            scales: &[f32],
            input_scale: f32,
        ) -> Self {
            Self {
                name: name.into(),
                dtype: DType::I8,
                shape: shape.into(),
                scales: scales.into(),
                input_scale,
                data: values.iter().map(|&v| v as u8).collect(),
            }
        }
        /// An i32 tensor (accumulator-domain bias) with per-output-channel `scales`.
        pub fn i32(name: &str, shape: &[u32], values: &[i32], scales: &[f32]) -> Self {
            Self {
                name: name.into(),
                dtype: DType::I32,
                shape: shape.into(),
                scales: scales.into(),
                input_scale: 0.0,
                data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            }
        }
    }

    /// An owned model, written with [`to_bytes`](Self::to_bytes).
    #[derive(Debug, Clone, PartialEq)]
    pub struct ModelFile {
        /// Hyper-parameters.
        pub config: ModelConfig,
        /// Glosses in id order.
        pub vocab: Vec<String>,
        /// Undirected skeleton edges.
        pub edges: Vec<(u8, u8)>,
        /// `joints × pe_k` values, row-major by joint.
        pub laplacian_pe: Vec<f32>,
        /// Tensors in any order (written sorted by name).
        pub tensors: Vec<TensorData>,
    }

    fn bounded<T, const N: usize>(
        items: impl ExactSizeIterator<Item = T>,
    ) -> Result<heapless::Vec<T, N>, Error> {
        let needed = items.len();
        let mut v = heapless::Vec::new();
        for item in items {
            v.push(item)
                .map_err(|_| Error::CapacityExceeded { needed, max: N })?;
        }
        Ok(v)
    }

    fn le_bytes(values: &[f32]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    impl ModelFile {
        /// Encodes the file, then parses the result so that a file the reader would reject is never
        /// returned (the error says why).
        pub fn to_bytes(&self) -> Result<Vec<u8>, Error> {
            let pe = le_bytes(&self.laplacian_pe);
            let mut order: Vec<&TensorData> = self.tensors.iter().collect();
            order.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
            let scales: Vec<Vec<u8>> = order.iter().map(|t| le_bytes(&t.scales)).collect();
            let mut entries = Vec::with_capacity(order.len());
            for (t, s) in order.iter().zip(&scales) {
                entries.push(Entry {
                    name: &t.name,
                    dtype: t.dtype,
                    shape: bounded(t.shape.iter().copied())?,
                    scales: s,
                    input_scale: t.input_scale,
                    data: &t.data,
                });
            }
            let payload = Payload {
                config: self.config,
                vocab: bounded(self.vocab.iter().map(String::as_str))?,
                edges: bounded(self.edges.iter().copied())?,
                laplacian_pe: Bytes(Some(&pe)),
                tensors: bounded(entries.into_iter())?,
            };
            let bytes = postcard::to_stdvec(&payload)?;
            if u32::try_from(bytes.len()).is_err() {
                return Err(Error::CapacityExceeded {
                    needed: bytes.len(),
                    max: u32::MAX as usize,
                });
            }
            let file = envelope::seal(MAGIC, VERSION, &bytes);
            ModelView::parse(&file)?;
            Ok(file)
        }

        /// A small, complete, valid model: 5 joints, 4 glosses, 4 tensors of every dtype. For tests,
        /// fuzz seeds and smoke checks; the values are arbitrary fixed patterns, not trained weights.
        pub fn sample() -> Self {
            let w1: Vec<i8> = (0..16 * 8).map(|i| ((i * 37) % 255 - 127) as i8).collect();
            let w1_scales: Vec<f32> = (0..16).map(|c| 0.01 * (1 + c) as f32).collect();
            let b1: Vec<i32> = (0..16).map(|c| c * 1000 - 8000).collect();
            let b1_scales: Vec<f32> = w1_scales.iter().map(|s| s * 0.05).collect();
            let embed: Vec<i8> = (0..4 * 8).map(|i| (i * 8 - 128) as i8).collect();
            let gamma: Vec<f32> = (0..8).map(|i| 1.0 - 0.0625 * i as f32).collect();
            Self {
                config: ModelConfig {
                    variant: DecoderVariant::StGsaGcn,
                    graph: GraphKind::CM,
                    norm: NormPlacement::Pre,
                    d_model: 8,
                    heads: 2,
                    encoder_layers: 1,
                    decoder_layers: 1,
                    ffn_dim: 16,
                    vocab_size: 4,
                    joints: 5,
                    pe_k: 2,
                    max_glosses: 8,
                    max_frames: 32,
                    window: 16,
                    fps: 25.0,
                    layer_norm_eps: 1e-5,
                    counter_stop: 1.0,
                },
                vocab: ["HALLO", "MORGEN", "REGEN", "WETTER"]
                    .map(String::from)
                    .into(),
                edges: vec![(0, 1), (1, 2), (1, 3), (3, 4)],
                laplacian_pe: (0..10).map(|i| i as f32 * 0.125 - 0.5).collect(),
                // Deliberately not in name order: the writer sorts.
                tensors: vec![
                    TensorData::i8(
                        "enc.embed",
                        &[4, 8],
                        &embed,
                        &[0.5, 0.25, 0.125, 0.0625],
                        0.0,
                    ),
                    TensorData::i8("dec.0.ffn.w1", &[16, 8], &w1, &w1_scales, 0.05),
                    TensorData::f32("enc.ln.gamma", &[8], &gamma),
                    TensorData::i32("dec.0.ffn.b1", &[16], &b1, &b1_scales),
                ],
            }
        }

        /// An owned copy of a parsed file; `to_bytes` reproduces the input exactly.
        pub fn from_view(view: &ModelView<'_>) -> Self {
            Self {
                config: *view.config(),
                vocab: view.vocab().iter().map(|g| String::from(*g)).collect(),
                edges: view.edges().to_vec(),
                laplacian_pe: view.laplacian_pe().iter().collect(),
                tensors: view
                    .tensors()
                    .map(|t| TensorData {
                        name: t.name().into(),
                        dtype: t.dtype(),
                        shape: t.shape().to_vec(),
                        scales: t.scales().iter().collect(),
                        input_scale: t.input_scale(),
                        data: t.data().to_vec(),
                    })
                    .collect(),
            }
        }
    }
}

#[cfg(any(test, feature = "std"))]
pub use writer::{ModelFile, TensorData};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Decode;

    fn sample_bytes() -> Vec<u8> {
        ModelFile::sample().to_bytes().unwrap()
    }

    /// Re-encodes the sample's payload after `edit`, with a correct CRC, so only validation can object.
    fn crafted(edit: impl FnOnce(&mut Payload<'_>)) -> Result<(), Error> {
        let bytes = sample_bytes();
        let mut p = ModelView::parse(&bytes).unwrap().p;
        edit(&mut p);
        let file = envelope::seal(MAGIC, VERSION, &postcard::to_stdvec(&p).unwrap());
        ModelView::parse(&file).map(|_| ())
    }

    #[test]
    fn sample_accessors_return_the_written_values() {
        let bytes = sample_bytes();
        let m = ModelView::parse(&bytes).unwrap();
        assert_eq!(m.config(), &ModelFile::sample().config);
        assert_eq!(m.vocab(), ["HALLO", "MORGEN", "REGEN", "WETTER"]);
        assert_eq!(m.gloss_id("REGEN"), Some(2));
        assert_eq!(m.gloss_id("regen"), None);
        assert_eq!(m.gloss(3), Some("WETTER"));
        assert_eq!(m.gloss(4), None);
        assert_eq!(m.edges(), [(0, 1), (1, 2), (1, 3), (3, 4)]);
        assert_eq!(m.laplacian_pe().len(), 10);
        // Row 4 holds elements 8 and 9: 8 * 0.125 - 0.5 and 9 * 0.125 - 0.5.
        let row: Vec<f32> = m.pe_row(4).unwrap().iter().collect();
        assert_eq!(row, [0.5, 0.625]);
        assert_eq!(m.pe_row(5), None);

        let names: Vec<&str> = m.tensors().map(|t| t.name()).collect();
        assert_eq!(
            names,
            ["dec.0.ffn.b1", "dec.0.ffn.w1", "enc.embed", "enc.ln.gamma"]
        );

        let w1 = m.tensor("dec.0.ffn.w1").unwrap();
        assert_eq!(
            (w1.dtype(), w1.shape(), w1.elements()),
            (DType::I8, &[16, 8][..], 128)
        );
        assert_eq!(w1.out_channels(), 16);
        assert_eq!(w1.input_scale(), 0.05);
        assert_eq!(w1.scales().get(15), Some(0.01 * 16.0));
        // Element 1 is (37 % 255) - 127 = -90.
        assert_eq!(w1.data()[1] as i8, -90);

        let b1 = m.tensor("dec.0.ffn.b1").unwrap().i32s().unwrap();
        assert_eq!(
            (b1.get(0), b1.get(15), b1.get(16)),
            (Some(-8000), Some(7000), None)
        );
        let gamma = m.tensor("enc.ln.gamma").unwrap();
        assert_eq!(gamma.i32s(), None);
        assert!(gamma.scales().is_empty());
        assert_eq!(gamma.f32s().unwrap().get(7), Some(1.0 - 0.0625 * 7.0));
        assert_eq!(m.tensor("enc.ln.beta"), None);
    }

    #[test]
    fn enums_encode_as_their_documented_discriminants() {
        // SPEC.md lists these bytes; serde encodes the declaration index, which `repr` pins.
        for v in DecoderVariant::ALL {
            assert_eq!(postcard::to_stdvec(&v).unwrap(), [v as u8]);
            assert_eq!(DecoderVariant::from_name(v.name()), Some(v));
        }
        for g in GraphKind::ALL {
            assert_eq!(postcard::to_stdvec(&g).unwrap(), [g as u8]);
            assert_eq!(GraphKind::from_name(g.name()), Some(g));
        }
        assert_eq!(postcard::to_stdvec(&NormPlacement::Post).unwrap(), [1]);
        assert_eq!(postcard::to_stdvec(&DType::F32).unwrap(), [2]);
        assert_eq!(DecoderVariant::from_name("stgt"), None);
    }

    #[test]
    fn unknown_enum_discriminant_is_a_decode_error() {
        let bytes = sample_bytes();
        let payload = envelope::open(&bytes, MAGIC, VERSION).unwrap();
        // The config starts the payload and its first field is the variant.
        assert_eq!(payload[0], DecoderVariant::StGsaGcn as u8);
        let mut p = payload.to_vec();
        p[0] = 5;
        let file = envelope::seal(MAGIC, VERSION, &p);
        assert!(matches!(
            ModelView::parse(&file),
            Err(Error::Postcard(Decode::Invalid | Decode::BadEnum))
        ));
    }

    #[test]
    fn non_canonical_varints_are_rejected() {
        let bytes = sample_bytes();
        let payload = envelope::open(&bytes, MAGIC, VERSION).unwrap();
        // Byte 3 is d_model = 8 as a one-byte varint; 0x88 0x00 decodes to the same value.
        assert_eq!(&payload[..4], [4, 1, 0, 8]);
        let mut p = payload[..3].to_vec();
        p.extend([0x88, 0x00]);
        p.extend(&payload[4..]);
        let file = envelope::seal(MAGIC, VERSION, &p);
        assert_eq!(
            ModelView::parse(&file),
            Err(Error::Postcard(Decode::NonCanonical))
        );
    }

    #[test]
    fn trailing_payload_bytes_are_rejected() {
        let bytes = sample_bytes();
        let mut p = envelope::open(&bytes, MAGIC, VERSION).unwrap().to_vec();
        p.push(0);
        let file = envelope::seal(MAGIC, VERSION, &p);
        assert_eq!(
            ModelView::parse(&file),
            Err(Error::TrailingBytes {
                offset: file.len() - 1,
                extra: 1
            })
        );
    }

    #[test]
    fn config_ranges_are_enforced() {
        let check = |edit: fn(&mut ModelConfig), field: &str| {
            let r = crafted(|p| edit(&mut p.config));
            assert!(
                matches!(r, Err(Error::OutOfRange { field: f, .. }) if f.starts_with(field)),
                "{field}: {r:?}"
            );
        };
        check(|c| c.d_model = 0, "d_model");
        check(|c| c.d_model = MAX_D_MODEL + 1, "d_model");
        check(|c| c.d_model = 9, "d_model (must be a multiple");
        check(|c| c.heads = 0, "heads");
        check(|c| c.encoder_layers = 0, "encoder_layers");
        check(|c| c.decoder_layers = MAX_LAYERS + 1, "decoder_layers");
        check(|c| c.ffn_dim = 0, "ffn_dim");
        check(|c| c.joints = MAX_JOINTS + 1, "joints");
        check(|c| c.pe_k = 5, "pe_k");
        check(|c| c.max_frames = 0, "max_frames");
        check(|c| c.window = 33, "window");
        check(|c| c.max_glosses = MAX_GLOSSES + 1, "max_glosses");
        // vocab_size is checked against the table, and its range before that.
        assert!(matches!(
            crafted(|p| p.config.vocab_size = 0),
            Err(Error::OutOfRange {
                field: "vocab_size",
                value: 0
            })
        ));
        assert!(matches!(
            crafted(|p| p.config.layer_norm_eps = f32::NAN),
            Err(Error::NonFinite {
                what: "layer_norm_eps",
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.config.counter_stop = 1.5),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            crafted(|p| p.config.counter_stop = 0.0),
            Err(Error::NonFinite { .. })
        ));
        for fps in [0.0, 0.5, 120.5, f32::NAN, f32::INFINITY] {
            assert!(
                matches!(
                    crafted(|p| p.config.fps = fps),
                    Err(Error::NonFinite { what, .. }) if what.starts_with("fps")
                ),
                "fps {fps}"
            );
        }
        // A frame rate that is not whole is kept exactly: 12.5 fps is not 13.
        let bytes = sample_bytes();
        let mut p = ModelView::parse(&bytes).unwrap().p;
        p.config.fps = 12.5;
        let file = envelope::seal(MAGIC, VERSION, &postcard::to_stdvec(&p).unwrap());
        assert_eq!(ModelView::parse(&file).unwrap().config().fps, 12.5);
    }

    #[test]
    fn vocabulary_edges_and_pe_are_validated() {
        assert_eq!(
            crafted(|p| p.config.vocab_size = 5),
            Err(Error::Shape {
                what: "vocabulary entries",
                index: 0,
                expected: 5,
                actual: 4
            })
        );
        assert_eq!(
            crafted(|p| p.vocab[3] = "HALLO"),
            Err(Error::Duplicate {
                what: "gloss",
                index: 3
            })
        );
        assert!(matches!(
            crafted(|p| p.vocab[0] = ""),
            Err(Error::Shape {
                index: 0,
                actual: 0,
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.edges[2] = (1, 5)),
            Err(Error::OutOfRange { value: 5, .. })
        ));
        assert!(matches!(
            crafted(|p| p.edges[2] = (3, 3)),
            Err(Error::OutOfRange {
                field: "edge (self-loop)",
                value: 3
            })
        ));
        assert_eq!(
            crafted(|p| p.edges[3] = (2, 1)),
            Err(Error::Duplicate {
                what: "edge",
                index: 3
            })
        );
        assert!(matches!(
            crafted(|p| p.laplacian_pe = Bytes(Some(&p.laplacian_pe.get()[..36]))),
            Err(Error::Shape {
                expected: 40,
                actual: 36,
                ..
            })
        ));
        let nan = f32::NAN.to_le_bytes().repeat(10).leak();
        assert!(matches!(
            crafted(|p| p.laplacian_pe = Bytes(Some(nan))),
            Err(Error::NonFinite {
                what: "laplacian_pe",
                ..
            })
        ));
    }

    #[test]
    fn tensor_table_is_validated() {
        // Tensor 1 is dec.0.ffn.w1 (I8 [16, 8]); tensor 3 is enc.ln.gamma (F32 [8]).
        assert_eq!(
            crafted(|p| p.tensors[1].data = &p.tensors[1].data[..127]),
            Err(Error::Shape {
                what: "tensor data bytes (product of shape * dtype size)",
                index: 1,
                expected: 128,
                actual: 127
            })
        );
        assert!(matches!(
            crafted(|p| p.tensors[1].shape[1] = 9),
            Err(Error::Shape {
                index: 1,
                expected: 144,
                actual: 128,
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.tensors[1].shape[1] = 0),
            Err(Error::Shape {
                what: "tensor dimension (must be >= 1)",
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.tensors[1].shape.clear()),
            Err(Error::Shape {
                what: "tensor rank (1..=4)",
                ..
            })
        ));
        // Overflowing products saturate and are then a length mismatch, never a wrap-around.
        assert!(matches!(
            crafted(|p| {
                p.tensors[1].shape.clear();
                p.tensors[1].shape.extend([u32::MAX; 4]);
            }),
            Err(Error::Shape {
                index: 1,
                expected: usize::MAX,
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.tensors[1].scales = &p.tensors[1].scales[..60]),
            Err(Error::Shape {
                index: 1,
                expected: 64,
                actual: 60,
                ..
            })
        ));
        assert!(matches!(
            crafted(|p| p.tensors[3].scales = p.tensors[1].scales),
            Err(Error::Shape {
                index: 3,
                expected: 0,
                actual: 64,
                ..
            })
        ));
        let zero_scales = 0f32.to_le_bytes().repeat(16).leak();
        assert_eq!(
            crafted(|p| p.tensors[1].scales = zero_scales),
            Err(Error::NonFinite {
                what: "tensor scale",
                index: 1
            })
        );
        assert_eq!(
            crafted(|p| p.tensors[1].input_scale = -1.0),
            Err(Error::NonFinite {
                what: "tensor input_scale",
                index: 1
            })
        );
        let inf = f32::INFINITY.to_le_bytes().repeat(8).leak();
        assert_eq!(
            crafted(|p| p.tensors[3].data = inf),
            Err(Error::NonFinite {
                what: "tensor f32 data",
                index: 3
            })
        );
        assert_eq!(
            crafted(|p| p.tensors[2].name = "dec.0.ffn.w1"),
            Err(Error::Duplicate {
                what: "tensor name (table must be strictly sorted)",
                index: 2
            })
        );
        assert_eq!(
            crafted(|p| p.tensors.swap(0, 1)),
            Err(Error::Duplicate {
                what: "tensor name (table must be strictly sorted)",
                index: 1
            })
        );
        assert!(matches!(
            crafted(|p| p.tensors[0].name = ""),
            Err(Error::Shape { index: 0, .. })
        ));
    }

    #[test]
    fn f32_and_i32_views_read_unaligned_little_endian() {
        let mut bytes = vec![0xAA];
        bytes.extend(1.5f32.to_le_bytes());
        bytes.extend((-2f32).to_le_bytes());
        let v = F32Le::new(&bytes[1..]).unwrap();
        assert_eq!(v.iter().collect::<Vec<_>>(), [1.5, -2.0]);
        assert_eq!((v.len(), v.get(1), v.get(2)), (2, Some(-2.0), None));
        assert_eq!(F32Le::new(&bytes[..3]), None);
        let i = I32Le::new(&[0xFF, 0xFF, 0xFF, 0xFF, 1, 0, 0, 0]).unwrap();
        assert_eq!(i.iter().collect::<Vec<_>>(), [-1, 1]);
        assert_eq!(i.get(usize::MAX), None);
    }
}
