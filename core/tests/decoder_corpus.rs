//! Every committed input of the `decoder` fuzz target (`fuzz/corpus/decoder/`: seeds, and any crash
//! saved there) decoded the way the target decodes it, so a crash the fuzzer found stays fixed in
//! the normal suite. The input layout is the target's (fuzz/fuzz_targets/decoder.rs): byte 0 is the
//! id count in its low 7 bits and, in bit 7, whether a model file follows (u16 LE length, then
//! the file); the ids follow, two bytes each.

use std::path::Path;

use stgt_core::decode::{Decoder, Frame, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;

/// What one input did.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The input holds no model file or one the parser refuses.
    NoModel,
    /// The model or the ids were refused with a typed error.
    Refused,
    /// Frames decoded (each finite, at most `max_frames`).
    Decoded(usize),
}

fn run(bytes: &[u8], bundled: &[u8], frame_cap: usize) -> Outcome {
    let head = bytes.first().copied().unwrap_or(0);
    let rest = bytes.get(1..).unwrap_or(&[]);
    let (file, ids) = if head & 0x80 == 0 {
        (bundled, rest)
    } else {
        let Some((len, tail)) = rest.split_first_chunk::<2>() else {
            return Outcome::NoModel;
        };
        let Some(split) = tail.split_at_checked(usize::from(u16::from_le_bytes(*len))) else {
            return Outcome::NoModel;
        };
        split
    };
    let Ok(view) = ModelView::parse(file) else {
        return Outcome::NoModel;
    };
    let max_glosses = usize::from(view.config().max_glosses);
    let max_frames = usize::from(view.config().max_frames);
    let n = usize::from(head & 0x7f) % (max_glosses + 3);
    let vocab = (view.vocab().len() as u16).max(1);
    let ids: Vec<u16> = ids
        .chunks_exact(2)
        .take(n)
        .map(|c| {
            let raw = u16::from_le_bytes([c[0] & 0x7f, c[1]]);
            if c[0] & 0x80 == 0 { raw % vocab } else { raw }
        })
        .collect();
    let Ok(plan) = MemoryPlan::for_model(&view, max_glosses) else {
        return Outcome::Refused;
    };
    let (mut f, mut i) = (vec![0.0; plan.f32_words], vec![0; plan.i8_bytes]);
    let Ok(mut dec) = Decoder::start(&view, &ids, &mut f, &mut i) else {
        return Outcome::Refused;
    };
    let mut out: Frame = [[0.0; 3]; JOINTS];
    let mut frames = 0;
    while frames < frame_cap {
        match dec.next_frame(&mut out) {
            Ok(Some(counter)) => {
                frames += 1;
                assert!(frames <= max_frames);
                assert!(counter.is_finite());
                assert!(out.iter().flatten().all(|v| v.is_finite()));
            }
            Ok(None) | Err(_) => break,
        }
    }
    Outcome::Decoded(frames)
}

#[test]
fn every_committed_decoder_input_decodes_or_is_refused() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bundled = std::fs::read(root.join("models/default.stgt")).unwrap();
    let dir = root.join("fuzz/corpus/decoder");
    let mut inputs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    inputs.sort();
    let mut tiny_models = 0;
    for p in &inputs {
        let bytes = std::fs::read(p).unwrap();
        let outcome = run(&bytes, &bundled, 48);
        let name = p.file_name().unwrap().to_string_lossy();
        // The seeds of the five variants must reach frames, or the target would fuzz only the
        // parser's refusals.
        if name.starts_with("tiny-") {
            assert!(
                matches!(outcome, Outcome::Decoded(n) if n > 0),
                "{name}: {outcome:?}"
            );
            tiny_models += 1;
        }
    }
    assert_eq!(tiny_models, 5, "one tiny model per decoder variant");
}
