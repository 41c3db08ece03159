//! Signed files: who may load a model or avatar, and no older one than the device runs.
//!
//! A device holds a [`Trust`] policy: either an operator's Ed25519 public key and the lowest content
//! version it still accepts, or [`Trust::Unverified`] (a build without a key, which must say so).
//! [`verify`] answers, before any parsing of the payload, whether a file may load:
//!
//! 1. the envelope frames (magic, version, lengths, CRC: [`crate::envelope::open_file`]);
//! 2. with a key: the file is sealed ([`Error::Unsigned`] otherwise), by that key
//!    ([`Error::WrongKey`], compared by key id), with a valid signature over header, payload, content
//!    version and key id ([`Error::BadSignature`]), and its content version is not below the
//!    policy's minimum ([`Error::Rollback`]). The version is read only after the signature holds,
//!    so a forged version can never pass.
//!
//! Verification is [`ed25519_compact`] (pure Rust, `no_std`, no heap, constant-time, a small
//! footprint), over the file as it lies in flash: nothing is copied. It never panics.

use crate::Error;
use crate::envelope::{self, Format, KEY_ID_LEN};

/// Bytes of an Ed25519 public key.
pub const PUBLIC_KEY_LEN: usize = 32;

/// A key's short name: the first 8 bytes of SHA-512 of its public key, as a seal stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KeyId(pub [u8; KEY_ID_LEN]);

impl KeyId {
    /// The id of `public_key`.
    pub fn of(public_key: &[u8; PUBLIC_KEY_LEN]) -> KeyId {
        let digest = ed25519_compact::sha512::Hash::hash(public_key);
        let mut id = [0u8; KEY_ID_LEN];
        for (d, s) in id.iter_mut().zip(digest.iter()) {
            *d = *s;
        }
        KeyId(id)
    }
}

impl core::fmt::Display for KeyId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        self.0.iter().try_for_each(|b| write!(f, "{b:02x}"))
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for KeyId {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(f, "{=[u8]:02x}", self.0)
    }
}

/// What a device accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trust {
    /// Only files sealed by `public_key` with a content version of at least `min_version`.
    Key {
        /// The operator's Ed25519 public key (a const the integrator sets).
        public_key: [u8; PUBLIC_KEY_LEN],
        /// The lowest content version still accepted: the running one, so nothing older loads.
        min_version: u32,
    },
    /// Any well-framed file, sealed or not: a build without a key, which runs unverified.
    Unverified,
}

impl Trust {
    /// The policy of a device built with `public_key`, accepting any content version.
    pub const fn key(public_key: [u8; PUBLIC_KEY_LEN]) -> Trust {
        Trust::Key {
            public_key,
            min_version: 0,
        }
    }

    /// The same policy, refusing content versions below `min_version`.
    pub const fn at_least(self, min_version: u32) -> Trust {
        match self {
            Trust::Key { public_key, .. } => Trust::Key {
                public_key,
                min_version,
            },
            Trust::Unverified => Trust::Unverified,
        }
    }
}

/// What [`verify`] established about a file that may load.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Verified {
    /// Sealed by the trusted key, at this content version.
    Signed {
        /// The signer's key id.
        key_id: KeyId,
        /// The file's content version.
        content_version: u32,
    },
    /// The policy is [`Trust::Unverified`]: framing and CRC hold, nothing more was checked.
    Unverified,
}

/// Decides whether `file`, of `format`, may load under `trust` (the module doc lists the order).
pub fn verify(file: &[u8], format: &Format, trust: &Trust) -> Result<Verified, Error> {
    let opened = envelope::open_file(file, format)?;
    let Trust::Key {
        public_key,
        min_version,
    } = *trust
    else {
        return Ok(Verified::Unverified);
    };
    let seal = opened.seal.ok_or(Error::Unsigned)?;
    let trusted = KeyId::of(&public_key);
    if seal.key_id != trusted.0 {
        return Err(Error::WrongKey {
            found: KeyId(seal.key_id),
            trusted,
        });
    }
    let signature = ed25519_compact::Signature::new(*seal.signature);
    ed25519_compact::PublicKey::new(public_key)
        .verify(seal.signed, &signature)
        .map_err(|_| Error::BadSignature)?;
    if seal.content_version < min_version {
        return Err(Error::Rollback {
            version: seal.content_version,
            minimum: min_version,
        });
    }
    Ok(Verified::Signed {
        key_id: trusted,
        content_version: seal.content_version,
    })
}

/// Seals `file` (plain or already sealed, of `format`) with the Ed25519 key whose 32-byte seed is
/// `seed`, at `content_version`; an existing seal is replaced. Deterministic (RFC 8032 signing).
#[cfg(any(test, feature = "std"))]
pub fn seal(
    file: &[u8],
    format: &Format,
    seed: &[u8; 32],
    content_version: u32,
) -> Result<Vec<u8>, Error> {
    let payload = envelope::open_file(file, format)?.payload;
    let pair = ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(*seed));
    let mut out = envelope::seal(format.magic, format.sealed_version, payload);
    out.extend_from_slice(&content_version.to_le_bytes());
    out.extend_from_slice(&KeyId::of(&pair.pk).0);
    let signature = pair.sk.sign(&out, None);
    out.extend_from_slice(signature.as_ref());
    Ok(out)
}

/// The public key of the Ed25519 key whose seed is `seed`.
#[cfg(any(test, feature = "std"))]
pub fn public_key(seed: &[u8; 32]) -> [u8; PUBLIC_KEY_LEN] {
    *ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(*seed)).pk
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envelope::{HEADER_LEN, SEAL_LEN, SIGNATURE_LEN};

    const FORMAT: Format = Format {
        magic: *b"TEST",
        version: 2,
        sealed_version: 3,
    };

    fn hex<const N: usize>(s: &str) -> [u8; N] {
        let mut out = [0u8; N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap();
        }
        out
    }

    /// RFC 8032 §7.1, TESTs 1–3: secret key (seed), public key, message, signature.
    const RFC8032: [(&str, &str, &[u8], &str); 3] = [
        (
            "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60",
            "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a",
            b"",
            "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b",
        ),
        (
            "4ccd089b28ff96da9db6c346ec114e0f5b8a319f35aba624da8cf6ed4fb8a6fb",
            "3d4017c3e843895a92b70aa74d1b7ebc9c982ccf2ec4968cc0cd55f12af4660c",
            &[0x72],
            "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da085ac1e43e15996e458f3613d0f11d8c387b2eaeb4302aeeb00d291612bb0c00",
        ),
        (
            "c5aa8df43f9f837bedb7442f31dcb7b166d38535076f094b85ce3a2e0b4458f7",
            "fc51cd8e6218a1a38da47ed00230f0580816ed13ba3303ac5deb911548908025",
            &[0xaf, 0x82],
            "6291d657deec24024827e69c3abe01a30ce548a284743a445e3680d7db5ac3ac18ff9b538d16f290ae67f760984dc6594a7c15e9716ed28dc027beceea1ec40a",
        ),
    ];

    #[test]
    fn rfc8032_vectors_sign_and_verify_through_the_crate() {
        for (i, (seed, pk, msg, sig)) in RFC8032.iter().enumerate() {
            let seed = hex::<32>(seed);
            let pair = ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(seed));
            assert_eq!(*pair.pk, hex::<32>(pk), "test {}: public key", i + 1);
            assert_eq!(public_key(&seed), hex::<32>(pk));
            let expected = hex::<64>(sig);
            assert_eq!(
                *pair.sk.sign(msg, None),
                expected,
                "test {}: signature",
                i + 1
            );
            let key = ed25519_compact::PublicKey::new(hex::<32>(pk));
            let signature = ed25519_compact::Signature::new(expected);
            assert!(key.verify(msg, &signature).is_ok(), "test {}", i + 1);
            let mut flipped = expected;
            flipped[0] ^= 1;
            let bad = ed25519_compact::Signature::new(flipped);
            assert!(key.verify(msg, &bad).is_err(), "test {}: flipped", i + 1);
        }
    }

    const OPERATOR: [u8; 32] = [7; 32];
    const OTHER: [u8; 32] = [9; 32];

    fn plain() -> Vec<u8> {
        envelope::seal(FORMAT.magic, FORMAT.version, b"a payload of ours")
    }

    #[test]
    fn a_sealed_file_has_the_documented_layout_and_verifies() {
        let file = seal(&plain(), &FORMAT, &OPERATOR, 7).unwrap();
        assert_eq!(file.len(), plain().len() + SEAL_LEN);
        assert_eq!(&file[4..6], &3u16.to_le_bytes());
        let n = b"a payload of ours".len();
        assert_eq!(
            &file[HEADER_LEN + n..HEADER_LEN + n + 4],
            &7u32.to_le_bytes()
        );
        let id = KeyId::of(&public_key(&OPERATOR));
        assert_eq!(&file[HEADER_LEN + n + 4..HEADER_LEN + n + 12], &id.0);
        let opened = envelope::open_file(&file, &FORMAT).unwrap();
        assert_eq!(opened.payload, b"a payload of ours");
        let trust = Trust::key(public_key(&OPERATOR)).at_least(7);
        assert_eq!(
            verify(&file, &FORMAT, &trust),
            Ok(Verified::Signed {
                key_id: id,
                content_version: 7
            })
        );
        // Sealing again replaces the seal rather than stacking a second one.
        let resealed = seal(&file, &FORMAT, &OPERATOR, 8).unwrap();
        assert_eq!(resealed.len(), file.len());
        assert!(verify(&resealed, &FORMAT, &trust.at_least(8)).is_ok());
    }

    #[test]
    fn each_refusal_names_its_reason() {
        let trust = Trust::key(public_key(&OPERATOR)).at_least(5);
        assert_eq!(verify(&plain(), &FORMAT, &trust), Err(Error::Unsigned));

        let other = seal(&plain(), &FORMAT, &OTHER, 9).unwrap();
        assert_eq!(
            verify(&other, &FORMAT, &trust),
            Err(Error::WrongKey {
                found: KeyId::of(&public_key(&OTHER)),
                trusted: KeyId::of(&public_key(&OPERATOR)),
            })
        );

        let older = seal(&plain(), &FORMAT, &OPERATOR, 4).unwrap();
        assert_eq!(
            verify(&older, &FORMAT, &trust),
            Err(Error::Rollback {
                version: 4,
                minimum: 5
            })
        );

        // A changed payload byte with its CRC mended: only the signature can tell.
        let good = seal(&plain(), &FORMAT, &OPERATOR, 5).unwrap();
        let mut forged = good.clone();
        forged[HEADER_LEN] ^= 0x20;
        let n = forged.len() - HEADER_LEN - SEAL_LEN;
        let crc = envelope::crc32(&forged[HEADER_LEN..HEADER_LEN + n]);
        forged[10..14].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(verify(&forged, &FORMAT, &trust), Err(Error::BadSignature));

        // Raising the stored content version breaks the signature too.
        let mut bumped = good.clone();
        bumped[HEADER_LEN + n] = 200;
        assert_eq!(verify(&bumped, &FORMAT, &trust), Err(Error::BadSignature));

        // Without a key anything well framed loads, and says so.
        assert_eq!(
            verify(&plain(), &FORMAT, &Trust::Unverified),
            Ok(Verified::Unverified)
        );
        assert_eq!(
            verify(&other, &FORMAT, &Trust::Unverified),
            Ok(Verified::Unverified)
        );
    }

    #[test]
    fn every_bit_flip_and_truncation_of_a_sealed_file_is_refused() {
        let trust = Trust::key(public_key(&OPERATOR));
        let file = seal(&plain(), &FORMAT, &OPERATOR, 1).unwrap();
        for bit in 0..file.len() * 8 {
            let mut bad = file.clone();
            bad[bit / 8] ^= 1 << (bit % 8);
            assert!(verify(&bad, &FORMAT, &trust).is_err(), "bit {bit}");
        }
        for cut in 0..file.len() {
            assert!(verify(&file[..cut], &FORMAT, &trust).is_err(), "cut {cut}");
        }
        // A seal stripped off and the version set back to plain: unsigned, refused as such.
        let mut stripped = file[..file.len() - SEAL_LEN].to_vec();
        stripped[4..6].copy_from_slice(&2u16.to_le_bytes());
        assert_eq!(verify(&stripped, &FORMAT, &trust), Err(Error::Unsigned));
        assert_eq!(SIGNATURE_LEN, 64);
    }
}
