//! The float checkpoint loader (`host_tools::model::checkpoint::load`, shared by every command) on
//! arbitrary config.json, meta.json and model.safetensors: the input is `u16 config length | u16
//! meta length | config | meta | safetensors bytes`, written to a scratch directory of this process.
//! `load` returns a model or an error, never panics; a model it returns has a vocabulary starting
//! with the padding token, an fps in range and only finite tensors. The model it may build is
//! bounded by the file (the config's least parameter count must fit the weights file's bytes), so
//! memory stays a small multiple of the input (`-rss_limit_mb=2048 -malloc_limit_mb=512`).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use candle_core::Device;
use host_tools::model::checkpoint::{self, FPS_RANGE};
use libfuzzer_sys::fuzz_target;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("stgt-fuzz-checkpoint-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch directory");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let len = |at: usize| usize::from(u16::from_le_bytes([data[at], data[at + 1]]));
    if data.len() < 4 {
        return;
    }
    let (c, m) = (len(0), len(2));
    let Some(config) = data.get(4..4 + c) else {
        return;
    };
    let Some(meta) = data.get(4 + c..4 + c + m) else {
        return;
    };
    let weights = &data[4 + c + m..];
    let d = dir();
    for (name, bytes) in [
        ("config.json", config),
        ("meta.json", meta),
        ("model.safetensors", weights),
    ] {
        std::fs::write(d.join(name), bytes).expect("scratch writes");
    }
    if let Ok((model, _, meta)) = checkpoint::load(d, "model.safetensors", &Device::Cpu) {
        assert!(FPS_RANGE.contains(&meta.fps));
        assert_eq!(model.vocab, meta.vocab);
        for (name, t) in checkpoint::named_tensors(&model) {
            let v: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
            assert!(v.iter().all(|x| x.is_finite()), "{name}");
        }
    }
});
