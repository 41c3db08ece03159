//! The tensor-name contract (docs/TENSORS.md), defined once for the decoder and the host tools.
//!
//! [`TensorName`] is a name as the decoder asks for it. It is kept in pieces — the layer, a static
//! module path, the part of a composite module and the leaf tensor — so that it is `Copy`, a few
//! words long and needs no buffer: an [`Error`] can carry it, and its text is written out only to
//! look the tensor up when the decoder starts ([`TensorName::text`], at most the model file's
//! `MAX_NAME_LEN` bytes) or to print it.
//!
//! Beside it, the rules on names that the converter (host-tools `convert`) and the decoder must
//! agree on: the top-level tensors by name ([`TensorName::EMBEDDING`], the `buffers.*`), which
//! tensors carry a calibrated activation scale ([`takes_input_scale`], [`is_attention_scale`]),
//! and how `buffers.joint_observed` is read ([`joint_observed`]).
//!
//! [`Error`]: crate::Error

use core::fmt::{self, Write as _};

use stgt_weights::DType;
use stgt_weights::heapless;
use stgt_weights::model::MAX_NAME_LEN;

/// The layer stack a name lives in, with the layer's index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Scope {
    /// A top-level tensor: the module path is the whole prefix (`decoder.joint_out`).
    Top,
    /// `encoder.layers.{i}`.
    Encoder(u8),
    /// `decoder.layers.{i}`.
    Decoder(u8),
}

/// The member of a composite module: an attention's projections, a gate's three Linears.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Part {
    /// The module itself.
    Whole,
    /// `.q`.
    Q,
    /// `.k`.
    K,
    /// `.v`.
    V,
    /// `.o`.
    O,
    /// `.w1`.
    W1,
    /// `.w2`.
    W2,
    /// `.w3`.
    W3,
}

/// The tensor a name ends in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Leaf {
    /// No suffix: the module path names the tensor (`buffers.lsym`) or a block output (a tap).
    None,
    /// `.weight`.
    Weight,
    /// `.bias`.
    Bias,
    /// `.q_scale`: an attention's static query scale (the device's fallback for a query row with
    /// no finite maximum).
    QScale,
    /// `.k_scale`.
    KScale,
    /// `.v_scale`.
    VScale,
    /// `.p_scale`: the calibrated scale of its probabilities (kept in the file, not read by the
    /// int8 path, which quantises softmax numerators on a fixed grid).
    PScale,
    /// `.refine_scale` beside a Linear's `.weight`: the scale of a second int8 pass over its input's
    /// rounding residual (optional; `convert-weights --refine-all`).
    RefineScale,
}

impl Part {
    const fn suffix(self) -> &'static str {
        match self {
            Part::Whole => "",
            Part::Q => ".q",
            Part::K => ".k",
            Part::V => ".v",
            Part::O => ".o",
            Part::W1 => ".w1",
            Part::W2 => ".w2",
            Part::W3 => ".w3",
        }
    }
}

impl Leaf {
    /// An attention's four activation scales, in the order of use.
    pub const ATTENTION_SCALES: [Leaf; 4] =
        [Leaf::QScale, Leaf::KScale, Leaf::VScale, Leaf::PScale];

    /// The suffix this leaf adds to a name.
    pub const fn suffix(self) -> &'static str {
        match self {
            Leaf::None => "",
            Leaf::Weight => ".weight",
            Leaf::Bias => ".bias",
            Leaf::QScale => ".q_scale",
            Leaf::KScale => ".k_scale",
            Leaf::VScale => ".v_scale",
            Leaf::PScale => ".p_scale",
            Leaf::RefineScale => ".refine_scale",
        }
    }
}

/// The name of one model tensor or block output: `{scope}{module}{part}{leaf}`, e.g.
/// `decoder.layers.` `1` `.spatial.gate` `.w1` `.weight`.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct TensorName {
    scope: Scope,
    module: &'static str,
    part: Part,
    leaf: Leaf,
}

impl TensorName {
    /// The gloss embedding table `[vocab, d]`: int8 like a Linear weight, but read by lookup, so it
    /// has no activation scale.
    pub const EMBEDDING: Self = Self::top("encoder.embed").leaf(Leaf::Weight);
    /// The partitioned spatial `L_sym` `[50, 50]` (eq. 2–3) of the config's graph.
    pub const LSYM: Self = Self::top("buffers.lsym");
    /// The Laplacian positional encoding `[50, pe_k]` (joint-token variants).
    pub const LAPLACIAN_PE: Self = Self::top("buffers.laplacian_pe");
    /// The rest frame `[50, 3]`: the decoder's input before frame 0.
    pub const REST_FRAME: Self = Self::top("buffers.rest_frame");
    /// One flag per joint `[50]`, 1 where training ever observed the joint ([`joint_observed`]).
    pub const JOINT_OBSERVED: Self = Self::top("buffers.joint_observed");

    /// A top-level tensor or block called `module` (`buffers.rest_frame`, `decoder.embed`).
    pub const fn top(module: &'static str) -> Self {
        Self {
            scope: Scope::Top,
            module,
            part: Part::Whole,
            leaf: Leaf::None,
        }
    }

    /// `module` (`.ffn.fc1`, or `""` for the layer itself) inside the layer `scope`.
    pub const fn in_layer(scope: Scope, module: &'static str) -> Self {
        Self {
            scope,
            module,
            part: Part::Whole,
            leaf: Leaf::None,
        }
    }

    /// The same module's member `part`.
    #[must_use]
    pub const fn part(self, part: Part) -> Self {
        Self { part, ..self }
    }

    /// The same module's tensor `leaf`.
    #[must_use]
    pub const fn leaf(self, leaf: Leaf) -> Self {
        Self { leaf, ..self }
    }

    /// The name as text; `None` if it is longer than any name a model file can hold.
    pub fn text(&self) -> Option<heapless::String<MAX_NAME_LEN>> {
        let mut s = heapless::String::new();
        write!(s, "{self}").ok()?;
        Some(s)
    }

    /// Whether `name` spells this name.
    pub fn is(&self, name: &str) -> bool {
        self.text().is_some_and(|t| t.as_str() == name)
    }
}

/// Whether the tensor `name` of type `dtype` has a calibrated `input_scale` (the static scale of the
/// activation it multiplies): every int8 Linear weight, and not [`TensorName::EMBEDDING`].
pub fn takes_input_scale(name: &str, dtype: DType) -> bool {
    dtype == DType::I8 && name.ends_with(Leaf::Weight.suffix()) && !TensorName::EMBEDDING.is(name)
}

/// Whether `name` is one of an attention's activation scale tensors ([`Leaf::ATTENTION_SCALES`]):
/// one-element f32 tensors beside the block's weights, set by calibration.
pub fn is_attention_scale(name: &str) -> bool {
    Leaf::ATTENTION_SCALES
        .iter()
        .any(|l| name.ends_with(l.suffix()))
}

/// Whether a [`TensorName::JOINT_OBSERVED`] entry marks its joint as observed. Training writes 0 or
/// 1; reading the midpoint keeps any float round trip of the flag from flipping a joint. Joints not
/// observed are held at the rest frame in the decoder's input.
pub fn joint_observed(flag: f32) -> bool {
    flag > 0.5
}

impl fmt::Display for TensorName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.scope {
            Scope::Top => {}
            Scope::Encoder(i) => write!(f, "encoder.layers.{i}")?,
            Scope::Decoder(i) => write!(f, "decoder.layers.{i}")?,
        }
        f.write_str(self.module)?;
        f.write_str(self.part.suffix())?;
        f.write_str(self.leaf.suffix())
    }
}

impl fmt::Debug for TensorName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{self}\"")
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for TensorName {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(
            f,
            "{}{=str}{=str}{=str}",
            self.scope,
            self.module,
            self.part.suffix(),
            self.leaf.suffix()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_written_as_the_model_file_spells_them() {
        let gate = TensorName::in_layer(Scope::Decoder(10), ".spatial.gate");
        assert_eq!(
            gate.part(Part::W1)
                .leaf(Leaf::Weight)
                .text()
                .unwrap()
                .as_str(),
            "decoder.layers.10.spatial.gate.w1.weight"
        );
        let attn = TensorName::in_layer(Scope::Encoder(0), ".self_attn");
        assert_eq!(
            attn.leaf(Leaf::PScale).to_string(),
            "encoder.layers.0.self_attn.p_scale"
        );
        assert_eq!(
            TensorName::in_layer(Scope::Decoder(1), "").to_string(),
            "decoder.layers.1"
        );
        assert_eq!(
            TensorName::top("buffers.rest_frame").to_string(),
            "buffers.rest_frame"
        );
        assert_eq!(
            format!(
                "{:?}",
                TensorName::top("decoder.joint_out").leaf(Leaf::Bias)
            ),
            "\"decoder.joint_out.bias\""
        );
    }

    #[test]
    fn the_shared_names_and_rules() {
        assert_eq!(TensorName::EMBEDDING.to_string(), "encoder.embed.weight");
        assert_eq!(
            TensorName::JOINT_OBSERVED.to_string(),
            "buffers.joint_observed"
        );
        assert!(TensorName::LSYM.is("buffers.lsym"));
        assert!(!TensorName::LSYM.is("buffers.lsym.weight"));
        assert!(takes_input_scale("decoder.joint_in.weight", DType::I8));
        assert!(!takes_input_scale("encoder.embed.weight", DType::I8));
        assert!(!takes_input_scale("decoder.joint_in.weight", DType::F32));
        assert!(!takes_input_scale("decoder.joint_in.bias", DType::I8));
        assert!(is_attention_scale("encoder.layers.0.self_attn.p_scale"));
        assert!(!is_attention_scale("encoder.layers.0.self_attn.q.weight"));
        assert!(joint_observed(1.0) && !joint_observed(0.0));
    }

    #[test]
    fn a_name_longer_than_the_file_allows_has_no_text() {
        const LONG: &str = concat!(
            "a_module_path_far_longer_than_any_tensor_name",
            "_that_the_model_file_format_allows_to_be_stored"
        );
        let n = TensorName::top(LONG).leaf(Leaf::Weight);
        assert!(n.to_string().len() > MAX_NAME_LEN);
        assert!(n.text().is_none());
    }
}
