//! Interim file envelope (magic, version, payload length, CRC32), to be replaced by the shared
//! `envelope` module once it lands on main.
//!
//! Layout: `magic[4] | version u16 LE | payload_len u32 LE | crc32(payload) u32 LE | payload`.

use crate::Error;

/// Header bytes before the payload.
pub const HEADER: usize = 14;

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), bitwise: no table in flash.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = (c >> 1) ^ (0xEDB8_8320 & (c & 1).wrapping_neg());
        }
    }
    !c
}

fn field<const N: usize>(bytes: &[u8], offset: usize) -> Result<[u8; N], Error> {
    bytes
        .get(offset..offset + N)
        .and_then(|s| s.try_into().ok())
        .ok_or(Error::Truncated { offset, needed: N })
}

/// Check the envelope and return the payload.
pub fn open(bytes: &[u8], magic: [u8; 4], version: u16) -> Result<&[u8], Error> {
    let m: [u8; 4] = match field(bytes, 0) {
        Ok(m) => m,
        // A short prefix of the right magic is a truncation; anything else is not our file.
        Err(e) if magic.starts_with(bytes) => return Err(e),
        Err(_) => return Err(Error::BadMagic),
    };
    if m != magic {
        return Err(Error::BadMagic);
    }
    let v = u16::from_le_bytes(field(bytes, 4)?);
    if v != version {
        return Err(Error::UnsupportedVersion(v));
    }
    let len = u32::from_le_bytes(field(bytes, 6)?) as usize;
    let crc = u32::from_le_bytes(field(bytes, 10)?);
    let payload = bytes.get(HEADER..).unwrap_or(&[]);
    if payload.len() < len {
        return Err(Error::Truncated {
            offset: HEADER,
            needed: len,
        });
    }
    if payload.len() > len {
        return Err(Error::TrailingBytes {
            extra: payload.len() - len,
        });
    }
    let found = crc32(payload);
    if found != crc {
        return Err(Error::ChecksumMismatch {
            expected: crc,
            found,
        });
    }
    Ok(payload)
}

/// Prefix `payload` with the envelope header.
#[cfg(feature = "std")]
pub fn seal(payload: &[u8], magic: [u8; 4], version: u16) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&crc32(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn crc32_check_value() {
        // The standard check value of CRC-32/ISO-HDLC.
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
    }
}
