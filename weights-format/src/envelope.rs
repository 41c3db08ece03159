//! The envelope every STGT file shares: magic, format version, payload length, CRC32, payload.
//!
//! | offset | size | field                                   |
//! |-------:|-----:|-----------------------------------------|
//! | 0      | 4    | magic (`STGM` model, `STGA` avatar, `STGF` font) |
//! | 4      | 2    | format version, u16 little-endian       |
//! | 6      | 4    | payload length `n`, u32 little-endian   |
//! | 10     | 4    | CRC32 (IEEE) of the payload, u32 LE     |
//! | 14     | n    | postcard payload                        |
//!
//! A **sealed** file (format version 3 of either kind: version 2's payload, then a seal) continues
//! after the payload with a fixed trailer of [`SEAL_LEN`] bytes:
//!
//! | offset   | size | field                                                        |
//! |---------:|-----:|--------------------------------------------------------------|
//! | 14+n     | 4    | content version, u32 LE (monotonic: what rollback protection compares) |
//! | 18+n     | 8    | key id: the first 8 bytes of SHA-512 of the signer's public key |
//! | 26+n     | 64   | Ed25519 signature (RFC 8032) over every byte before it        |
//!
//! [`open`] and [`open_file`] never panic and never allocate: any byte string gives either the
//! payload slice or a typed [`Error`]. The file must end exactly at the payload's end (or the seal's),
//! so a flipped length bit cannot silently hide bytes. The CRC is the reflected IEEE 802.3
//! polynomial (zlib's `crc32`). Opening a sealed file checks its framing only; whether its signature
//! is trusted is [`crate::signed::verify`]'s question.

use crate::Error;

/// File kind tag of the model file.
pub const MAGIC_MODEL: [u8; 4] = *b"STGM";
/// File kind tag of the avatar file.
pub const MAGIC_AVATAR: [u8; 4] = *b"STGA";
/// File kind tag of the caption font file.
pub const MAGIC_FONT: [u8; 4] = *b"STGF";

const MAGIC_LEN: usize = 4;
const VERSION_LEN: usize = 2;
const LENGTH_LEN: usize = 4;
const CRC_LEN: usize = 4;
const VERSION_AT: usize = MAGIC_LEN;
const LENGTH_AT: usize = VERSION_AT + VERSION_LEN;
const CRC_AT: usize = LENGTH_AT + LENGTH_LEN;

/// Bytes before the payload.
pub const HEADER_LEN: usize = CRC_AT + CRC_LEN;

/// Bytes of the content version in a seal.
pub const CONTENT_VERSION_LEN: usize = 4;
/// Bytes of the key id in a seal.
pub const KEY_ID_LEN: usize = 8;
/// Bytes of the Ed25519 signature that ends a sealed file.
pub const SIGNATURE_LEN: usize = 64;
/// Bytes of the seal that follows the payload of a sealed file.
pub const SEAL_LEN: usize = CONTENT_VERSION_LEN + KEY_ID_LEN + SIGNATURE_LEN;

const _: () = assert!(SEAL_LEN == 76, "SPEC.md documents a 76-byte seal");

/// The versions a reader of one file kind accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Format {
    /// File kind tag.
    pub magic: [u8; 4],
    /// Format version of a plain file (envelope and payload, nothing after it).
    pub version: u16,
    /// Format version of a sealed file: the same payload schema, then a seal.
    pub sealed_version: u16,
}

/// A sealed file's trailer, framed but not yet trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seal<'a> {
    /// The content version the signer gave the file.
    pub content_version: u32,
    /// Which key signed it (see [`crate::signed::KeyId::of`]).
    pub key_id: [u8; KEY_ID_LEN],
    /// The Ed25519 signature.
    pub signature: &'a [u8; SIGNATURE_LEN],
    /// Every byte the signature covers: header, payload, content version and key id.
    pub signed: &'a [u8],
}

/// What [`open_file`] found: the payload, and the seal if the file is sealed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Opened<'a> {
    /// The postcard payload.
    pub payload: &'a [u8],
    /// The seal of a sealed file; `None` for a plain one.
    pub seal: Option<Seal<'a>>,
}

const _: () = assert!(HEADER_LEN == 14, "SPEC.md documents a 14-byte header");
const _: () = assert!(size_of::<u16>() == VERSION_LEN && size_of::<u32>() == LENGTH_LEN);
const _: () = assert!(size_of::<u32>() == CRC_LEN);

/// CRC-32/ISO-HDLC, the one zlib's `crc32` computes; the `crc` crate's 256-entry table lives in
/// flash and is built at compile time.
const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// CRC32 (IEEE 802.3, reflected, init and final XOR `0xFFFF_FFFF`): `crc32(b"123456789") == 0xCBF4_3926`.
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// Reads `N` bytes at `at`, or says which field is missing.
fn field<const N: usize>(bytes: &[u8], at: usize) -> Result<[u8; N], Error> {
    bytes
        .get(at..at.saturating_add(N))
        .and_then(|s| <[u8; N]>::try_from(s).ok())
        .ok_or(Error::Truncated {
            offset: at,
            needed: N,
        })
}

/// Checks the envelope of a plain file of kind `magic` and format `supported_version` and returns
/// its payload.
///
/// Order of checks (so the first problem found is the one reported): magic, version, payload length
/// against the file length, then the CRC.
pub fn open(bytes: &[u8], magic: [u8; 4], supported_version: u16) -> Result<&[u8], Error> {
    let format = Format {
        magic,
        version: supported_version,
        sealed_version: supported_version,
    };
    open_framed(bytes, &format, 0).map(|(payload, _)| payload)
}

/// Checks the envelope of a plain or sealed file of `format` and returns its payload and seal.
///
/// Order of checks: magic, version, payload length (and the seal's) against the file length, then
/// the CRC. The signature is not checked here.
pub fn open_file<'a>(bytes: &'a [u8], format: &Format) -> Result<Opened<'a>, Error> {
    let sealed = field::<VERSION_LEN>(bytes, VERSION_AT)
        .is_ok_and(|v| u16::from_le_bytes(v) == format.sealed_version)
        && format.sealed_version != format.version;
    let trailer_len = if sealed { SEAL_LEN } else { 0 };
    let (payload, trailer) = open_framed(bytes, format, trailer_len)?;
    if !sealed {
        return Ok(Opened {
            payload,
            seal: None,
        });
    }
    // open_framed checked the file holds the whole seal, so this never saturates.
    let signed_len = bytes.len().saturating_sub(SIGNATURE_LEN);
    let content_version = field::<CONTENT_VERSION_LEN>(trailer, 0)?;
    let key_id = field::<KEY_ID_LEN>(trailer, CONTENT_VERSION_LEN)?;
    let signature = bytes
        .get(signed_len..)
        .and_then(|s| <&[u8; SIGNATURE_LEN]>::try_from(s).ok())
        .ok_or(Error::Truncated {
            offset: signed_len,
            needed: SIGNATURE_LEN,
        })?;
    Ok(Opened {
        payload,
        seal: Some(Seal {
            content_version: u32::from_le_bytes(content_version),
            key_id,
            signature,
            signed: bytes.get(..signed_len).unwrap_or(&[]),
        }),
    })
}

/// The shared framing: magic, either version of `format`, a payload of the stated length followed by
/// exactly `trailer_len` bytes, the CRC. Returns the payload and the trailer.
fn open_framed<'a>(
    bytes: &'a [u8],
    format: &Format,
    trailer_len: usize,
) -> Result<(&'a [u8], &'a [u8]), Error> {
    if field::<MAGIC_LEN>(bytes, 0)? != format.magic {
        return Err(Error::BadMagic);
    }
    let version = u16::from_le_bytes(field(bytes, VERSION_AT)?);
    if version != format.version && version != format.sealed_version {
        return Err(Error::UnsupportedVersion(version));
    }
    let len = u32::from_le_bytes(field(bytes, LENGTH_AT)?);
    let expected = u32::from_le_bytes(field(bytes, CRC_AT)?);
    // A length beyond the address space can never be present: report it as truncation.
    let len = usize::try_from(len).unwrap_or(usize::MAX);
    let rest = bytes.get(HEADER_LEN..).unwrap_or(&[]);
    let framed = len.saturating_add(trailer_len);
    if rest.len() < framed {
        return Err(Error::Truncated {
            offset: HEADER_LEN,
            needed: framed,
        });
    }
    if rest.len() > framed {
        return Err(Error::TrailingBytes {
            offset: HEADER_LEN.saturating_add(framed),
            extra: rest.len() - framed,
        });
    }
    let (payload, trailer) = rest.split_at(len);
    let actual = crc32(payload);
    if actual != expected {
        return Err(Error::CrcMismatch { expected, actual });
    }
    Ok((payload, trailer))
}

/// Frames `payload` as a file of kind `magic` and format `version`.
///
/// A payload longer than `u32::MAX` bytes cannot be framed; its length field saturates and the
/// result is rejected by [`open`] (writers check the size first and return
/// [`Error::CapacityExceeded`]).
#[cfg(any(test, feature = "std"))]
pub fn seal(magic: [u8; 4], version: u16, payload: &[u8]) -> Vec<u8> {
    let len = u32::try_from(payload.len()).unwrap_or(u32::MAX);
    let mut out = Vec::with_capacity(HEADER_LEN.saturating_add(payload.len()));
    out.extend_from_slice(&magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&crc32(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_matches_the_standard_check_values() {
        // Check value from the CRC catalogue (CRC-32/ISO-HDLC) and zlib's crc32("") == 0.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    #[test]
    fn seal_writes_the_documented_header() {
        let file = seal(*b"ABCD", 0x0102, b"123456789");
        assert_eq!(
            &file[..HEADER_LEN],
            &[
                b'A', b'B', b'C', b'D', 0x02, 0x01, 9, 0, 0, 0, 0x26, 0x39, 0xF4, 0xCB
            ]
        );
        assert_eq!(&file[HEADER_LEN..], b"123456789");
        assert_eq!(open(&file, *b"ABCD", 0x0102), Ok(&b"123456789"[..]));
    }

    #[test]
    fn empty_payload_opens() {
        let file = seal(MAGIC_MODEL, 1, &[]);
        assert_eq!(file.len(), HEADER_LEN);
        assert_eq!(open(&file, MAGIC_MODEL, 1), Ok(&[][..]));
    }

    #[test]
    fn each_header_problem_has_its_error() {
        let file = seal(MAGIC_MODEL, 3, b"payload");
        assert_eq!(open(&file, MAGIC_AVATAR, 3), Err(Error::BadMagic));
        assert_eq!(
            open(&file, MAGIC_MODEL, 2),
            Err(Error::UnsupportedVersion(3))
        );

        let mut longer = file.clone();
        longer.push(0);
        assert_eq!(
            open(&longer, MAGIC_MODEL, 3),
            Err(Error::TrailingBytes {
                offset: HEADER_LEN + 7,
                extra: 1
            })
        );

        let mut flipped = file.clone();
        flipped[HEADER_LEN] ^= 1;
        assert!(matches!(
            open(&flipped, MAGIC_MODEL, 3),
            Err(Error::CrcMismatch { expected, .. }) if expected == crc32(b"payload")
        ));

        let mut huge = file.clone();
        huge[LENGTH_AT..CRC_AT].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            open(&huge, MAGIC_MODEL, 3),
            Err(Error::Truncated {
                offset: HEADER_LEN,
                needed: u32::MAX as usize
            })
        );
    }

    #[test]
    fn every_truncation_is_a_typed_error() {
        let file = seal(MAGIC_MODEL, 1, b"some payload bytes");
        for cut in 0..file.len() {
            let r = open(&file[..cut], MAGIC_MODEL, 1);
            assert!(
                matches!(r, Err(Error::Truncated { .. })),
                "cut {cut}: {r:?}"
            );
        }
    }
}
