//! The crate's one error type.

use core::fmt;

/// Why a file was rejected.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Error {
    /// The file ends before a field that starts at `offset` and needs `needed` bytes.
    Truncated {
        /// Byte offset of the field.
        offset: usize,
        /// Bytes the field needs.
        needed: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Truncated { offset, needed } => {
                write!(
                    f,
                    "file truncated: field at byte {offset} needs {needed} bytes"
                )
            }
        }
    }
}

impl core::error::Error for Error {}
