//! Freestanding proof: parses the embedded STGT model file with no std and no libc, prints a one-line
//! summary and exits 0; on any failure it prints the typed error and exits 1.
//!
//! If any dependency of `stgt-core` or `stgt-weights` used std, this crate would not compile (there is
//! no std to link); if anything needed libc, it would not link (`-nodefaultlibs`, no crt files).
//! `check.sh` additionally inspects the ELF for libc symbols, an interpreter or a dynamic section.
//!
//! Besides the happy path it feeds the parser the file minus its last byte and requires the typed
//! rejection, so the error path (and its `Display`, through `core::fmt` only) is linked and run too.
//! It also measures the peak stack of the parse by stack painting (`paint::peak_stack`), a RAM budget
//! a device must meet on top of the view itself.
//!
//! Then it signs a word with the real int8 decoder exactly as `firmware-sim` does (the shared
//! `stgt_firmware::sign`): the embedded default model, static working memory checked against the
//! model's own plan, frames pulled until the counter ends the word; it prints the frame count, the
//! last counter and a checksum of the frames (`check.sh` requires at least one frame).
//!
//! Then it draws one avatar frame exactly as `firmware-sim` does (the shared `stgt_firmware::avatar`,
//! the embedded avatar, pose and static capacities over core's `stgt_core::avatar::Pipeline`): the
//! embedded `assets/avatar.stga` parsed by `AvatarView::parse`, the embedded gsg B pose lifted,
//! solved by IK, skinned and rasterised into a static 320×240 RGB565 framebuffer, and prints the
//! pixels covered and the framebuffer's checksum (`check.sh` requires the coverage), with the
//! peak stack of the whole frame.
#![no_std]
#![no_main]

// Linked only for the symbols it defines (memcpy & co.); nothing refers to it by path.
extern crate stgt_freestanding_mem;

mod rt;

use core::fmt::{self, Write};
use rt::Fd;
// Shared with the std simulator and the Cortex-M7 images, so all decode the same word and draw
// the same frame.
use stgt_firmware::{avatar, paint, reserved, sign};
use stgt_weights::{ModelSlot, ModelView};

/// Bytes painted below the stack pointer: far more than any measured call needs in release (debug
/// builds copy more). Linux maps the main thread's stack on demand down to `RLIMIT_STACK` (8 MiB by
/// default), so touching it is what grows it.
const PAINT: usize = 4 << 20;

/// The model file, in the binary's read-only data as it would be in flash.
static MODEL: &[u8] = include!("../../embedded_model.rs");

/// Called by `rt::_start`; the return value is the process exit status.
fn main() -> i32 {
    match run(&mut Fd::stdout()) {
        Ok(()) => 0,
        Err(failure) => {
            let _ = writeln!(Fd::stderr(), "stgt-freestanding: {failure}");
            1
        }
    }
}

/// Why the proof failed.
#[derive(Debug)]
enum Failure {
    /// The embedded model was rejected.
    Parse(stgt_weights::Error),
    /// A damaged copy was accepted: the parser is not checking what it must.
    AcceptedTruncated,
    /// Decoding the word failed.
    Sign(stgt_core::Error),
    /// The decoder storage was already taken.
    SignStorageTaken,
    ModelStorageTaken,
    /// The embedded avatar was rejected.
    Avatar(stgt_weights::Error),
    /// Posing or drawing the avatar failed.
    Frame(stgt_core::Error),
    /// The avatar storage was already taken.
    StorageTaken,
    /// The embedded caption font was rejected.
    Font(stgt_weights::Error),
    /// stdout went away.
    Write,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Parse(e) => write!(f, "embedded model rejected: {e}"),
            Failure::AcceptedTruncated => f.write_str("a truncated copy of the model was accepted"),
            Failure::Sign(e) => write!(f, "decoding {} failed: {e}", sign::WORD),
            Failure::SignStorageTaken => f.write_str("decoder storage taken twice"),
            Failure::ModelStorageTaken => f.write_str("model slot taken twice"),
            Failure::Avatar(e) => write!(f, "embedded avatar rejected: {e}"),
            Failure::Frame(e) => write!(f, "avatar frame failed: {e}"),
            Failure::StorageTaken => f.write_str("avatar storage taken twice"),
            Failure::Font(e) => write!(f, "embedded caption font rejected: {e}"),
            Failure::Write => f.write_str("cannot write to stdout"),
        }
    }
}

impl From<fmt::Error> for Failure {
    fn from(_: fmt::Error) -> Self {
        Failure::Write
    }
}

/// A measured stack size, or the fact that it exceeded the painted range.
struct Bytes(Option<usize>);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n} bytes"),
            None => f.write_str("more than the painted range"),
        }
    }
}

fn run(out: &mut impl Write) -> Result<(), Failure> {
    // Parsed in place into a `static` slot, so the stack holds none of the view. Its size is fixed
    // by the `MAX_*` capacities of stgt-weights, and with the stack the parse needs it is the RAM a
    // device must have for loading a model, hence both are printed.
    let slot = MODEL_SLOT.take().ok_or(Failure::ModelStorageTaken)?;
    let (parsed, stack) = paint::peak_stack(PAINT, move || slot.parse(MODEL));
    let view = parsed.map_err(Failure::Parse)?;
    let c = view.config();
    let tensor_bytes: usize = view.tensors().map(|t| t.data().len()).sum();
    writeln!(
        out,
        "stgt-freestanding: model ok ({} bytes): {} {} d_model {} heads {} layers {}+{}, {} joints, {} glosses, \
         {} tensors ({} data bytes); ModelView {} bytes, parse peak stack {}; core graph has {} joints",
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
        tensor_bytes,
        size_of::<ModelView<'_>>(),
        Bytes(stack),
        stgt_core::graph::JOINTS,
    )?;

    let truncated = MODEL.get(..MODEL.len().saturating_sub(1)).unwrap_or(&[]);
    match ModelView::parse(truncated) {
        Ok(_) => return Err(Failure::AcceptedTruncated),
        Err(e) => writeln!(out, "stgt-freestanding: truncated copy rejected: {e}")?,
    }
    sign_word(out, view)?;
    draw_avatar(out)
}

/// The parsed model view, built in place (`.bss`).
static MODEL_SLOT: reserved::Reserved<ModelSlot<'static>> =
    reserved::Reserved::new(ModelSlot::new());

/// The decoder's working memory (`sign::Storage`, all zero: `.bss`).
static SIGN_STORAGE: reserved::Reserved<sign::Storage> =
    reserved::Reserved::new(sign::Storage::new());

/// The decoder's bound blocks (all zero: `.bss`).
static DECODER_STORAGE: reserved::Reserved<stgt_core::decode::DecoderStorage<'static>> =
    reserved::Reserved::new(stgt_core::decode::DecoderStorage::new());

fn sign_word(out: &mut impl Write, view: &'static ModelView<'static>) -> Result<(), Failure> {
    let storage = SIGN_STORAGE.take().ok_or(Failure::SignStorageTaken)?;
    let blocks = DECODER_STORAGE.take().ok_or(Failure::SignStorageTaken)?;
    let (f32s, i8s) = storage.parts();
    let (signed, stack) = paint::peak_stack(PAINT, || {
        sign::sign_in(view, blocks, None, sign::WORD, f32s, i8s, &mut |_| {})
    });
    let s = signed.map_err(Failure::Sign)?;
    writeln!(
        out,
        "stgt-freestanding: decoded {} with the int8 decoder: {s}; decode peak stack {}",
        sign::WORD,
        Bytes(stack),
    )?;
    Ok(())
}

/// The avatar's working memory (`avatar::Storage`, all zero: `.bss`).
static AVATAR_STORAGE: reserved::Reserved<avatar::Storage> =
    reserved::Reserved::new(avatar::Storage::new());

fn draw_avatar(out: &mut impl Write) -> Result<(), Failure> {
    let view = stgt_weights::avatar::AvatarView::parse(avatar::AVATAR).map_err(Failure::Avatar)?;
    let storage = AVATAR_STORAGE.take().ok_or(Failure::StorageTaken)?;
    let mut state = stgt_core::ik::IkState::new();
    let (drawn, stack) = paint::peak_stack(PAINT, || {
        avatar::draw(&view, &avatar::FRAME, &mut state, &mut storage.buffers())
    });
    let f = drawn.map_err(Failure::Frame)?;
    writeln!(
        out,
        "stgt-freestanding: avatar frame ok: {f}; static buffers {} bytes, frame peak stack {}",
        size_of::<avatar::Storage>(),
        Bytes(stack),
    )?;
    // The same frame with the word as its caption, its first letter highlighted.
    let font = stgt_weights::font::FontView::parse(avatar::FONT).map_err(Failure::Font)?;
    let caption = stgt_core::raster::Caption {
        font: &font,
        text: sign::WORD,
        highlight: 0..1,
        style: stgt_core::raster::CaptionStyle::for_height(avatar::HEIGHT),
    };
    let f = avatar::draw_lod_marked(
        &view,
        &avatar::FRAME,
        0,
        &mut stgt_core::ik::IkState::new(),
        &mut storage.buffers(),
        Some(&caption),
        &mut || {},
    )
    .map_err(Failure::Frame)?;
    writeln!(
        out,
        "stgt-freestanding: captioned frame ok: {} under the avatar in a {}-row strip, font {} \
         bytes, framebuffer FNV-1a {:08x}",
        sign::WORD,
        caption.rows(),
        avatar::FONT.len(),
        f.checksum
    )?;
    Ok(())
}
