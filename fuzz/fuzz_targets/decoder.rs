//! The int8 decoder end to end: `MemoryPlan::for_model`, then `Decoder::start` with arbitrary gloss
//! ids (known, unknown, padding) and lengths (0 up to past `max_glosses`), then `next_frame` until
//! the counter or the model's `max_frames` ends it. The model is the bundled `models/default.stgt`
//! or, when the input says so, any file `ModelView::parse` accepts (seeded with tiny models of
//! every variant). Never a panic: an `Err` for a bad model, ids or lengths, otherwise only finite
//! joints, at most `max_frames` frames.
//!
//! Memory: a parsed model whose plan asks for more than [`PLAN_BUDGET`] bytes is skipped (a device
//! refuses it the same way, by its RAM); within that, the two buffers the plan states
//! (`-rss_limit_mb=512 -malloc_limit_mb=64`).
//!
//! Input: byte 0 holds the number of ids in its low 7 bits (taken modulo `max_glosses + 3`) and,
//! in bit 7, whether a model follows: then bytes 1–2 are its length `L` (LE) and bytes 3..3+L the
//! file. The ids follow, two bytes each; the high bit of the first picks an in-vocabulary id (the
//! common case) or the raw u16.
#![no_main]

use std::sync::Mutex;

use libfuzzer_sys::fuzz_target;
use stgt_core::decode::{Decoder, Frame, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;

static MODEL: &[u8] = include_bytes!("../../models/default.stgt");
/// The bundled model's buffers, kept across inputs (its plan never changes).
static BUFFERS: Mutex<Option<(Vec<f32>, Vec<i8>)>> = Mutex::new(None);
/// The largest plan a parsed model may ask for, bytes.
const PLAN_BUDGET: usize = 16 << 20;
/// Frames decoded per parsed model: enough to reach the cache's reuse and the counter's stop.
const PARSED_FRAMES: usize = 48;

fuzz_target!(|data: &[u8]| {
    let head = data.first().copied().unwrap_or(0);
    let mut rest = data.get(1..).unwrap_or(&[]);
    if head & 0x80 == 0 {
        let view = ModelView::parse(MODEL).expect("the bundled model parses");
        let mut guard = BUFFERS.lock().unwrap_or_else(|p| p.into_inner());
        let (f, i) = guard.get_or_insert_with(|| {
            let max = usize::from(view.config().max_glosses);
            let plan = MemoryPlan::for_model(&view, max).expect("a plan for the bundled model");
            (vec![0.0; plan.f32_words], vec![0; plan.i8_bytes])
        });
        decode(&view, head, rest, f, i, usize::MAX);
        return;
    }
    let Some((len, tail)) = rest.split_first_chunk::<2>() else {
        return;
    };
    let len = usize::from(u16::from_le_bytes(*len));
    let Some((file, ids)) = tail.split_at_checked(len) else {
        return;
    };
    rest = ids;
    let Ok(view) = ModelView::parse(file) else {
        return;
    };
    let Ok(plan) = MemoryPlan::for_model(&view, usize::from(view.config().max_glosses)) else {
        return;
    };
    let bytes = plan
        .f32_words
        .saturating_mul(4)
        .saturating_add(plan.i8_bytes);
    if bytes > PLAN_BUDGET {
        return;
    }
    let (mut f, mut i) = (vec![0.0; plan.f32_words], vec![0; plan.i8_bytes]);
    decode(&view, head, rest, &mut f, &mut i, PARSED_FRAMES);
});

fn decode(view: &ModelView<'_>, head: u8, ids: &[u8], f: &mut [f32], i: &mut [i8], cap: usize) {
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
    let Ok(mut dec) = Decoder::start(view, &ids, f, i) else {
        return;
    };
    let mut out: Frame = [[0.0; 3]; JOINTS];
    let mut frames = 0;
    while frames < cap {
        match dec.next_frame(&mut out) {
            Ok(Some(counter)) => {
                frames += 1;
                assert!(
                    frames <= max_frames,
                    "{frames} frames past max_frames {max_frames}"
                );
                assert!(counter.is_finite());
                assert!(out.iter().flatten().all(|v| v.is_finite()));
            }
            Ok(None) | Err(_) => break,
        }
    }
}
