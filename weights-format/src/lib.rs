//! `stgt-weights`: the model and avatar file formats (postcard, zero-copy views over `&[u8]`).
//!
//! Views never allocate and never panic: every offset, length and shape is checked once at parse time.
//! Writers live behind the `std` feature. The byte layout is in `SPEC.md`.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![deny(missing_docs)]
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
mod envelope_interim;
pub mod error;

pub use error::Error;
/// The `heapless` the schema's bounded sequences use, so writers build them with the same version.
pub use heapless;
