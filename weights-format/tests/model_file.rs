//! End-to-end properties of the model file through the public API only: exact round trip, every
//! truncation, single-bit flips, version rejection, validation beyond the CRC, capacities, and the
//! committed fuzz seeds.

use std::path::PathBuf;

use stgt_weights::envelope::{self, HEADER_LEN};
use stgt_weights::model::{self, MAX_TENSORS, MAX_VOCAB};
use stgt_weights::{Error, ModelFile, ModelSlot, ModelView, TensorData};

fn sample() -> Vec<u8> {
    ModelFile::sample().to_bytes().expect("the sample is valid")
}

#[test]
fn round_trip_is_byte_exact() {
    let bytes = sample();
    let view = ModelView::parse(&bytes).unwrap();
    let again = ModelFile::from_view(&view).to_bytes().unwrap();
    assert_eq!(bytes, again);
    // The owned model survives too (the writer sorted the tensors, so compare after sorting).
    let mut original = ModelFile::sample();
    original.tensors.sort_by(|a, b| a.name.cmp(&b.name));
    assert_eq!(ModelFile::from_view(&view), original);
}

/// A slot parses the same view in place; one reused after a rejected file lends nothing until a
/// good file parses again, and the bundled models parse in it too.
#[test]
fn a_slot_parses_in_place_what_parse_returns() {
    // Declared before the slot, which borrows whatever it parsed.
    let bytes = sample();
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 1;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let bundled: Vec<Vec<u8>> = ["default", "multi", "stgt"]
        .iter()
        .map(|name| std::fs::read(root.join(format!("models/{name}.stgt"))).unwrap())
        .collect();
    let mut slot = ModelSlot::new();
    assert!(slot.view().is_none());
    assert_eq!(
        slot.parse(&bytes).unwrap(),
        &ModelView::parse(&bytes).unwrap()
    );
    assert_eq!(
        slot.parse(&flipped).unwrap_err(),
        ModelView::parse(&flipped).unwrap_err()
    );
    assert!(
        slot.view().is_none(),
        "a rejected file leaves the slot empty"
    );
    for file in &bundled {
        let want = ModelView::parse(file).unwrap();
        assert_eq!(slot.parse(file).unwrap(), &want);
        assert_eq!(slot.view(), Some(&want));
    }
}

#[test]
fn every_truncation_is_a_typed_error() {
    let bytes = sample();
    for cut in 0..bytes.len() {
        match ModelView::parse(&bytes[..cut]) {
            Err(Error::Truncated { .. }) => {}
            other => panic!("cut at {cut} of {}: {other:?}", bytes.len()),
        }
    }
}

/// xorshift64 (Marsaglia 2003): a fixed, dependency-free bit-position generator.
fn xorshift(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

#[test]
fn single_bit_flips_are_rejected_with_the_right_error() {
    let bytes = sample();
    let bits = bytes.len() as u64 * 8;
    let mut state = 0x9E37_79B9_7F4A_7C15;
    for _ in 0..4096 {
        let bit = (xorshift(&mut state) % bits) as usize;
        let mut flipped = bytes.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        let r = ModelView::parse(&flipped);
        // Which header field the bit lies in decides the error; CRC32 catches every single-bit
        // error in the payload (and a flipped stored CRC no longer matches either).
        let ok = match bit / 8 {
            0..4 => r == Err(Error::BadMagic),
            // 2 → 3 reads as a sealed file whose seal is missing.
            4..6 => {
                matches!(r, Err(Error::UnsupportedVersion(v)) if v != model::VERSION)
                    || (flipped[4] == model::SEALED_VERSION as u8
                        && matches!(r, Err(Error::Truncated { .. })))
            }
            6..10 => matches!(
                r,
                Err(Error::Truncated { .. } | Error::TrailingBytes { .. })
            ),
            _ => matches!(r, Err(Error::CrcMismatch { .. })),
        };
        assert!(ok, "bit {bit}: {r:?}");
    }
}

#[test]
fn resealed_corruptions_never_panic() {
    // With the CRC fixed up, postcard and validation see every payload prefix and many bit flips.
    let bytes = sample();
    let payload = envelope::open(&bytes, model::MAGIC, model::VERSION).unwrap();
    for cut in 0..payload.len() {
        let file = envelope::seal(model::MAGIC, model::VERSION, &payload[..cut]);
        assert!(ModelView::parse(&file).is_err(), "payload cut at {cut}");
    }
    let mut state = 0x2545_F491_4F6C_DD1D;
    let mut rejected = 0;
    let flips = 4096;
    for _ in 0..flips {
        let bit = (xorshift(&mut state) % (payload.len() as u64 * 8)) as usize;
        let mut p = payload.to_vec();
        p[bit / 8] ^= 1 << (bit % 8);
        let file = envelope::seal(model::MAGIC, model::VERSION, &p);
        // A flip inside int8 tensor data is a different valid model; anything else must be caught.
        match ModelView::parse(&file) {
            Ok(view) => assert!(view.tensors().count() == 4),
            Err(_) => rejected += 1,
        }
    }
    assert!(rejected > 0 && rejected < flips, "{rejected} of {flips}");
}

#[test]
fn unknown_version_is_rejected_by_number() {
    // Version 1 (its fps a whole number) is the layout before this one; 3 is the sealed form of 2
    // (weights-format/src/signed.rs); 4 is from the future.
    for v in [1u16, 4] {
        let mut bytes = sample();
        bytes[4..6].copy_from_slice(&v.to_le_bytes());
        assert_eq!(ModelView::parse(&bytes), Err(Error::UnsupportedVersion(v)));
    }
    assert_eq!(
        Error::UnsupportedVersion(1).to_string(),
        "unsupported format version 1: rebuild the file with this tool version"
    );
    // An avatar (or any other) file is not a model.
    let avatar = envelope::seal(envelope::MAGIC_AVATAR, 1, &[]);
    assert_eq!(ModelView::parse(&avatar), Err(Error::BadMagic));
}

#[test]
fn validation_catches_what_the_crc_cannot() {
    // The last tensor in name order is enc.ln.gamma, F32 [8]: its data (32 bytes, length prefix
    // one varint byte 0x20) ends the payload. Drop one data byte, fix the prefix, reseal with a
    // correct CRC: only the shape check can notice.
    let bytes = sample();
    let payload = envelope::open(&bytes, model::MAGIC, model::VERSION).unwrap();
    let at = payload.len() - 33;
    assert_eq!(payload[at], 32);
    let mut forged = payload[..at].to_vec();
    forged.push(31);
    forged.extend_from_slice(&payload[at + 1..payload.len() - 1]);
    let file = envelope::seal(model::MAGIC, model::VERSION, &forged);
    assert_eq!(
        ModelView::parse(&file),
        Err(Error::Shape {
            what: "tensor data bytes (product of shape * dtype size)",
            index: 3,
            expected: 32,
            actual: 31,
        })
    );
}

#[test]
fn writer_reports_what_the_reader_would_reject() {
    let mut m = ModelFile::sample();
    m.tensors
        .push(TensorData::f32("enc.ln.gamma", &[1], &[1.0]));
    assert!(matches!(m.to_bytes(), Err(Error::Duplicate { .. })));

    let mut m = ModelFile::sample();
    m.tensors[0].shape = vec![1, 1, 1, 1, 4 * 8];
    assert_eq!(
        m.to_bytes(),
        Err(Error::CapacityExceeded { needed: 5, max: 4 })
    );

    let mut m = ModelFile::sample();
    m.vocab.push("NEU".into());
    assert!(matches!(
        m.to_bytes(),
        Err(Error::Shape {
            what: "vocabulary entries",
            ..
        })
    ));
}

fn tiny_tensors(n: usize) -> Vec<TensorData> {
    (0..n)
        .map(|i| TensorData::f32(&format!("t{i:04}"), &[1], &[i as f32]))
        .collect()
}

#[test]
fn capacities_hold_at_the_limit_and_fail_typed_beyond_it() {
    let mut m = ModelFile::sample();
    m.tensors = tiny_tensors(MAX_TENSORS);
    m.vocab = (0..MAX_VOCAB).map(|i| format!("G{i}")).collect();
    m.config.vocab_size = MAX_VOCAB as u16;
    let bytes = m.to_bytes().unwrap();
    let view = ModelView::parse(&bytes).unwrap();
    assert_eq!(view.tensors().len(), MAX_TENSORS);
    assert_eq!(view.gloss_id("G2047"), Some(2047));
    let t = view.tensor("t0511").unwrap().f32s().unwrap();
    assert_eq!(t.get(0), Some(511.0));

    m.tensors = tiny_tensors(MAX_TENSORS + 1);
    assert_eq!(
        m.to_bytes(),
        Err(Error::CapacityExceeded {
            needed: MAX_TENSORS + 1,
            max: MAX_TENSORS
        })
    );
}

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/model_file")
}

/// The seeds of the `model_file` fuzz target: the sample, and truncations inside the header and
/// inside the payload.
fn seeds() -> Vec<(&'static str, Vec<u8>)> {
    let full = sample();
    let half = full[..HEADER_LEN + (full.len() - HEADER_LEN) / 2].to_vec();
    vec![
        ("sample.stgt", full.clone()),
        ("truncated_header.stgt", full[..HEADER_LEN - 4].to_vec()),
        ("truncated_payload.stgt", half),
    ]
}

/// Run with `STGT_WRITE_SEEDS=1` to rewrite the committed seeds after a format change.
#[test]
fn committed_fuzz_seeds_are_current() {
    let dir = corpus_dir();
    let write = std::env::var_os("STGT_WRITE_SEEDS").is_some();
    if write {
        std::fs::create_dir_all(&dir).unwrap();
    }
    for (name, bytes) in seeds() {
        let path = dir.join(name);
        if write {
            std::fs::write(&path, &bytes).unwrap();
        }
        let committed = std::fs::read(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (run with STGT_WRITE_SEEDS=1)", path.display()));
        assert_eq!(
            committed, bytes,
            "{name} is stale: run with STGT_WRITE_SEEDS=1"
        );
    }
}

/// Every file under the corpus (seeds, and crash inputs moved there) parses without panicking, and
/// whatever is accepted re-encodes to itself.
#[test]
fn corpus_files_parse_without_panicking() {
    let mut files = 0;
    for entry in std::fs::read_dir(corpus_dir()).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        if let Ok(view) = ModelView::parse(&bytes) {
            let again = ModelFile::from_view(&view).to_bytes();
            assert_eq!(again.as_ref(), Ok(&bytes), "{}", path.display());
        }
        files += 1;
    }
    assert!(files >= 3);
}

#[test]
fn a_sealed_model_parses_to_the_same_view_and_verifies() {
    use stgt_weights::signed::{self, Trust, Verified};
    let plain = sample();
    let seed = [3u8; 32];
    let sealed = signed::seal(&plain, &model::FORMAT, &seed, 12).unwrap();
    assert_eq!(&sealed[4..6], &model::SEALED_VERSION.to_le_bytes());
    assert_eq!(ModelView::parse(&sealed), ModelView::parse(&plain));
    let trust = Trust::key(signed::public_key(&seed)).at_least(12);
    assert!(matches!(
        signed::verify(&sealed, &model::FORMAT, &trust),
        Ok(Verified::Signed {
            content_version: 12,
            ..
        })
    ));
    // An avatar's format does not open a model, sealed or not.
    assert_eq!(
        signed::verify(&sealed, &stgt_weights::avatar::FORMAT, &trust),
        Err(Error::BadMagic)
    );
}
