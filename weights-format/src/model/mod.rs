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

mod config;
pub use config::*;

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
mod writer;

#[cfg(any(test, feature = "std"))]
pub use writer::{ModelFile, TensorData};

#[cfg(test)]
mod tests;
