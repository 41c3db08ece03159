//! The crate's one error type. Variants name the phase and the problem and carry small context.

use core::fmt;

use crate::model::TensorName;

/// Everything that can go wrong in `stgt-core`.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Error {
    /// A caller buffer or fixed capacity is too small.
    CapacityExceeded {
        /// Elements required.
        needed: usize,
        /// Elements available.
        max: usize,
    },
    /// A size computed from the model's dimensions (a buffer, a matrix) does not fit in `usize`.
    SizeOverflow,
    /// A slice does not have the length its shape requires (kernel arguments, weight views).
    LengthMismatch {
        /// Elements the shape requires.
        expected: usize,
        /// Elements passed.
        actual: usize,
    },
    /// A quantisation scale is zero, negative or not finite.
    InvalidScale,
    /// A value that must be finite (a weight being quantised) is NaN or infinite.
    NonFinite {
        /// Flat index of the first offending element.
        index: usize,
    },
    /// The requested SIMD kernel needs CPU features this machine lacks.
    KernelUnavailable,
    /// The model or avatar file was rejected by `stgt-weights`.
    Format(stgt_weights::Error),
    /// A skinning influence names a bone that has no skinning matrix.
    BoneOutOfRange {
        /// The bone index found in the influences.
        bone: usize,
        /// Skinning matrices supplied.
        bones: usize,
    },
    /// A triangle names a vertex that does not exist.
    VertexOutOfRange {
        /// The vertex index found in the triangle list.
        vertex: usize,
        /// Vertices supplied.
        vertices: usize,
    },
    /// A framebuffer dimension is zero or above the rasterizer's supported maximum.
    FramebufferSize {
        /// Requested width in pixels.
        width: usize,
        /// Requested height in pixels.
        height: usize,
    },
    /// The model file lacks a tensor the decoder variant needs.
    MissingTensor(TensorName),
    /// A model tensor has the wrong element type (weights must be `I8`, the rest `F32`).
    TensorDType(TensorName),
    /// A model tensor has another number of dimensions than the config implies.
    TensorRank {
        /// The tensor.
        name: TensorName,
        /// Dimensions the config implies.
        expected: u8,
        /// Dimensions in the file.
        actual: u8,
    },
    /// A model tensor's dimension `dim` is not the size the config implies.
    TensorShape {
        /// The tensor.
        name: TensorName,
        /// Which dimension, outermost first.
        dim: u8,
        /// Size the config implies.
        expected: usize,
        /// Size in the file.
        actual: usize,
    },
    /// A gloss id is not in the model's vocabulary.
    UnknownGloss {
        /// The id passed.
        id: u16,
        /// Vocabulary size.
        vocab: u16,
    },
    /// A word has a letter the model has no gloss for (found while spelling, before decoding).
    UnknownLetter {
        /// The letter as written.
        letter: char,
        /// Its position in the word, in characters from 0.
        at: usize,
    },
    /// A caption strip is taller than the image it is drawn into.
    CaptionTooTall {
        /// Rows the strip needs.
        rows: usize,
        /// Rows of the image.
        height: usize,
    },
    /// The model has no token for the language a word is to be signed in.
    UnknownLanguage,
    /// The gloss sequence is empty: the decoder has nothing to attend to.
    NoGlosses,
    /// The model file describes something this decoder does not implement.
    UnsupportedModel {
        /// What, in words.
        what: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::CapacityExceeded { needed, max } => {
                write!(f, "capacity exceeded: needed {needed}, have {max}")
            }
            Error::SizeOverflow => write!(f, "a size computed from the model overflows usize"),
            Error::LengthMismatch { expected, actual } => {
                write!(
                    f,
                    "length mismatch: expected {expected} elements, got {actual}"
                )
            }
            Error::InvalidScale => write!(f, "quantisation scale is not a positive finite number"),
            Error::NonFinite { index } => write!(f, "non-finite value at index {index}"),
            Error::KernelUnavailable => write!(f, "SIMD kernel not supported by this CPU"),
            Error::Format(e) => write!(f, "file format: {e}"),
            Error::BoneOutOfRange { bone, bones } => {
                write!(
                    f,
                    "bone index {bone} out of range for {bones} skinning matrices"
                )
            }
            Error::VertexOutOfRange { vertex, vertices } => {
                write!(
                    f,
                    "vertex index {vertex} out of range for {vertices} vertices"
                )
            }
            Error::FramebufferSize { width, height } => {
                write!(f, "unsupported framebuffer size {width}x{height}")
            }
            Error::MissingTensor(name) => write!(f, "model file has no tensor {name}"),
            Error::TensorDType(name) => write!(
                f,
                "tensor {name} has the wrong dtype (Linear weights are I8, everything else F32)"
            ),
            Error::TensorRank {
                name,
                expected,
                actual,
            } => write!(
                f,
                "tensor {name} has {actual} dimensions, expected {expected}"
            ),
            Error::TensorShape {
                name,
                dim,
                expected,
                actual,
            } => write!(
                f,
                "tensor {name}: dimension {dim} is {actual}, expected {expected}"
            ),
            Error::UnknownGloss { id, vocab } => {
                write!(f, "gloss id {id} is not in the vocabulary of {vocab}")
            }
            Error::UnknownLetter { letter, at } => write!(
                f,
                "letter {letter:?} (character {at} of the word) is not in the model's vocabulary"
            ),
            Error::CaptionTooTall { rows, height } => write!(
                f,
                "the caption needs {rows} rows, more than the image's {height}"
            ),
            Error::UnknownLanguage => write!(f, "the model has no token for this language"),
            Error::NoGlosses => write!(f, "empty gloss sequence"),
            Error::UnsupportedModel { what } => write!(f, "unsupported model: {what}"),
        }
    }
}

impl core::error::Error for Error {}

impl From<stgt_weights::Error> for Error {
    fn from(e: stgt_weights::Error) -> Self {
        Error::Format(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every fallible call returns an `Error` by value, so it stays a few words: a tensor name is
    /// kept in pieces rather than as text, and the largest variant is the file error it wraps.
    #[test]
    fn errors_stay_small() {
        assert_eq!(size_of::<TensorName>(), 3 * size_of::<usize>());
        assert!(size_of::<Error>() <= size_of::<stgt_weights::Error>() + size_of::<usize>());
        #[cfg(target_pointer_width = "64")]
        assert_eq!(size_of::<Error>(), 56);
    }

    #[test]
    fn overflow_and_rank_have_variants_of_their_own() {
        use crate::model::{Leaf, Scope};
        let name = TensorName::in_layer(Scope::Decoder(0), ".temporal.bias");
        assert_eq!(
            Error::TensorRank {
                name,
                expected: 2,
                actual: 1
            }
            .to_string(),
            "tensor decoder.layers.0.temporal.bias has 1 dimensions, expected 2"
        );
        let name = TensorName::top("decoder.joint_out").leaf(Leaf::Weight);
        assert_eq!(
            Error::TensorShape {
                name,
                dim: 1,
                expected: 64,
                actual: 32
            }
            .to_string(),
            "tensor decoder.joint_out.weight: dimension 1 is 32, expected 64"
        );
        assert_eq!(
            Error::UnknownLetter { letter: 'Q', at: 3 }.to_string(),
            "letter 'Q' (character 3 of the word) is not in the model's vocabulary"
        );
        assert_eq!(
            Error::SizeOverflow.to_string(),
            "a size computed from the model overflows usize"
        );
    }
}
