//! The batch file of `host-tools forward` (the PyTorch trainer's agreement check): arbitrary bytes
//! as safetensors, then `forward::batch` (names, dtypes, shapes, token ids, the B/S/T bounds),
//! then, for a batch it accepts, the float model of `configs/models/tiny.json` teacher-forced on it.
//! Never a panic: the loader or the check refuses with an error, or the outputs have the batch's
//! shape, `joints (B, T, 50, 3)` and `counter (B, T)`.
//! Memory: the input bounds the batch (every frame of `inputs` is 600 bytes of it)
//! (`-rss_limit_mb=1024 -malloc_limit_mb=256`).
#![no_main]

use candle_core::Device;
use host_tools::model::config::Config;
use host_tools::model::{Buffers, Stgt};
use libfuzzer_sys::fuzz_target;

/// The tiny model, built once per thread (seeded weights: the batch, not the weights, is under
/// test; candle's parameter store is not `Sync`).
fn tiny_model() -> Stgt {
    let config: Config = serde_json::from_str(include_str!("../../configs/models/tiny.json"))
        .expect("configs/models/tiny.json parses");
    let vocab = ["<pad>", "A", "B", "C"].map(String::from).to_vec();
    let buffers = Buffers::from_graph(&config.model, &Device::Cpu).expect("graph buffers");
    Stgt::new(&config.model, vocab, buffers, 1, &Device::Cpu).expect("the tiny model")
}

thread_local! {
    static MODEL: Stgt = tiny_model();
}

fuzz_target!(|data: &[u8]| {
    let Ok(tensors) = candle_core::safetensors::load_buffer(data, &Device::Cpu) else {
        return;
    };
    MODEL.with(|m| {
        let Ok(b) = host_tools::forward::batch(&tensors, m.vocab.len(), "fuzzed") else {
            return;
        };
        let (batch, frames) = (b.inputs.dims()[0], b.inputs.dims()[1]);
        let enc = m
            .encode(&b.tokens, &b.mask)
            .expect("a checked batch encodes");
        let (joints, counter) = m.forward(&enc, &b.inputs).expect("a checked batch runs");
        assert_eq!(joints.dims(), [batch, frames, 50, 3]);
        assert_eq!(counter.dims(), [batch, frames]);
    });
});
