//! The int8 decoder end to end: `MemoryPlan::for_model`, then `Decoder::start` with arbitrary gloss
//! ids (known, unknown, padding) and lengths (0 up to past `max_glosses`), then `next_frame` until
//! the counter, the model's `max_frames` or the driver's cap ends it. The model is the bundled `models/default.stgt`
//! or, when the input says so, any file `ModelView::parse` accepts (seeded with tiny models of
//! every variant). Never a panic: an `Err` for a bad model, ids or lengths, otherwise only finite
//! joints, at most `max_frames` frames. The input layout is in `../drivers/decoder.rs`.
//!
//! Memory: the two buffers the plan states, at most `PLAN_BUDGET`
//! (`-rss_limit_mb=512 -malloc_limit_mb=64`).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use stgt_weights::ModelView;

#[path = "../drivers/decoder.rs"]
mod driver;

static MODEL: &[u8] = include_bytes!("../../models/default.stgt");
/// Parsed once: the parse costs as much as several decoded frames.
static VIEW: OnceLock<ModelView<'static>> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let view = VIEW.get_or_init(|| ModelView::parse(MODEL).expect("the bundled model parses"));
    driver::run(data, view);
});
