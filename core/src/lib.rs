//! `stgt-core`: the on-device half of STGT sign-language production.
//!
//! Guarantees, for every module: no heap (the crate is `no_std` without `alloc`), no panic on any
//! input (corrupt files, NaN joints, undersized buffers give an [`Error`] or a defined finite result),
//! and all working memory is caller-owned.
//!
//! Layers, bottom up:
//! - [`graph`]: the 50-joint skeleton, its edge sets, partition and Laplacians (paper §III-A).
//! - [`quant`]: the int8 W8A8 kernels (scalar reference + run-time-dispatched x86-64 SIMD) and the
//!   f32 glue of the decoder: LayerNorm, softmax, sigmoid, ReLU/GELU (DESIGN §5).
#![cfg_attr(not(test), no_std)]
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

pub mod error;
pub mod graph;
pub mod quant;

pub use error::Error;
