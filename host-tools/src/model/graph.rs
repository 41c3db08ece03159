//! The graph matrices the model is built from, behind one function each.
//!
//! TEMPORARY: until `stgt_core::graph` and `host_tools::graph_stats` land on main these build a
//! minimal edge list locally; after the merge each function forwards to the shared one.

use stgt_core::graph::{JOINTS, L_HAND, R_HAND};

use super::config::GraphKind;

/// A dense `JOINTS × JOINTS` matrix, row-major.
pub type Matrix = Vec<[f32; JOINTS]>;

fn edges(kind: GraphKind) -> Vec<(usize, usize)> {
    let mut e = vec![(0, 1), (1, 2), (2, 3), (3, 4), (1, 5), (5, 6), (6, 7)];
    for h in [L_HAND, R_HAND] {
        for f in 0..5 {
            let base = h + 1 + 4 * f;
            e.push((h, base));
            e.extend((0..3).map(|i| (base + i, base + i + 1)));
        }
        if kind == GraphKind::CM {
            for joint in 0..3 {
                e.extend((1..4).map(|f| (h + 1 + 4 * f + joint, h + 1 + 4 * (f + 1) + joint)));
            }
        }
    }
    e
}

/// Block-diagonal `L_sym = I − D^-1/2 A D^-1/2` over the three parts (eq. 2–3).
pub fn lsym(kind: GraphKind) -> Matrix {
    let mut a = vec![[0f32; JOINTS]; JOINTS];
    for (i, j) in edges(kind) {
        a[i][j] = 1.0;
        a[j][i] = 1.0;
    }
    let deg: Vec<f32> = a.iter().map(|r| r.iter().sum()).collect();
    let mut l = vec![[0f32; JOINTS]; JOINTS];
    for i in 0..JOINTS {
        for j in 0..JOINTS {
            let norm = if a[i][j] > 0.0 { a[i][j] / (deg[i] * deg[j]).sqrt() } else { 0.0 };
            l[i][j] = if i == j { 1.0 } else { 0.0 } - norm;
        }
    }
    l
}

/// The `k` eigenvectors of `L_sym` after the trivial ones, as `k` vectors over the joints.
pub fn laplacian_pe(kind: GraphKind, k: usize) -> anyhow::Result<Vec<[f32; JOINTS]>> {
    let l = lsym(kind);
    let m = nalgebra::DMatrix::from_fn(JOINTS, JOINTS, |i, j| f64::from(l[i][j]));
    let eig = m.symmetric_eigen();
    let mut order: Vec<usize> = (0..JOINTS).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let skip = order.iter().filter(|&&i| eig.eigenvalues[i] < 1e-6).count();
    anyhow::ensure!(skip + k <= JOINTS, "laplacian_pe {k} exceeds the non-trivial eigenvectors");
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

/// Row of the temporal chain Laplacian by offset `0..n` (1 on the diagonal, −1/2 to each interior
/// neighbour): the chain is Toeplitz away from its ends, so one row defines the bias for any length.
pub fn temporal_offsets(n: usize) -> Vec<f32> {
    let mut row = vec![0f32; n];
    row[0] = 1.0;
    if n > 1 {
        row[1] = -0.5;
    }
    row
}
