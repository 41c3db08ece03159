//! Firmware simulator: brings stgt-core up the way a device does and reports what that costs.
//!
//! The model is a borrowed `&'static [u8]` (flash on a device, `include!`d here from
//! `../embedded_model.rs`), parsed once into a view that lives in a `static` (RAM reserved at link
//! time, no heap), then only read. Any failure prints the typed error and exits 1.
//!
//! Built alone (`cargo run --release -p firmware-sim`) it links stgt-weights without its `std` feature,
//! as firmware does; a whole-workspace build unifies features with the host tools, which is why the
//! freestanding proof (`freestanding/`) exists. Fault injection is in [`fault`] (tests only).
//!
//! The integrator's questions per device: `firmware-sim --profile NAME [--text TEXT] [--model
//! PATH] [--language CODE] [--lod N] [--json]` (`--language` for a model of several languages,
//! e.g. `models/multi.stgt`; a sentence is decoded word by word) reports flash, RAM, painted stack, heap calls after start-up (a
//! counting global allocator: any is a failure), MACs, vertices and pixels per frame and the time
//! they take on the profile ([`budget`], [`profile`]); `firmware-sim budget [--markdown]` is the
//! table over both bundled models, every avatar level of detail and every profile.

use std::process::ExitCode;
use std::sync::OnceLock;

use stgt_firmware::{avatar, sign};
use stgt_weights::ModelView;

#[cfg(test)]
mod avatar_faults;
mod budget;
#[cfg(test)]
mod budget_tests;
mod cli;
mod elf;
#[cfg(test)]
mod fault;
mod heap;
mod macs;
mod profile;
mod qemu;
mod trust;
mod update;
#[cfg(test)]
mod update_faults;

/// Every allocation of the binary goes through the counter; the device path must make none.
#[global_allocator]
static HEAP: heap::Counting = heap::Counting;

/// The model file, as flash would hold it.
static MODEL: &[u8] = include!("../embedded_model.rs");

/// The parsed view, in static memory as on a device (where a `StaticCell` would play this part).
static VIEW: OnceLock<ModelView<'static>> = OnceLock::new();

/// Validates `bytes` once and places the view in [`VIEW`]; later calls return the view already there.
fn load(bytes: &'static [u8]) -> Result<&'static ModelView<'static>, stgt_weights::Error> {
    if let Some(view) = VIEW.get() {
        return Ok(view);
    }
    // Signature and version first, before any of the payload is parsed.
    stgt_weights::signed::verify(bytes, &stgt_weights::model::FORMAT, &trust::TRUST)?;
    let view = ModelView::parse(bytes)?;
    Ok(VIEW.get_or_init(|| view))
}

pub(crate) const USAGE: &str = "usage: firmware-sim [--profile NAME [--text TEXT] [--model PATH] [--language CODE] [--lod N] [--json] [--qemu]] \
                     | budget [--markdown] [--text TEXT] [--qemu] \
                     | update --flash IMAGE --model FILE --avatar FILE [--cut-after BYTES] | boot --flash IMAGE";

fn main() -> ExitCode {
    #[allow(unsafe_code)]
    // SAFETY: restores SIGPIPE's default action (Rust starts programs with it ignored) before any
    // output, so a closed stdout ends the process quietly instead of a panic in `println!`.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        return bring_up();
    }
    match cli::run(&args) {
        Ok(code) => code,
        Err(line) => {
            eprintln!("firmware-sim: {line}");
            ExitCode::FAILURE
        }
    }
}

/// Without arguments: bring the embedded model and avatar up and print what they cost.
fn bring_up() -> ExitCode {
    let view = match load(MODEL) {
        Ok(view) => view,
        Err(e) => {
            eprintln!("firmware-sim: embedded model rejected: {e}");
            return ExitCode::FAILURE;
        }
    };
    println!("firmware-sim: {}", trust::describe());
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
    // The budget a firmware must reserve: flash for the file, static RAM for the view and buffers.
    println!("flash: model file {} bytes", MODEL.len());
    println!(
        "ram:   ModelView {} bytes (static)",
        size_of::<ModelView<'static>>()
    );
    if let Err(e) = sign_word(view) {
        eprintln!("firmware-sim: decoding {} failed: {e}", sign::WORD);
        return ExitCode::FAILURE;
    }
    match draw_avatar() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: avatar frame failed: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The decoder's working memory, in static RAM as on a device (taken once, like the avatar's).
static SIGN_STORAGE: std::sync::Mutex<sign::Storage> = std::sync::Mutex::new(sign::Storage::new());

/// Decodes [`sign::WORD`] with the embedded model in static memory and prints what it produced.
fn sign_word(view: &ModelView<'_>) -> Result<(), String> {
    let mut storage = SIGN_STORAGE
        .lock()
        .map_err(|_| "decoder storage poisoned".to_string())?;
    let s = sign::sign(view, sign::WORD, &mut storage).map_err(|e| e.to_string())?;
    println!("decode: {} with the int8 decoder: {s}", sign::WORD);
    Ok(())
}

/// The avatar's working memory, in static RAM as on a device (the mutex only proves exclusive
/// access to the compiler; it is taken once).
static AVATAR_STORAGE: std::sync::Mutex<avatar::Storage> =
    std::sync::Mutex::new(avatar::Storage::new());

/// Parses the embedded avatar, draws the embedded pose into the static framebuffer and prints
/// what a firmware must budget for it.
fn draw_avatar() -> Result<(), String> {
    stgt_weights::signed::verify(avatar::AVATAR, &stgt_weights::avatar::FORMAT, &trust::TRUST)
        .map_err(|e| format!("embedded avatar {e}"))?;
    let view = stgt_weights::avatar::AvatarView::parse(avatar::AVATAR)
        .map_err(|e| format!("embedded avatar rejected: {e}"))?;
    let mut storage = AVATAR_STORAGE
        .lock()
        .map_err(|_| "avatar storage poisoned".to_string())?;
    let mut state = stgt_core::ik::IkState::new();
    let f = avatar::draw(&view, &avatar::FRAME, &mut state, &mut storage.buffers())
        .map_err(|e| e.to_string())?;
    println!("avatar: {f}");
    println!("flash: avatar file {} bytes", avatar::AVATAR.len());
    println!(
        "ram:   avatar buffers {} bytes (static), IkState {} bytes",
        size_of::<avatar::Storage>(),
        size_of::<stgt_core::ik::IkState>()
    );
    Ok(())
}
