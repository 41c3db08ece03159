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
    /// The file does not start with the expected magic bytes.
    BadMagic,
    /// The file's format version is not the one this build reads.
    UnsupportedVersion(u16),
    /// Bytes follow the declared payload.
    TrailingBytes {
        /// How many.
        extra: usize,
    },
    /// The payload's CRC32 is not the one in the header.
    ChecksumMismatch {
        /// CRC32 stored in the header.
        expected: u32,
        /// CRC32 of the payload as read.
        found: u32,
    },
    /// The payload is not valid postcard for the schema.
    Decode,
    /// An avatar field breaks an invariant (lengths, indices, weight sums, parent order, finiteness).
    InvalidAvatar {
        /// The field and the rule.
        field: &'static str,
        /// Element (vertex, bone, joint, level) where it failed.
        index: u32,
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
            Error::BadMagic => write!(f, "not this kind of file: wrong magic bytes"),
            Error::UnsupportedVersion(v) => write!(f, "unsupported format version {v}"),
            Error::TrailingBytes { extra } => write!(f, "{extra} bytes after the payload"),
            Error::ChecksumMismatch { expected, found } => {
                write!(
                    f,
                    "CRC32 mismatch: header {expected:#010x}, payload {found:#010x}"
                )
            }
            Error::Decode => write!(f, "payload does not decode"),
            Error::InvalidAvatar { field, index } => {
                write!(f, "invalid avatar: {field} at element {index}")
            }
        }
    }
}

impl core::error::Error for Error {}
