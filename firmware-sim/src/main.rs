//! Firmware simulator: brings stgt-core up the way a device does and reports what that costs.
//!
//! The model is a borrowed `&'static [u8]` (flash on a device, `include!`d here from
//! `../embedded_model.rs`), parsed once into a view that lives in a `static` (RAM reserved at link
//! time, no heap), then only read. Any failure prints the typed error and exits 1.
//!
//! Built alone (`cargo run --release -p firmware-sim`) it links stgt-weights without its `std` feature,
//! as firmware does; a whole-workspace build unifies features with the host tools, which is why the
//! freestanding proof (`freestanding/`) exists. Fault injection is in [`fault`] (tests only).

use std::process::ExitCode;
use std::sync::OnceLock;

use stgt_weights::ModelView;

#[cfg(test)]
mod fault;

/// The model file, as flash would hold it.
static MODEL: &[u8] = include!("../embedded_model.rs");

/// The parsed view, in static memory as on a device (where a `StaticCell` would play this part).
static VIEW: OnceLock<ModelView<'static>> = OnceLock::new();

/// Validates `bytes` once and places the view in [`VIEW`]; later calls return the view already there.
fn load(bytes: &'static [u8]) -> Result<&'static ModelView<'static>, stgt_weights::Error> {
    if let Some(view) = VIEW.get() {
        return Ok(view);
    }
    let view = ModelView::parse(bytes)?;
    Ok(VIEW.get_or_init(|| view))
}

fn main() -> ExitCode {
    let view = match load(MODEL) {
        Ok(view) => view,
        Err(e) => {
            eprintln!("firmware-sim: embedded model rejected: {e}");
            return ExitCode::FAILURE;
        }
    };
    let c = view.config();
    println!(
        "firmware-sim: model {} bytes ({} {}, d_model {}, {} heads, {}+{} layers, {} joints, {} glosses, {} tensors)",
        MODEL.len(),
        c.variant.name(),
        c.graph.name(),
        c.d_model,
        c.heads,
        c.encoder_layers,
        c.decoder_layers,
        c.joints,
        view.vocab().len(),
        view.tensors().len(),
    );
    // The budget a firmware must reserve: flash for the file, static RAM for the view. Working buffers
    // of the decoder join this list when stgt-core reports their sizes (issue 4).
    println!("flash: model file {} bytes", MODEL.len());
    println!(
        "ram:   ModelView {} bytes (static)",
        size_of::<ModelView<'static>>()
    );
    ExitCode::SUCCESS
}
