//! The crate's one error type. Variants name the phase and the problem and carry small context.

use core::fmt;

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
    /// A model tensor's dimension `dim` (or element count, `dim` = 255) is not what the config implies.
    TensorShape {
        /// The tensor.
        name: TensorName,
        /// Which dimension; 255 for the rank or the element count.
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
    /// The gloss sequence is empty: the decoder has nothing to attend to.
    NoGlosses,
    /// The model file describes something this decoder does not implement.
    UnsupportedModel {
        /// What, in words.
        what: &'static str,
    },
}

/// A tensor name carried by an [`Error`] (copied, at most 96 bytes, longer names are cut).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct TensorName {
    bytes: [u8; TensorName::MAX],
    len: u8,
}

impl TensorName {
    /// Longest name kept (the model file's `MAX_NAME_LEN`).
    pub const MAX: usize = 96;

    /// Copies `name`, cut at [`Self::MAX`] bytes on a character boundary.
    pub fn new(name: &str) -> Self {
        let mut end = name.len().min(Self::MAX);
        while !name.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; Self::MAX];
        let src = name.as_bytes().get(..end).unwrap_or(&[]);
        if let Some(dst) = bytes.get_mut(..end) {
            dst.copy_from_slice(src);
        }
        #[allow(clippy::cast_possible_truncation)] // end <= 96
        Self {
            bytes,
            len: end as u8,
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        let b = self.bytes.get(..usize::from(self.len)).unwrap_or(&[]);
        core::str::from_utf8(b).unwrap_or("")
    }
}

impl fmt::Debug for TensorName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for TensorName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for TensorName {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(f, "{=str}", self.as_str());
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::CapacityExceeded { needed, max } => {
                write!(f, "capacity exceeded: needed {needed}, have {max}")
            }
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
            Error::TensorShape {
                name,
                dim,
                expected,
                actual,
            } => {
                if *dim == u8::MAX {
                    write!(
                        f,
                        "tensor {name}: expected {expected} elements, found {actual}"
                    )
                } else {
                    write!(
                        f,
                        "tensor {name}: dimension {dim} is {actual}, expected {expected}"
                    )
                }
            }
            Error::UnknownGloss { id, vocab } => {
                write!(f, "gloss id {id} is not in the vocabulary of {vocab}")
            }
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
