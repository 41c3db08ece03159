//! The config of a model file: decoder variant, graph, norm placement, tensor dtypes and the
//! hyper-parameters with their ranges.

use serde::{Deserialize, Serialize};

use super::*;

/// An enum stored as its discriminant in the file (postcard's variant index) and written as its
/// name in JSON configs, with `ALL`, `name` and `from_name`: each variant's name is spelt once,
/// here, for serde and the command lines alike.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $ty:ident {
            $($(#[$vmeta:meta])* $variant:ident = $index:literal => $name:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[repr(u8)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[cfg_attr(feature = "defmt", derive(defmt::Format))]
        $vis enum $ty {
            $($(#[$vmeta])* $variant = $index,)+
        }

        impl $ty {
            /// Every value, in on-disk order.
            pub const ALL: [Self; [$($index),+].len()] = [$(Self::$variant),+];
            /// The names, in on-disk order.
            const NAMES: [&'static str; [$($index),+].len()] = [$($name),+];

            /// The name used on command lines and in JSON configs.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name,)+
                }
            }

            /// Inverse of [`name`](Self::name).
            pub fn from_name(name: &str) -> Option<Self> {
                Self::ALL.into_iter().find(|v| v.name() == name)
            }
        }

        impl Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_unit_variant(stringify!($ty), *self as u32, self.name())
            }
        }

        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let visitor = NamedVisitor {
                    all: &Self::ALL,
                    names: &Self::NAMES,
                };
                d.deserialize_enum(stringify!($ty), &Self::NAMES, visitor)
            }
        }
    };
}

/// Reads one of an enum's values by index (the file) or by name (JSON), as serde's derive would.
struct NamedVisitor<T: 'static> {
    all: &'static [T],
    names: &'static [&'static str],
}

impl<'de, T: Copy + 'static> serde::de::Visitor<'de> for NamedVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "one of {:?}", self.names)
    }

    fn visit_enum<A: serde::de::EnumAccess<'de>>(self, data: A) -> Result<T, A::Error> {
        use serde::de::VariantAccess;
        let (index, variant) = data.variant_seed(NamedIndex(self.names))?;
        variant.unit_variant()?;
        self.all
            .get(index)
            .copied()
            .ok_or_else(|| serde::de::Error::custom("variant index out of range"))
    }
}

/// The index of a variant given as its index or its name.
struct NamedIndex(&'static [&'static str]);

impl<'de> serde::de::DeserializeSeed<'de> for NamedIndex {
    type Value = usize;

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<usize, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl<'de> serde::de::Visitor<'de> for NamedIndex {
    type Value = usize;

    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "a variant index or one of {:?}", self.0)
    }

    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<usize, E> {
        usize::try_from(v)
            .ok()
            .filter(|&i| i < self.0.len())
            .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
    }

    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<usize, E> {
        self.0
            .iter()
            .position(|n| *n == v)
            .ok_or_else(|| E::unknown_variant(v, self.0))
    }
}

named_enum! {
    /// Decoder variant (docs/DESIGN.md §4; paper Table 2).
    ///
    /// The one definition for every crate: in the model file it is the `u8` discriminant; in JSON
    /// configs (host-tools, the PyTorch trainer through `host-tools schema`) it is the
    /// [`name`](Self::name).
    pub enum DecoderVariant {
        /// Frame-level tokens: the Progressive Transformers baseline ("Transformer" in Table 2).
        Pt = 0 => "pt",
        /// Spatial graph self-attention, temporal GCN.
        SGsaGcn = 1 => "s-gsa+gcn",
        /// Spatial GCN and temporal graph self-attention.
        GcnTGsa = 2 => "gcn+t-gsa",
        /// Spatial and temporal graph self-attention, no GCN branches.
        StGsa = 3 => "st-gsa",
        /// The full STGT: S-GSA ‖ GCN and T-GSA ‖ GCN with gated fusion.
        StGsaGcn = 4 => "st-gsa+gcn",
    }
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

named_enum! {
    /// Which spatial edge set the graph terms use (docs/DESIGN.md §3; paper eq. 1).
    ///
    /// As [`DecoderVariant`]: the discriminant on disk, the [`name`](Self::name) in JSON configs.
    /// The edges themselves are `stgt_core::graph::edges`.
    pub enum GraphKind {
        /// Connectivity edges only (C).
        C = 0 => "c",
        /// Connectivity and motion edges (C&M).
        CM = 1 => "c+m",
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
