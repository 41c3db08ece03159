//! The int8 decoder end to end on the bundled `models/default.stgt`: `MemoryPlan::for_model`, then
//! `Decoder::start` with arbitrary gloss ids (known, unknown, padding) and lengths (0 up to past
//! `max_glosses`), then `next_frame` until the counter or the model's `max_frames` ends it. Never a
//! panic: an `Err` for bad ids or lengths, otherwise only finite joints, at most `max_frames` frames.
//! Memory: the two buffers the plan states, allocated once (`-rss_limit_mb=512 -malloc_limit_mb=64`).
#![no_main]

use std::sync::Mutex;

use libfuzzer_sys::fuzz_target;
use stgt_core::decode::{Decoder, Frame, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;

static MODEL: &[u8] = include_bytes!("../../models/default.stgt");
static BUFFERS: Mutex<Option<(Vec<f32>, Vec<i8>)>> = Mutex::new(None);

fuzz_target!(|data: &[u8]| {
    let view = ModelView::parse(MODEL).expect("the bundled model parses");
    let max_glosses = usize::from(view.config().max_glosses);
    let max_frames = usize::from(view.config().max_frames);
    let mut guard = BUFFERS.lock().unwrap_or_else(|p| p.into_inner());
    let (f, i) = guard.get_or_insert_with(|| {
        let plan = MemoryPlan::for_model(&view, max_glosses).expect("a plan for the bundled model");
        (vec![0.0; plan.f32_words], vec![0; plan.i8_bytes])
    });
    // First byte: how many ids (up to two past the limit); then two bytes per id, where the high
    // bit of the first picks an in-vocabulary id (the common case) or the raw u16.
    let n = usize::from(data.first().copied().unwrap_or(0)) % (max_glosses + 3);
    let vocab = view.vocab().len() as u16;
    let ids: Vec<u16> = data
        .get(1..)
        .unwrap_or(&[])
        .chunks_exact(2)
        .take(n)
        .map(|c| {
            let raw = u16::from_le_bytes([c[0] & 0x7f, c[1]]);
            if c[0] & 0x80 == 0 { raw % vocab } else { raw }
        })
        .collect();
    let Ok(mut dec) = Decoder::start(&view, &ids, f, i) else {
        return;
    };
    let mut out: Frame = [[0.0; 3]; JOINTS];
    let mut frames = 0;
    while let Ok(Some(counter)) = dec.next_frame(&mut out) {
        frames += 1;
        assert!(frames <= max_frames);
        assert!(counter.is_finite());
        assert!(out.iter().flatten().all(|v| v.is_finite()));
    }
});
