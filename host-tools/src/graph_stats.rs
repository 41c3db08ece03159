//! `host-tools graph`: the skeleton graph's counts and spectra, and the Laplacian positional encoding.
//!
//! The positional encoding (DESIGN §3, Dwivedi & Bresson 2020) is computed here, on the host, with
//! nalgebra in f64, and stored in the model file; the device never solves an eigenproblem.

use anyhow::{Context, bail, ensure};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use stgt_core::graph::edges::{C_EDGES, CM_EDGES, M_EDGES};
use stgt_core::graph::{
    EdgeSet, JOINT_NAMES, JOINTS, JointMatrix, Part, adjacency, graph_lsym, part_adjacency,
    part_lsym, spatial_lsym,
};

/// The paper's edge counts (Table 1): C and C&M. Its motion set has 18 edges (§IV-C-1).
pub const PAPER_C_EDGES: usize = 55;
/// See [`PAPER_C_EDGES`].
pub const PAPER_CM_EDGES: usize = 73;

/// Eigenvalues closer than this (f64, on a matrix with entries of order 1) are one eigenspace.
const DEGENERATE: f64 = 1e-8;
/// Components within this of the largest magnitude count as tied for the sign rule.
const SIGN_TIE: f64 = 1e-9;

/// Arguments of `host-tools graph`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print joints, edge counts (ours beside the paper's 55 C / 73 C&M), part sizes and the
    /// eigenvalue ranges of every L_sym. The default when no other flag is given.
    #[arg(long)]
    pub stats: bool,
    /// Print the K smallest non-trivial eigenvectors of the whole-graph normalised Laplacian (the
    /// spatial positional encoding), one row per joint, with their eigenvalues (K in 1..=49).
    #[arg(long, value_name = "K", value_parser = pe_arg)]
    pub pe: Option<usize>,
    /// Edge set for --pe: `c` (connectivity) or `c+m` (connectivity and motion).
    #[arg(long, value_name = "SET", default_value = "c+m", value_parser = parse_edge_set)]
    pub set: EdgeSet,
}

/// Parses `c` or `c+m` (as in configs) into an [`EdgeSet`].
pub fn parse_edge_set(s: &str) -> anyhow::Result<EdgeSet> {
    EdgeSet::ALL
        .into_iter()
        .find(|e| e.name().eq_ignore_ascii_case(s))
        .with_context(|| format!("unknown edge set {s:?}: expected `c` or `c+m`"))
}

/// Parses `--pe K`: the graph has `JOINTS − 1` non-trivial eigenvectors, and 0 prints nothing.
fn pe_arg(s: &str) -> Result<usize, String> {
    let k: usize = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (1..JOINTS).contains(&k) {
        Ok(k)
    } else {
        Err(format!("{k} is outside 1..={}", JOINTS - 1))
    }
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.stats || args.pe.is_none() {
        print!("{}", stats_report()?);
    }
    if let Some(k) = args.pe {
        let pe = laplacian_pe_with_eigenvalues(args.set, k)?;
        println!(
            "Laplacian PE, edge set {}: {k} smallest non-trivial eigenvectors of the whole-graph L_sym",
            args.set.name()
        );
        print!("{:>14}", "eigenvalue");
        for (l, _) in &pe {
            print!(" {l:>8.5}");
        }
        println!();
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            print!("{j:>2} {name:<11}");
            for (_, v) in &pe {
                print!(" {:>8.5}", v[j]);
            }
            println!();
        }
    }
    Ok(())
}

/// The `--stats` text.
pub fn stats_report() -> anyhow::Result<String> {
    use std::fmt::Write;
    let mut s = String::new();
    let count = |set| edge_count(&adjacency(set));
    writeln!(s, "joints: {JOINTS}")?;
    writeln!(s, "edges               ours  paper")?;
    writeln!(
        s,
        "  connectivity C    {:>4}  {PAPER_C_EDGES:>5}",
        count(EdgeSet::Connectivity)
    )?;
    writeln!(
        s,
        "  motion M          {M_EDGES:>4}  {:>5}",
        PAPER_CM_EDGES - PAPER_C_EDGES
    )?;
    writeln!(
        s,
        "  C&M               {:>4}  {PAPER_CM_EDGES:>5}",
        count(EdgeSet::ConnectivityMotion)
    )?;
    ensure!(
        count(EdgeSet::Connectivity) == C_EDGES && count(EdgeSet::ConnectivityMotion) == CM_EDGES,
        "adjacency disagrees with the edge lists"
    );
    writeln!(
        s,
        "parts (the hand wrist points 8 and 29 are shared with the upper limb)"
    )?;
    for part in Part::ALL {
        writeln!(
            s,
            "  {:<11} {:>2} joints, {:>2} C edges, {:>2} C&M edges",
            part.name(),
            part.len(),
            edge_count(&part_adjacency(EdgeSet::Connectivity, part)),
            edge_count(&part_adjacency(EdgeSet::ConnectivityMotion, part)),
        )?;
    }
    writeln!(
        s,
        "L_sym eigenvalues (min .. max)     C                     C&M"
    )?;
    for (name, matrix) in spectrum_rows() {
        let (c0, c1) = matrix(EdgeSet::Connectivity);
        let (m0, m1) = matrix(EdgeSet::ConnectivityMotion);
        writeln!(
            s,
            "  {name:<22} {c0:>9.6} .. {c1:.6}   {m0:>9.6} .. {m1:.6}"
        )?;
    }
    Ok(s)
}

/// Row name and the eigenvalue range of each `L_sym` the stats report, per edge set.
type SpectrumRow = (String, Box<dyn Fn(EdgeSet) -> (f64, f64)>);

fn spectrum_rows() -> Vec<SpectrumRow> {
    let mut rows: Vec<SpectrumRow> = Part::ALL
        .into_iter()
        .map(|part| -> SpectrumRow {
            (
                format!("part {}", part.name()),
                Box::new(move |set| spectrum_range(&part_lsym(set, part), |j| part.contains(j))),
            )
        })
        .collect();
    rows.push((
        "partitioned (eq. 3)".into(),
        Box::new(|set| spectrum_range(&spatial_lsym(set), |_| true)),
    ));
    rows.push((
        "whole graph".into(),
        Box::new(|set| spectrum_range(&graph_lsym(set), |_| true)),
    ));
    rows
}

fn edge_count(a: &JointMatrix) -> usize {
    a.iter().flatten().filter(|&&x| x != 0.0).count() / 2
}

/// Widens the rows and columns of `m` whose joint satisfies `keep` to an f64 matrix.
fn submatrix(m: &JointMatrix, keep: impl Fn(usize) -> bool) -> DMatrix<f64> {
    let idx: Vec<usize> = (0..JOINTS).filter(|&j| keep(j)).collect();
    DMatrix::from_fn(idx.len(), idx.len(), |r, c| f64::from(m[idx[r]][idx[c]]))
}

/// Smallest and largest eigenvalue of the principal submatrix of `m` on the joints `keep` selects.
pub fn spectrum_range(m: &JointMatrix, keep: impl Fn(usize) -> bool) -> (f64, f64) {
    let ev = SymmetricEigen::new(submatrix(m, keep)).eigenvalues;
    (ev.min(), ev.max())
}

/// The Laplacian positional encoding: `k` vectors over the 50 joints, see
/// [`laplacian_pe_with_eigenvalues`].
pub fn laplacian_pe(set: EdgeSet, k: usize) -> anyhow::Result<Vec<[f32; JOINTS]>> {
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
    set: EdgeSet,
    k: usize,
) -> anyhow::Result<Vec<(f64, [f32; JOINTS])>> {
    laplacian_pe_of(&graph_lsym(set), k, set.name())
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

    fn lsym64(set: EdgeSet) -> DMatrix<f64> {
        submatrix(&graph_lsym(set), |_| true)
    }

    #[test]
    fn pe_vectors_are_orthonormal_eigenvectors() {
        for set in EdgeSet::ALL {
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
        let a = laplacian_pe(EdgeSet::ConnectivityMotion, 8).unwrap();
        let b = laplacian_pe(EdgeSet::ConnectivityMotion, 8).unwrap();
        assert_eq!(a, b);
        let c = laplacian_pe(EdgeSet::ConnectivityMotion, 3).unwrap();
        assert_eq!(&a[..3], &c[..]);
        assert!(laplacian_pe(EdgeSet::Connectivity, 0).unwrap().is_empty());
        assert_eq!(pe_arg("0").unwrap_err(), "0 is outside 1..=49");
        assert_eq!(pe_arg("50").unwrap_err(), "50 is outside 1..=49");
        assert_eq!(pe_arg("49"), Ok(49));
        assert_eq!(laplacian_pe(EdgeSet::Connectivity, 49).unwrap().len(), 49);
    }

    #[test]
    fn too_many_vectors_is_an_error() {
        let e = laplacian_pe(EdgeSet::Connectivity, 50).unwrap_err();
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

    #[test]
    fn stats_name_our_and_the_papers_counts() {
        let s = stats_report().unwrap();
        assert!(s.contains("connectivity C      49     55"), "{s}");
        assert!(s.contains("C&M                 67     73"), "{s}");
        assert!(
            s.contains("left hand   21 joints, 20 C edges, 29 C&M edges"),
            "{s}"
        );
        assert!(
            s.contains("upper limb  10 joints,  9 C edges,  9 C&M edges"),
            "{s}"
        );
    }

    #[test]
    fn edge_set_names_parse() {
        assert_eq!(parse_edge_set("c").unwrap(), EdgeSet::Connectivity);
        assert_eq!(parse_edge_set("C+M").unwrap(), EdgeSet::ConnectivityMotion);
        assert!(parse_edge_set("m").is_err());
    }
}
