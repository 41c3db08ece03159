//! `stgt-core`: the on-device half of STGT sign-language production.
//!
//! Guarantees, for every module: no heap (the crate is `no_std` without `alloc`), no panic on any
//! input (corrupt files, NaN joints, undersized buffers give an [`Error`] or a defined finite result),
//! and all working memory is caller-owned.
//!
//! Layers, bottom up:
//! - [`graph`]: the 50-joint skeleton, its edge sets, partition and Laplacians (paper §III-A).
//! - [`math`]: vectors and quaternions shared by IK, skinning and raster.
//! - [`ik`]: 50 joints → avatar bone rotations, and forward kinematics (paper §III-D).
//! - [`skin`]: linear blend skinning with ≤4 influences into caller buffers (paper §III-D).
//! - [`raster`]: fixed-point edge-function triangles, z-buffer, Lambert shading and a skeleton
//!   overlay into a caller RGB565/RGB888 framebuffer.
//! - [`avatar`]: the avatar-frame pipeline over [`ik`], [`skin`] and [`raster`] (pose, skin, frame,
//!   draw), with its buffer plan sized from the avatar file ([`avatar::FramePlan`]).
//! - [`quant`]: the int8 W8A8 kernels (scalar reference, run-time-dispatched x86-64 SIMD and the
//!   Armv7E-M DSP kernel of `thumbv7em` builds) and the
//!   f32 glue of the decoder: LayerNorm, softmax, sigmoid, ReLU/GELU (docs/DESIGN.md §5).
//! - [`model`]: the quantized STGT network (encoder, decoder variants, heads) on [`quant`].
//! - [`decode`]: the streaming decoder over caller buffers ([`decode::MemoryPlan`], [`decode::Decoder`]).
//! - [`profile`]: per-operation instruction counts for the Cortex-M images (feature `op-profile`).
//! - [`spell`]: a word as the letters of an alphabet, the one speller device and host share.
//! - [`hash`]: FNV-1a and SplitMix64, the bit mixers every crate's checksums and seeds share.
#![cfg_attr(not(test), no_std)]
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

// The golden helper (`tests/golden/mod.rs`) is shared with the integration tests, which name
// this crate `stgt_core`; in the crate's own tests that path must resolve too.
#[cfg(test)]
extern crate self as stgt_core;

pub mod arabic;
pub mod avatar;
pub mod decode;
pub mod error;
pub mod graph;
pub mod hash;
pub mod ik;
pub mod math;
pub mod model;
pub mod profile;
pub mod quant;
pub mod raster;
pub mod skin;
pub mod spell;

pub use error::Error;
