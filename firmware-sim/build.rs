//! Writes the sample model that `embedded_model.rs` embeds (see there for how to embed the real one).

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::var("OUT_DIR")?).join("sample-model.stgt");
    let bytes = stgt_weights::ModelFile::sample()
        .to_bytes()
        .map_err(|e| format!("stgt-weights rejected its own sample model: {e}"))?;
    std::fs::write(&out, bytes)?;
    println!("cargo:rerun-if-changed=build.rs");
    Ok(())
}
