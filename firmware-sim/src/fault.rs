//! Fault injection (STYLE.md, after smoltcp's `FaultInjector`): the damage flash, storage and transfers
//! really do to a model file — cut short, single bits flipped — and undersized working memory. Each must
//! give the typed error of the field it hits, never a panic and never a silently accepted file.
//!
//! Every cut and every bit flip is tried, so the file is stgt-weights' sample model (a few hundred
//! bytes, one tensor of each dtype) rather than the embedded one (hundreds of kilobytes, whose
//! payload is the same format and whose envelope and CRC are the same code). Expectations are derived
//! by hand from the envelope layout (SPEC: magic 0..4, version 4..6, payload length 6..10, CRC32
//! 10..14, payload 14..).

use stgt_firmware::sign;
use stgt_weights::envelope::{self, HEADER_LEN, SEAL_LEN};
use stgt_weights::model::{MAGIC, SEALED_VERSION, VERSION};
use stgt_weights::{Error, ModelView};

use crate::MODEL;

/// The sample model's bytes, written once.
fn sample() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| stgt_weights::ModelFile::sample().to_bytes().unwrap())
}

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
    // The bundled default model: the 50-joint skeleton and the German fingerspelling letters.
    assert_eq!(usize::from(first.config().joints), stgt_core::graph::JOINTS);
    for letter in ["A", "B", "Z", "Ä", "Ö", "Ü"] {
        assert!(first.gloss_id(letter).is_some(), "{letter}");
    }
}

#[test]
fn every_truncation_is_reported_at_the_field_it_cuts() {
    let model = sample();
    let payload_len = model.len() - HEADER_LEN;
    for len in 0..model.len() {
        let (offset, needed) = match len {
            0..4 => (0, 4),
            4..6 => (VERSION_AT, 2),
            6..10 => (LENGTH_AT, 4),
            10..14 => (CRC_AT, 4),
            _ => (HEADER_LEN, payload_len),
        };
        assert_eq!(
            ModelView::parse(&model[..len]),
            Err(Error::Truncated { offset, needed }),
            "cut to {len} bytes"
        );
    }
}

#[test]
fn every_single_bit_flip_is_caught_by_the_field_it_hits() {
    let model = sample();
    let len = le_u32(model, LENGTH_AT);
    let crc = le_u32(model, CRC_AT);
    for bit in 0..model.len() * 8 {
        let bad = flipped(model, bit);
        let byte = bit / 8;
        // The bit's weight within the little-endian field it falls in.
        let weight = |field_at: usize| 1u32 << ((byte - field_at) * 8 + bit % 8);
        let expected = match byte {
            0..4 => Error::BadMagic,
            4..6 => match VERSION ^ weight(VERSION_AT) as u16 {
                // 2 → 3 names the sealed form, whose 76-byte seal is missing.
                SEALED_VERSION => Error::Truncated {
                    offset: HEADER_LEN,
                    needed: len as usize + SEAL_LEN,
                },
                v => Error::UnsupportedVersion(v),
            },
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
    let model = sample();
    let good = ModelView::parse(model).unwrap();
    let payload = &model[HEADER_LEN..];
    // Payload-relative byte ranges of int8 data, where every byte value is legal, with their tensors.
    let free: Vec<(usize, usize, &str)> = good
        .tensors()
        .filter(|t| t.dtype() == stgt_weights::DType::I8)
        .map(|t| {
            let at = offset_in(model, t.data()) - HEADER_LEN;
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

/// Working memory one element short of the model's own plan, in either buffer, is a typed error
/// before anything is decoded; the exact plan decodes.
#[test]
fn undersized_decoder_buffers_are_refused() {
    use stgt_core::decode::{Decoder, MemoryPlan};
    let view = crate::load(MODEL).unwrap();
    let glosses = [1u16, 2, 3];
    let plan = MemoryPlan::for_model(view, glosses.len()).unwrap();
    let mut f = vec![0f32; plan.f32_words];
    let mut i = vec![0i8; plan.i8_bytes];
    let short_f = plan.f32_words - 1;
    let err = Decoder::start(view, &glosses, &mut f[..short_f], &mut i).unwrap_err();
    assert!(
        matches!(err, stgt_core::Error::CapacityExceeded { .. }),
        "{err:?}"
    );
    let short_i = plan.i8_bytes - 1;
    let err = Decoder::start(view, &glosses, &mut f, &mut i[..short_i]).unwrap_err();
    assert!(
        matches!(err, stgt_core::Error::CapacityExceeded { .. }),
        "{err:?}"
    );
    let mut dec = Decoder::start(view, &glosses, &mut f, &mut i).unwrap();
    let mut frame = [[0f32; 3]; stgt_core::graph::JOINTS];
    assert!(dec.next_frame(&mut frame).unwrap().is_some());
}

/// The firmware's word decodes deterministically in its static-sized storage; a word longer than
/// its gloss capacity and a letter the model does not know are typed errors.
#[test]
fn the_firmware_word_signs_deterministically_and_bad_words_are_refused() {
    let view = crate::load(MODEL).unwrap();
    let mut storage = Box::new(sign::Storage::new());
    let a = sign::sign(view, sign::WORD, &mut storage).unwrap();
    let b = sign::sign(view, sign::WORD, &mut storage).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.glosses, sign::WORD.chars().count());
    assert!(a.frames >= 1 && a.frames <= sign::MAX_FRAMES);
    assert!(a.counter.is_finite() && a.wrist_travel.is_finite());
    let long = "A".repeat(sign::MAX_GLOSSES + 1);
    assert!(matches!(
        sign::sign(view, &long, &mut storage),
        Err(stgt_core::Error::CapacityExceeded { .. })
    ));
    assert_eq!(
        sign::sign(view, "B@", &mut storage),
        Err(stgt_core::Error::UnknownLetter { letter: '@', at: 1 })
    );
    // Case-insensitive, and ß one letter: the simulator once budgeted STRASSE for Straße.
    let mut ids = [0u16; sign::MAX_GLOSSES];
    let n = sign::glosses(view, None, "Straße", &mut ids).unwrap();
    let names: Vec<&str> = ids[..n].iter().map(|&i| view.gloss(i).unwrap()).collect();
    assert_eq!(names, ["S", "T", "R", "A", "ß", "E"]);
    let lower = sign::sign(view, "berlin", &mut storage).unwrap();
    assert_eq!(lower, a);
}

/// The device speller with a language: the language token first, then the language's letters,
/// case-insensitively and longest first (Spanish `LL` is one letter, `L` another); a letter or
/// language the model lacks, or plain spelling of a model whose letters are named by language,
/// is a typed error.
#[test]
fn words_are_spelled_in_a_language_of_a_model_of_several() {
    static MULTI: &[u8] = include_bytes!("../../models/multi.stgt");
    let view = ModelView::parse(MULTI).unwrap();
    let mut ids = [0u16; sign::MAX_GLOSSES];
    let names =
        |ids: &[u16]| -> Vec<&str> { ids.iter().map(|&i| view.gloss(i).unwrap()).collect() };
    let n = sign::glosses(&view, Some("ssp"), "Llanes", &mut ids).unwrap();
    assert_eq!(
        names(&ids[..n]),
        ["<ssp>", "ssp:LL", "ssp:A", "ssp:N", "ssp:E", "ssp:S"]
    );
    let n = sign::glosses(&view, Some("gsg"), "köln", &mut ids).unwrap();
    assert_eq!(
        names(&ids[..n]),
        ["<gsg>", "gsg:K", "gsg:Ö", "gsg:L", "gsg:N"]
    );
    let n = sign::glosses(&view, Some("gss"), "Λαμια", &mut ids).unwrap();
    assert_eq!(n, 6);
    // Turkish: i is the dotted İ, ı the dotless I (the host speller's folding); "izmir" was
    // spelled with the dotless I on the device.
    for (word, want) in [
        (
            "izmir",
            ["<tsm>", "tsm:İ", "tsm:Z", "tsm:M", "tsm:İ", "tsm:R"],
        ),
        (
            "İZMİR",
            ["<tsm>", "tsm:İ", "tsm:Z", "tsm:M", "tsm:İ", "tsm:R"],
        ),
        (
            "ırmak",
            ["<tsm>", "tsm:I", "tsm:R", "tsm:M", "tsm:A", "tsm:K"],
        ),
    ] {
        let n = sign::glosses(&view, Some("tsm"), word, &mut ids).unwrap();
        assert_eq!(names(&ids[..n]), want, "{word}");
    }
    // Greek Ο is not in the lexicon (its recording is not a letter clip); in "ΛΑΜΙΟ" it is the
    // fifth letter. A language without a token, and plain spelling of letters named by language,
    // fail as plainly.
    let unknown = |letter, at| Err(stgt_core::Error::UnknownLetter { letter, at });
    for (language, word, error) in [
        (Some("gss"), "Ολυμπος", unknown('Ο', 0)),
        (Some("gss"), "ΛΑΜΙΟ", unknown('Ο', 4)),
        (Some("xx"), "Roma", Err(stgt_core::Error::UnknownLanguage)),
        (None, "ROMA", unknown('R', 0)),
    ] {
        assert_eq!(
            sign::glosses(&view, language, word, &mut ids),
            error,
            "{language:?} {word}"
        );
    }
    let long = "A".repeat(sign::MAX_GLOSSES);
    assert!(matches!(
        sign::glosses(&view, Some("ase"), &long, &mut ids),
        Err(stgt_core::Error::CapacityExceeded { .. })
    ));
    let mut storage = Box::new(sign::Storage::new());
    let (f, i) = storage.parts();
    let mut blocks = stgt_core::decode::DecoderStorage::new();
    let signed = sign::sign_in(&view, &mut blocks, Some("ase"), "ROMA", f, i, &mut |_| {}).unwrap();
    assert_eq!(signed.glosses, 5);
    assert!(signed.ended && signed.frames > 4);
}
