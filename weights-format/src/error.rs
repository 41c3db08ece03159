//! The crate's one error type.
//!
//! Every variant is `Copy` and carries only small context (offsets, counts, a static name), so a
//! firmware can log it with `defmt` and nothing borrows the rejected bytes.

use core::fmt;

/// Why a file was rejected (or, for writers, why it could not be written).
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
    /// The first four bytes are not this file kind's magic: the wrong file, or not ours at all.
    BadMagic,
    /// The envelope's format version is not one this reader understands.
    UnsupportedVersion(u16),
    /// The CRC32 stored in the envelope does not match the payload's.
    CrcMismatch {
        /// CRC32 stored in the header.
        expected: u32,
        /// CRC32 computed over the payload.
        actual: u32,
    },
    /// Bytes follow the payload (the header's payload length and the file length disagree).
    TrailingBytes {
        /// Offset of the first unexpected byte.
        offset: usize,
        /// How many unexpected bytes follow.
        extra: usize,
    },
    /// The payload is not a valid postcard encoding of the schema.
    Postcard(Decode),
    /// A bounded collection or buffer would need `needed` entries but holds at most `max`.
    CapacityExceeded {
        /// Entries (or bytes) required.
        needed: usize,
        /// Entries (or bytes) available.
        max: usize,
    },
    /// A configuration field holds a value outside its documented range.
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// The rejected value (saturated to `u32`).
        value: u32,
    },
    /// A length that is implied by other fields does not match (e.g. tensor bytes vs. its shape).
    Shape {
        /// What was being checked.
        what: &'static str,
        /// Index of the offending entry (tensor, edge, ...), 0 where there is only one.
        index: usize,
        /// Length implied by the other fields.
        expected: usize,
        /// Length found in the file.
        actual: usize,
    },
    /// Two entries that must be unique are equal, or a table that must be strictly sorted is not.
    Duplicate {
        /// Which table.
        what: &'static str,
        /// Index of the second of the two entries.
        index: usize,
    },
    /// A float that must be finite (and, for scales, positive) is not.
    NonFinite {
        /// Which field.
        what: &'static str,
        /// Index of the entry (tensor, element), 0 where there is only one.
        index: usize,
    },
    /// The device trusts a key, and the file carries no seal.
    Unsigned,
    /// The file is sealed by another key than the one the device trusts.
    WrongKey {
        /// Key id in the file's seal.
        found: crate::signed::KeyId,
        /// Key id of the device's key.
        trusted: crate::signed::KeyId,
    },
    /// The key id matches, but the signature does not hold over the file's bytes: it was changed
    /// after sealing.
    BadSignature,
    /// The file is correctly signed but older than the device accepts (rollback protection).
    Rollback {
        /// The file's content version.
        version: u32,
        /// The lowest version the device accepts.
        minimum: u32,
    },
    /// An avatar entry breaks a rule of its own: an index out of range, skin weights not summing to
    /// 255, a parent after its child, a non-unit orientation.
    InvalidAvatar {
        /// The field and the rule.
        field: &'static str,
        /// The entry (vertex, bone, joint, level of detail).
        index: usize,
    },
    /// A font entry breaks a rule of its own: a glyph too large, its bitmap outside the file.
    InvalidFont {
        /// The field and the rule.
        field: &'static str,
        /// The glyph (0 for the font's own fields).
        index: usize,
    },
}

/// Postcard decode failures, reduced to a `Copy` kind (postcard's own error is not `Copy`).
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Decode {
    /// The payload ended inside a field.
    UnexpectedEnd,
    /// A varint is longer than its type allows or does not terminate.
    BadVarint,
    /// A bool byte other than 0 or 1.
    BadBool,
    /// A string that is not UTF-8.
    BadUtf8,
    /// An option tag other than 0 or 1.
    BadOption,
    /// An enum discriminant this schema does not define.
    BadEnum,
    /// A sequence longer than its bounded collection, or another value serde rejected.
    Invalid,
    /// The payload decodes, but not from the shortest encoding (e.g. a varint with redundant
    /// continuation bytes); only canonical files are accepted, so every accepted file round-trips.
    NonCanonical,
    /// Any other postcard failure.
    Other,
}

impl From<postcard::Error> for Error {
    fn from(e: postcard::Error) -> Self {
        use postcard::Error as P;
        Error::Postcard(match e {
            P::DeserializeUnexpectedEnd => Decode::UnexpectedEnd,
            P::DeserializeBadVarint => Decode::BadVarint,
            P::DeserializeBadBool => Decode::BadBool,
            P::DeserializeBadUtf8 | P::DeserializeBadChar => Decode::BadUtf8,
            P::DeserializeBadOption => Decode::BadOption,
            // serde reports an unknown variant index through its `custom` hook, hence SerdeDeCustom too.
            P::DeserializeBadEnum => Decode::BadEnum,
            P::SerdeDeCustom | P::DeserializeBadEncoding => Decode::Invalid,
            _ => Decode::Other,
        })
    }
}

impl fmt::Display for Decode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Decode::UnexpectedEnd => "payload ends inside a field",
            Decode::BadVarint => "malformed varint",
            Decode::BadBool => "bool byte is not 0 or 1",
            Decode::BadUtf8 => "string is not UTF-8",
            Decode::BadOption => "option tag is not 0 or 1",
            Decode::BadEnum => "unknown enum discriminant",
            Decode::Invalid => {
                "value rejected by the schema (unknown variant or sequence too long)"
            }
            Decode::NonCanonical => "not the canonical (shortest) encoding",
            Decode::Other => "postcard failure",
        })
    }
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
            Error::BadMagic => f.write_str("bad magic: not this kind of STGT file"),
            Error::UnsupportedVersion(v) => {
                write!(
                    f,
                    "unsupported format version {v}: rebuild the file with this tool version"
                )
            }
            Error::CrcMismatch { expected, actual } => write!(
                f,
                "payload CRC32 mismatch: header says {expected:#010x}, payload has {actual:#010x}"
            ),
            Error::TrailingBytes { offset, extra } => {
                write!(
                    f,
                    "{extra} unexpected bytes after the payload at byte {offset}"
                )
            }
            Error::Postcard(kind) => write!(f, "payload decode failed: {kind}"),
            Error::CapacityExceeded { needed, max } => {
                write!(f, "capacity exceeded: needs {needed}, at most {max}")
            }
            Error::OutOfRange { field, value } => {
                write!(f, "config field `{field}` out of range: {value}")
            }
            Error::Shape {
                what,
                index,
                expected,
                actual,
            } => write!(
                f,
                "{what} #{index}: expected length {expected}, found {actual}"
            ),
            Error::Duplicate { what, index } => {
                write!(f, "{what} #{index} is a duplicate or out of order")
            }
            Error::NonFinite { what, index } => {
                write!(f, "{what} #{index} is not a finite (positive) number")
            }
            Error::Unsigned => f.write_str(
                "refused: the file is not signed, and this device accepts only signed files",
            ),
            Error::WrongKey { found, trusted } => write!(
                f,
                "refused: signed by key {found}, not by this device's key {trusted}"
            ),
            Error::BadSignature => f.write_str(
                "refused: the signature does not match the file's bytes (changed after signing)",
            ),
            Error::Rollback { version, minimum } => write!(
                f,
                "refused: content version {version} is older than {minimum}, the lowest this device accepts"
            ),
            Error::InvalidAvatar { field, index } => {
                write!(f, "invalid avatar: {field} at entry #{index}")
            }
            Error::InvalidFont { field, index } => {
                write!(f, "invalid font: {field} at glyph #{index}")
            }
        }
    }
}

impl core::error::Error for Error {}
