//! Spectra of the joint graph on the host, in f64 with nalgebra: the Laplacian positional
//! encoding (docs/DESIGN.md §3, Dwivedi & Bresson 2020) that the checkpoint and the model file
//! store, so the device never solves an eigenproblem, and the eigenvalue ranges `host-tools graph`
//! reports.

use anyhow::{bail, ensure};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use stgt_core::graph::{GraphKind, JOINTS, JointMatrix, graph_lsym};

/// Eigenvalues closer than this (f64, on a matrix with entries of order 1) are one eigenspace.
const DEGENERATE: f64 = 1e-8;
/// Components within this of the largest magnitude count as tied for the sign rule.
const SIGN_TIE: f64 = 1e-9;

/// Widens the rows and columns of `m` whose joint satisfies `keep` to an f64 matrix.
fn submatrix(m: &JointMatrix, keep: impl Fn(usize) -> bool) -> DMatrix<f64> {
    let idx: Vec<usize> = (0..JOINTS).filter(|&j| keep(j)).collect();
    DMatrix::from_fn(idx.len(), idx.len(), |r, c| f64::from(m[idx[r]][idx[c]]))
}

/// Connected components of the graph whose edges are `l`'s non-zero off-diagonal entries.
fn components(l: &JointMatrix) -> usize {
    let mut seen = [false; JOINTS];
    let mut parts = 0;
    for start in 0..JOINTS {
        if seen[start] {
            continue;
        }
        parts += 1;
        seen[start] = true;
        let mut stack = vec![start];
        while let Some(i) = stack.pop() {
            for j in 0..JOINTS {
                if !seen[j] && i != j && l[i][j] != 0.0 {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    parts
}

/// Smallest and largest eigenvalue of the principal submatrix of `m` on the joints `keep` selects.
pub fn spectrum_range(m: &JointMatrix, keep: impl Fn(usize) -> bool) -> (f64, f64) {
    let ev = SymmetricEigen::new(submatrix(m, keep)).eigenvalues;
    (ev.min(), ev.max())
}

/// The Laplacian positional encoding: `k` vectors over the 50 joints, see
/// [`laplacian_pe_with_eigenvalues`].
pub fn laplacian_pe(set: GraphKind, k: usize) -> anyhow::Result<Vec<[f32; JOINTS]>> {
    Ok(laplacian_pe_with_eigenvalues(set, k)?
        .into_iter()
        .map(|(_, v)| v)
        .collect())
}

/// The `k` eigenvectors of the whole-graph `L_sym = I − D^-1/2 A D^-1/2` with the smallest eigenvalues
/// after the trivial one (eigenvalue 0, vector ∝ `D^1/2 1`), ascending, each with its eigenvalue.
///
/// Eigenvectors are defined only up to sign, and inside a repeated eigenvalue only up to a rotation of
/// the eigenspace. Repeated eigenvalues are real here: the two hands are mirror images, and in C each
/// hand is five identical four-joint chains from its wrist. Dwivedi & Bresson flip signs at random
/// during training so the network learns not to care; our encoding is instead baked into the model
/// file, so the same graph must give the same vectors on every machine and nalgebra version. So:
/// 1. for each eigenspace (eigenvalues within 1e-8), the basis is recomputed from the eigenspace alone:
///    Gram–Schmidt, in joint order, over the columns of its orthogonal projector. That basis does not
///    depend on which basis the solver happened to return;
/// 2. each vector's sign is set so that its largest-magnitude component is positive; ties in
///    magnitude (common: mirror-symmetric vectors) go to the lowest joint index.
///
/// If `k` ends inside a repeated eigenvalue, the first vectors of that eigenspace's basis are taken.
///
/// # Errors
/// If `k > JOINTS − 1` (only 49 non-trivial eigenvectors exist), or if the graph is not connected.
pub fn laplacian_pe_with_eigenvalues(
    set: GraphKind,
    k: usize,
) -> anyhow::Result<Vec<(f64, [f32; JOINTS])>> {
    if k > JOINTS - 1 {
        // The error of `laplacian_pe_of`, without solving anything.
        return laplacian_pe_of(&graph_lsym(set), k, set.name());
    }
    // The two fixed graphs' encodings are solved once per process (every checkpoint load builds
    // them): the vectors are nested in `k`, so the first `k` of all 49 are the `k` asked for.
    type Pe = Vec<(f64, [f32; JOINTS])>;
    static SOLVED: [std::sync::OnceLock<Result<Pe, String>>; 2] =
        [std::sync::OnceLock::new(), std::sync::OnceLock::new()];
    let all = SOLVED[set as usize].get_or_init(|| {
        laplacian_pe_of(&graph_lsym(set), JOINTS - 1, set.name()).map_err(|e| format!("{e:#}"))
    });
    match all {
        Ok(all) => Ok(all[..k].to_vec()),
        Err(e) => bail!("{e}"),
    }
}

/// [`laplacian_pe_with_eigenvalues`] of any joint-graph `L_sym` (`name` for the errors): the fuzz
/// target drives it with Laplacians of arbitrary edge lists and partitions.
///
/// # Errors
/// If `k > JOINTS − 1`, if `l` holds a value that is not finite, or if the graph is not connected.
pub fn laplacian_pe_of(
    l: &JointMatrix,
    k: usize,
    name: &str,
) -> anyhow::Result<Vec<(f64, [f32; JOINTS])>> {
    if k > JOINTS - 1 {
        bail!(
            "--pe {k} is too large: the {JOINTS}-joint graph has only {} non-trivial eigenvectors",
            JOINTS - 1
        );
    }
    ensure!(
        l.iter().flatten().all(|v| v.is_finite()),
        "the {name} Laplacian holds a value that is not finite"
    );
    // Exact and cheap before the eigensolver's numerical test: a graph split into parts has no
    // single trivial eigenvector.
    let parts = components(l);
    ensure!(
        parts == 1,
        "the {name} graph is not connected ({parts} components): no single trivial eigenvector"
    );
    let l = submatrix(l, |_| true);
    let eig = SymmetricEigen::new(l);
    let mut order: Vec<usize> = (0..JOINTS).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    ensure!(
        values[0].abs() < DEGENERATE && values[1] > DEGENERATE,
        "the {} graph is not connected (eigenvalues {:.3e}, {:.3e}): no single trivial eigenvector",
        name,
        values[0],
        values[1]
    );
    let mut out = Vec::with_capacity(k);
    let mut start = 1;
    while out.len() < k {
        let mut end = start + 1;
        while end < JOINTS && values[end] - values[end - 1] < DEGENERATE {
            end += 1;
        }
        let basis: Vec<DVector<f64>> = order[start..end]
            .iter()
            .map(|&i| eig.eigenvectors.column(i).into_owned())
            .collect();
        for (v, &lambda) in canonical_basis(&basis).iter().zip(&values[start..end]) {
            if out.len() == k {
                break;
            }
            let mut f = [0.0f32; JOINTS];
            for (x, y) in f.iter_mut().zip(v.iter()) {
                *x = *y as f32;
            }
            out.push((lambda, f));
        }
        start = end;
    }
    Ok(out)
}

/// The basis of span(`basis`) (orthonormal vectors) that depends only on the span: Gram–Schmidt over
/// the projector's columns `P e_0, P e_1, …`, each vector then signed by [`fix_sign`].
fn canonical_basis(basis: &[DVector<f64>]) -> Vec<DVector<f64>> {
    let n = basis.first().map_or(0, |b| b.len());
    let mut out: Vec<DVector<f64>> = Vec::with_capacity(basis.len());
    for j in 0..n {
        if out.len() == basis.len() {
            break;
        }
        // P e_j = Σ_b b_j b.
        let mut r = DVector::zeros(n);
        for b in basis {
            r.axpy(b[j], b, 1.0);
        }
        // Twice, for numerical orthogonality ("twice is enough").
        for _ in 0..2 {
            for q in &out {
                let c = q.dot(&r);
                r.axpy(-c, q, 1.0);
            }
        }
        let norm = r.norm();
        if norm > 1e-6 {
            out.push(fix_sign(r / norm));
        }
    }
    out
}

/// Makes the largest-magnitude component positive; among components within [`SIGN_TIE`] of the
/// largest, the lowest index decides.
fn fix_sign(v: DVector<f64>) -> DVector<f64> {
    let max = v.amax();
    match v.iter().find(|x| x.abs() >= max - SIGN_TIE) {
        Some(&x) if x < 0.0 => -v,
        _ => v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stgt_core::graph::adjacency;

    fn lsym64(set: GraphKind) -> DMatrix<f64> {
        submatrix(&graph_lsym(set), |_| true)
    }

    #[test]
    fn pe_vectors_are_orthonormal_eigenvectors() {
        for set in GraphKind::ALL {
            let l = lsym64(set);
            let pe = laplacian_pe_with_eigenvalues(set, 16).unwrap();
            assert_eq!(pe.len(), 16);
            let vs: Vec<DVector<f64>> = pe
                .iter()
                .map(|(_, v)| DVector::from_iterator(JOINTS, v.iter().map(|&x| f64::from(x))))
                .collect();
            // Trivial eigenvector ∝ D^{1/2} 1: every PE vector must be orthogonal to it.
            let d = DVector::from_iterator(
                JOINTS,
                adjacency(set)
                    .iter()
                    .map(|r| r.iter().map(|&x| f64::from(x)).sum::<f64>().sqrt()),
            )
            .normalize();
            let mut last = 0.0;
            for (i, ((lambda, _), v)) in pe.iter().zip(&vs).enumerate() {
                let rayleigh = v.dot(&(&l * v));
                assert!((rayleigh - lambda).abs() < 1e-6, "{set:?} {i}");
                assert!(
                    (&l * v - v * rayleigh).norm() < 1e-5,
                    "{set:?} {i} not an eigenvector"
                );
                assert!((v.norm() - 1.0).abs() < 1e-6);
                assert!(
                    d.dot(v).abs() < 1e-5,
                    "{set:?} {i} not orthogonal to the trivial one"
                );
                assert!(
                    *lambda > 1e-6 && *lambda >= last - 1e-12,
                    "ascending, non-trivial"
                );
                last = *lambda;
                for (j, w) in vs.iter().enumerate().take(i) {
                    assert!(v.dot(w).abs() < 1e-5, "{set:?} {i}·{j}");
                }
                // Sign rule: the first near-largest component is positive.
                let max = v.amax();
                let lead = v.iter().find(|x| x.abs() >= max - 1e-6).unwrap();
                assert!(*lead > 0.0, "{set:?} {i}");
            }
        }
    }

    #[test]
    fn pe_is_deterministic_and_nested() {
        let a = laplacian_pe(GraphKind::CM, 8).unwrap();
        let b = laplacian_pe(GraphKind::CM, 8).unwrap();
        assert_eq!(a, b);
        let c = laplacian_pe(GraphKind::CM, 3).unwrap();
        assert_eq!(&a[..3], &c[..]);
        assert!(laplacian_pe(GraphKind::C, 0).unwrap().is_empty());
        assert_eq!(laplacian_pe(GraphKind::C, 49).unwrap().len(), 49);
        // The once-solved encoding is exactly the one solved for each k.
        for set in [GraphKind::C, GraphKind::CM] {
            for k in [1, 4, 8, 17, 49] {
                let direct = laplacian_pe_of(&graph_lsym(set), k, set.name()).unwrap();
                assert_eq!(laplacian_pe_with_eigenvalues(set, k).unwrap(), direct);
            }
        }
        assert!(laplacian_pe(GraphKind::C, 50).is_err());
    }

    #[test]
    fn a_graph_in_two_parts_is_refused_before_the_eigensolver() {
        // Joint 0 alone, the other 49 a chain: two components.
        let mut a = [[0.0f32; JOINTS]; JOINTS];
        for j in 1..JOINTS - 1 {
            a[j][j + 1] = 1.0;
            a[j + 1][j] = 1.0;
        }
        let l = stgt_core::graph::normalized_laplacian(&a);
        let e = laplacian_pe_of(&l, 2, "split").unwrap_err().to_string();
        assert!(e.contains("not connected (2 components)"), "{e}");
        a[0][1] = 1.0;
        a[1][0] = 1.0;
        let l = stgt_core::graph::normalized_laplacian(&a);
        assert_eq!(laplacian_pe_of(&l, 2, "joined").unwrap().len(), 2);
    }

    #[test]
    fn too_many_vectors_is_an_error() {
        let e = laplacian_pe(GraphKind::C, 50).unwrap_err();
        assert!(e.to_string().contains("only 49"), "{e}");
    }

    #[test]
    fn canonical_basis_ignores_the_solvers_choice() {
        // Two orthonormal bases of the same plane in R^4 give the same canonical basis.
        let e = |v: [f64; 4]| DVector::from_column_slice(&v).normalize();
        let a = [e([1.0, 1.0, 0.0, 0.0]), e([0.0, 0.0, 1.0, -1.0])];
        let (c, s) = (0.6f64, 0.8f64);
        let b = [&a[0] * c + &a[1] * s, &a[1] * c - &a[0] * s];
        let (ca, cb) = (canonical_basis(&a), canonical_basis(&b));
        for (x, y) in ca.iter().zip(&cb) {
            assert!((x - y).norm() < 1e-12, "{x} vs {y}");
        }
        // And the sign convention: the first near-largest entry is positive.
        let v = fix_sign(e([0.0, -1.0, 1.0, 0.5]));
        assert!(v[1] > 0.0 && v[2] < 0.0);
    }
}
