//! [`TensorName`]: the name of a model tensor (docs/TENSORS.md) as the decoder asks for it.
//!
//! A name is kept in pieces — the layer, a static module path, the part of a composite module and
//! the leaf tensor — so that it is `Copy`, a few words long and needs no buffer: an [`Error`] can
//! carry it, and its text is written out only to look the tensor up when the decoder starts
//! ([`TensorName::text`], at most the model file's `MAX_NAME_LEN` bytes) or to print it.
//!
//! [`Error`]: crate::Error

use core::fmt::{self, Write as _};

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
    /// `.q_scale`: an attention's static query scale.
    QScale,
    /// `.k_scale`.
    KScale,
    /// `.v_scale`.
    VScale,
    /// `.p_scale`: the scale of its probabilities.
    PScale,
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
