//! The graph matrices the model is built from, each behind one function (DESIGN §3).
//!
//! `lsym` and `temporal_offsets` forward to `stgt_core::graph`, so host model and device share one
//! definition. `laplacian_pe` is computed here until `host_tools::graph_stats::laplacian_pe` lands.

use stgt_core::graph::{EdgeSet, JOINTS, graph_lsym, spatial_lsym, temporal_offset_bias};

use super::config::GraphKind;

/// A dense `JOINTS × JOINTS` matrix, row-major.
pub type Matrix = Vec<[f32; JOINTS]>;

fn edge_set(kind: GraphKind) -> EdgeSet {
    match kind {
        GraphKind::C => EdgeSet::Connectivity,
        GraphKind::CM => EdgeSet::ConnectivityMotion,
    }
}

/// Partitioned `L_sym = I − D^-1/2 A D^-1/2` of eq. 2–3.
pub fn lsym(kind: GraphKind) -> Matrix {
    spatial_lsym(edge_set(kind)).to_vec()
}

/// The `k` eigenvectors of the whole-graph `L_sym` after the trivial (zero-eigenvalue) ones, as `k`
/// vectors over the joints (Dwivedi & Bresson). Signs are arbitrary, hence stored in the checkpoint.
pub fn laplacian_pe(kind: GraphKind, k: usize) -> anyhow::Result<Vec<[f32; JOINTS]>> {
    let l = graph_lsym(edge_set(kind));
    let m = nalgebra::DMatrix::from_fn(JOINTS, JOINTS, |i, j| f64::from(l[i][j]));
    let eig = m.symmetric_eigen();
    let mut order: Vec<usize> = (0..JOINTS).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let skip = order.iter().filter(|&&i| eig.eigenvalues[i] < 1e-6).count();
    anyhow::ensure!(
        skip + k <= JOINTS,
        "laplacian_pe {k} exceeds the non-trivial eigenvectors"
    );
    Ok(order[skip..skip + k]
        .iter()
        .map(|&c| {
            let mut v = [0f32; JOINTS];
            for (j, x) in v.iter_mut().enumerate() {
                *x = eig.eigenvectors[(j, c)] as f32;
            }
            v
        })
        .collect())
}

/// Row of the temporal chain Laplacian by offset `0..n` (its Toeplitz interior: 1, −1/2, 0, …), so
/// one row defines the bias for any length.
pub fn temporal_offsets(n: usize) -> Vec<f32> {
    (0..n).map(temporal_offset_bias).collect()
}
