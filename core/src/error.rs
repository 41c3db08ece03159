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
    /// The model or avatar file was rejected by `stgt-weights`.
    Format(stgt_weights::Error),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::CapacityExceeded { needed, max } => {
                write!(f, "capacity exceeded: needed {needed}, have {max}")
            }
            Error::Format(e) => write!(f, "file format: {e}"),
        }
    }
}

impl core::error::Error for Error {}

impl From<stgt_weights::Error> for Error {
    fn from(e: stgt_weights::Error) -> Self {
        Error::Format(e)
    }
}
