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
        }
    }
}

impl core::error::Error for Error {}

impl From<stgt_weights::Error> for Error {
    fn from(e: stgt_weights::Error) -> Self {
        Error::Format(e)
    }
}
