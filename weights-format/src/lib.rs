//! `stgt-weights`: the model and avatar file formats (postcard, zero-copy views over `&[u8]`).
//!
//! Views never allocate and never panic: every offset, length and shape is checked once at parse time.
//! Writers live behind the `std` feature. The byte layout is in `SPEC.md`.
//!
//! - [`envelope`]: the framing both files share (magic, version, length, CRC32).
//! - [`model`]: the model file ([`ModelView`] to read, `ModelFile` to write with the `std` feature).
//! - [`avatar`]: the avatar file ([`avatar::AvatarView`] to read, [`avatar::write`] to write).
//! - [`font`]: the caption font file ([`font::FontView`] to read, `font::write` to write).
//! - [`signed`]: sealed files (Ed25519 signature, key id, content version) and the device's
//!   [`signed::Trust`] policy, checked by [`signed::verify`] before anything is parsed.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![deny(missing_docs)]
#![deny(clippy::undocumented_unsafe_blocks)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod avatar;
pub mod envelope;
pub mod error;
pub mod font;
pub mod model;
pub mod signed;

pub use error::{Decode, Error};
/// The `heapless` the schemas' bounded sequences use, so writers build them with the same version.
pub use heapless;
pub use model::{
    Branches, DType, DecoderVariant, F32Le, GraphKind, I32Le, ModelConfig, ModelSlot, ModelView,
    NormPlacement, TensorView,
};
#[cfg(any(test, feature = "std"))]
pub use model::{ModelFile, TensorData};
