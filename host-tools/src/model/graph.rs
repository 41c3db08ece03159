//! The graph matrices the model is built from, each behind one function (docs/DESIGN.md §3).
//!
//! Each forwards to the shared definition (`stgt_core::graph`, `crate::spectral`), so the host
//! model, the converter and the device use the same matrices.

use stgt_core::graph::{GraphKind, JOINTS, spatial_lsym, temporal_offset_bias};

/// A dense `JOINTS × JOINTS` matrix, row-major.
pub type Matrix = Vec<[f32; JOINTS]>;

/// Partitioned `L_sym = I − D^-1/2 A D^-1/2` of eq. 2–3.
pub fn lsym(kind: GraphKind) -> Matrix {
    spatial_lsym(kind).to_vec()
}

/// The Laplacian positional encoding: `k` eigenvectors over the joints
/// ([`crate::spectral::laplacian_pe`], deterministic signs); stored in the checkpoint.
pub fn laplacian_pe(kind: GraphKind, k: usize) -> anyhow::Result<Vec<[f32; JOINTS]>> {
    crate::spectral::laplacian_pe(kind, k)
}

/// Row of the temporal chain Laplacian by offset `0..n` (its Toeplitz interior: 1, −1/2, 0, …), so
/// one row defines the bias for any length.
pub fn temporal_offsets(n: usize) -> Vec<f32> {
    (0..n).map(temporal_offset_bias).collect()
}
