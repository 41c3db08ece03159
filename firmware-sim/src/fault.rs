//! Fault injection (STYLE.md, after smoltcp's `FaultInjector`): the damage flash, storage and transfers
//! really do to a model file — cut short, single bits flipped — applied to the embedded model. Each must
//! give the typed error of the field it hits, never a panic and never a silently accepted file.
//!
//! Expectations are derived by hand from the envelope layout (SPEC: magic 0..4, version 4..6, payload
//! length 6..10, CRC32 10..14, payload 14..). Undersized working buffers join this module when
//! stgt-core's decoder reports its buffer sizes (issue 4); the model view itself takes no caller buffer.

use stgt_weights::envelope::{self, HEADER_LEN};
use stgt_weights::model::{MAGIC, VERSION};
use stgt_weights::{Error, ModelView};

use crate::MODEL;

const VERSION_AT: usize = 4;
const LENGTH_AT: usize = 6;
const CRC_AT: usize = 10;
const _: () = assert!(HEADER_LEN == 14);

fn le_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

/// `bytes` with bit `bit` (0 = least significant bit of byte 0) inverted.
fn flipped(bytes: &[u8], bit: usize) -> Vec<u8> {
    let mut out = bytes.to_vec();
    out[bit / 8] ^= 1 << (bit % 8);
    out
}

/// Position of `inner` within `outer`, which it must be a sub-slice of (the view is zero-copy).
fn offset_in(outer: &[u8], inner: &[u8]) -> usize {
    let at = inner.as_ptr() as usize - outer.as_ptr() as usize;
    assert!(at + inner.len() <= outer.len());
    at
}

#[test]
fn the_embedded_model_loads_into_its_static_once() {
    let first = crate::load(MODEL).unwrap();
    let again = crate::load(MODEL).unwrap();
    assert!(std::ptr::eq(first, again));
    // The sample model of stgt-weights: 5 joints, 4 glosses, 4 tensors.
    assert_eq!(first.config().joints, 5);
    assert_eq!(first.vocab().len(), 4);
    assert_eq!(first.tensors().len(), 4);
}

#[test]
fn every_truncation_is_reported_at_the_field_it_cuts() {
    let payload_len = MODEL.len() - HEADER_LEN;
    for len in 0..MODEL.len() {
        let (offset, needed) = match len {
            0..4 => (0, 4),
            4..6 => (VERSION_AT, 2),
            6..10 => (LENGTH_AT, 4),
            10..14 => (CRC_AT, 4),
            _ => (HEADER_LEN, payload_len),
        };
        assert_eq!(
            ModelView::parse(&MODEL[..len]),
            Err(Error::Truncated { offset, needed }),
            "cut to {len} bytes"
        );
    }
}

#[test]
fn every_single_bit_flip_is_caught_by_the_field_it_hits() {
    let len = le_u32(MODEL, LENGTH_AT);
    let crc = le_u32(MODEL, CRC_AT);
    for bit in 0..MODEL.len() * 8 {
        let bad = flipped(MODEL, bit);
        let byte = bit / 8;
        // The bit's weight within the little-endian field it falls in.
        let weight = |field_at: usize| 1u32 << ((byte - field_at) * 8 + bit % 8);
        let expected = match byte {
            0..4 => Error::BadMagic,
            4..6 => Error::UnsupportedVersion(VERSION ^ weight(VERSION_AT) as u16),
            6..10 => {
                let claimed = (len ^ weight(LENGTH_AT)) as usize;
                if claimed > len as usize {
                    Error::Truncated {
                        offset: HEADER_LEN,
                        needed: claimed,
                    }
                } else {
                    Error::TrailingBytes {
                        offset: HEADER_LEN + claimed,
                        extra: len as usize - claimed,
                    }
                }
            }
            10..14 => Error::CrcMismatch {
                expected: crc ^ weight(CRC_AT),
                actual: crc,
            },
            _ => Error::CrcMismatch {
                expected: crc,
                actual: envelope::crc32(&bad[HEADER_LEN..]),
            },
        };
        assert_eq!(ModelView::parse(&bad), Err(expected), "bit {bit}");
    }
}

/// Flips every payload bit and re-seals the envelope with a correct CRC, so only the payload
/// validation stands between the damage and the decoder. No flip may panic; a flip inside int8 tensor
/// data is a valid (different) model and must be accepted with exactly that bit changed in place; an
/// accepted mutant must answer every accessor.
#[test]
fn resealed_payload_flips_are_validated_without_panics() {
    let good = ModelView::parse(MODEL).unwrap();
    let payload = &MODEL[HEADER_LEN..];
    // Payload-relative byte ranges of int8 data, where every byte value is legal, with their tensors.
    let free: Vec<(usize, usize, &str)> = good
        .tensors()
        .filter(|t| t.dtype() == stgt_weights::DType::I8)
        .map(|t| {
            let at = offset_in(MODEL, t.data()) - HEADER_LEN;
            (at, at + t.data().len(), t.name())
        })
        .collect();
    assert!(!free.is_empty());

    let (mut accepted, mut rejected) = (0, 0);
    for bit in 0..payload.len() * 8 {
        let file = envelope::seal(MAGIC, VERSION, &flipped(payload, bit));
        let hit = free.iter().find(|&&(a, b, _)| (a..b).contains(&(bit / 8)));
        match ModelView::parse(&file) {
            Ok(view) => {
                accepted += 1;
                for j in 0..view.config().joints {
                    assert_eq!(
                        view.pe_row(j).unwrap().len(),
                        usize::from(view.config().pe_k)
                    );
                }
                for t in view.tensors() {
                    assert_eq!(view.tensor(t.name()).unwrap().data(), t.data());
                    assert_eq!(t.data().len(), t.elements() * t.dtype().size());
                }
                for (id, gloss) in view.vocab().iter().enumerate() {
                    assert_eq!(view.gloss_id(gloss), Some(id as u16), "bit {bit}");
                }
                if let Some(&(start, _, name)) = hit {
                    // The view reads the damaged bytes in place: its tensor differs by exactly that bit.
                    let was = good.tensor(name).unwrap().data();
                    let now = view.tensor(name).unwrap().data();
                    let diff: Vec<u8> = was.iter().zip(now).map(|(a, b)| a ^ b).collect();
                    let mut want = vec![0u8; was.len()];
                    want[bit / 8 - start] = 1 << (bit % 8);
                    assert_eq!(diff, want, "bit {bit}");
                }
            }
            Err(_) => {
                rejected += 1;
                assert!(
                    hit.is_none(),
                    "int8 data flip at payload bit {bit} rejected"
                );
            }
        }
    }
    // Both outcomes occur: the sample's int8 data (160 bytes) accepts, its config and tables reject.
    assert!(accepted >= free.iter().map(|(a, b, _)| (b - a) * 8).sum::<usize>());
    assert!(rejected > 0);
}
