//! Adjacency, degree and symmetric normalised Laplacian of the spatial graph (paper eq. 1–3).
//!
//! `L_sym = I − D^-1/2 A D^-1/2`. The paper prints `D^1/2` on the right of eq. 2; that is a typo (with it
//! the matrix is not symmetric and its spectrum is not bounded), and docs/DESIGN.md §3 fixes it as
//! above. Entries are `1` on the diagonal and `−1/√(dᵢdⱼ)` for neighbours `i, j`, computed as one
//! `sqrtf` of the exact degree product, so every entry is correctly rounded and the matrix is
//! exactly symmetric. A node without neighbours keeps `1` on the diagonal (`D^-1/2` taken as 0
//! there), so `L_sym` stays `I − (normalised adjacency)` and its eigenvalues stay in `[0, 2]`.
//!
//! Matrices are returned by value (`[[f32; JOINTS]; JOINTS]` is 10 KB); nothing allocates or panics.

use crate::math::sqrt as sqrtf;

use super::edges::{GraphKind, edges_of};
use super::joints::JOINTS;
use super::partition::{Part, multiplicity};

/// A dense matrix over the joints, row-major.
pub type JointMatrix = [[f32; JOINTS]; JOINTS];

/// Symmetric 0/1 adjacency of an edge list over `N` nodes; edges naming a node `>= N` are ignored.
fn adjacency_of<const N: usize>(
    edges: &[(u8, u8)],
    keep: impl Fn((u8, u8)) -> bool,
) -> [[f32; N]; N] {
    let mut a = [[0.0; N]; N];
    for &(i, j) in edges.iter().filter(|&&e| keep(e)) {
        for (r, c) in [(i, j), (j, i)] {
            if let Some(x) = a
                .get_mut(usize::from(r))
                .and_then(|row| row.get_mut(usize::from(c)))
            {
                *x = 1.0;
            }
        }
    }
    a
}

/// Whole-graph adjacency of `set`, without self loops (eq. 1).
pub fn adjacency(set: GraphKind) -> JointMatrix {
    adjacency_of(edges_of(set), |_| true)
}

/// Adjacency of one part's sub-graph, embedded in the joint matrix (zero outside the part).
pub fn part_adjacency(set: GraphKind, part: Part) -> JointMatrix {
    adjacency_of(edges_of(set), |e| part.contains_edge(e))
}

/// Degrees `dᵢ = Σⱼ Aᵢⱼ` (the diagonal of `D`).
pub fn degree<const N: usize>(a: &[[f32; N]; N]) -> [f32; N] {
    let mut d = [0.0; N];
    for (di, row) in d.iter_mut().zip(a) {
        // Sequential left-to-right sum: a fixed order keeps results bit-identical everywhere.
        *di = row.iter().fold(0.0, |s, &x| s + x);
    }
    d
}

/// `I − D^-1/2 A D^-1/2` of any symmetric non-negative adjacency `a` (eq. 2, corrected).
pub fn normalized_laplacian<const N: usize>(a: &[[f32; N]; N]) -> [[f32; N]; N] {
    let d = degree(a);
    let mut l = [[0.0; N]; N];
    for (i, ((row, arow), &di)) in l.iter_mut().zip(a).zip(&d).enumerate() {
        for (j, ((x, &aij), &dj)) in row.iter_mut().zip(arow).zip(&d).enumerate() {
            let eye = if i == j { 1.0 } else { 0.0 };
            let dd = di * dj;
            *x = if aij != 0.0 && dd > 0.0 {
                eye - aij / sqrtf(dd)
            } else {
                eye
            };
        }
    }
    l
}

/// `L_sym` of the whole graph of `set`, ignoring the partition; the host's Laplacian positional
/// encoding (docs/DESIGN.md §3) is computed from this matrix.
pub fn graph_lsym(set: GraphKind) -> JointMatrix {
    normalized_laplacian(&adjacency(set))
}

/// `L_sym` of one part (`L^l`, `L^r` or `L^u` of eq. 3), embedded in the joint matrix: the part's
/// rows and columns hold its Laplacian over its own sub-graph (degrees counted inside the part); every
/// entry in a row or column of a joint outside the part is zero.
pub fn part_lsym(set: GraphKind, part: Part) -> JointMatrix {
    let mut l = normalized_laplacian(&part_adjacency(set, part));
    for (i, row) in l.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            if !(part.contains(i) && part.contains(j)) {
                *x = 0.0;
            }
        }
    }
    l
}

/// The partitioned spatial Laplacian of eq. 3, over all 50 joints.
///
/// Eq. 3 is block-diagonal because the paper draws the parts as disjoint blocks, yet it also says that
/// adjacent parts share the wrist. Here the parts overlap in the hands' wrist points 8 and 29 (see
/// [`super::partition`]), so the blocks are assembled and the overlap is normalised:
///
/// `L = M^-1/2 (Σ_p P_pᵀ L_p P_p) M^-1/2`, with `M = diag(mᵢ)`, `mᵢ` the number of parts holding joint `i`.
///
/// - An entry between two joints of different parts is 0 (the "O" blocks of eq. 3); an entry inside one
///   part, away from the shared wrists, is that part's `L_p` entry unchanged.
/// - A shared wrist point keeps `1` on the diagonal (`(1 + 1)/2`) and its entries towards neighbours in
///   either part are that part's `−1/√(dᵢdⱼ)` times `1/√2`: towards a finger base `−1/√(5·d)/√2`
///   (degree 5 inside the hand), towards the body wrist `−1/√(1·2)/√2 = −1/2` (degree 1 in the arm).
///   The whole-graph `L_sym` has `−1/√(6·d)` and `−1/√(6·2)` there; everywhere else the two agree.
/// - The spectrum stays in `[0, 2]`: with `y = M^-1/2 x`, `xᵀLx = Σ_p y_pᵀ L_p y_p`, which lies in
///   `[0, 2 Σ_p |y_p|²] = [0, 2 Σᵢ mᵢ yᵢ²] = [0, 2 |x|²]`.
///
/// Permuting joints so that each part is contiguous would need a 52×52 matrix to show blocks literally;
/// the model indexes joints, so the 50×50 form is what it uses.
pub fn spatial_lsym(set: GraphKind) -> JointMatrix {
    let mut l = [[0.0; JOINTS]; JOINTS];
    for part in Part::ALL {
        let lp = part_lsym(set, part);
        for (row, prow) in l.iter_mut().zip(&lp) {
            for (x, &p) in row.iter_mut().zip(prow) {
                *x += p;
            }
        }
    }
    for (i, row) in l.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            // Multiplicities are 1 or 2, so the product is exact and the scale is 1, 1/√2 or 1/2.
            let mm = (multiplicity(i) * multiplicity(j)) as f32;
            if mm > 1.0 {
                *x /= sqrtf(mm);
            }
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::super::edges::{C_EDGES, CM_EDGES};
    use super::super::joints::*;
    use super::super::test_support::{eigenvalues, to_f64};
    use super::*;

    const EPS: f32 = 1e-6;

    #[test]
    fn path_of_three_by_hand() {
        // 0 – 1 – 2: degrees 1, 2, 1; neighbour entries −1/√2.
        let a: [[f32; 3]; 3] = adjacency_of(&[(0, 1), (1, 2)], |_| true);
        assert_eq!(a, [[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]);
        assert_eq!(degree(&a), [1.0, 2.0, 1.0]);
        let l = normalized_laplacian(&a);
        let h = core::f32::consts::FRAC_1_SQRT_2;
        let want = [[1.0, -h, 0.0], [-h, 1.0, -h], [0.0, -h, 1.0]];
        for (r, w) in l.iter().zip(&want) {
            for (x, y) in r.iter().zip(w) {
                assert!((x - y).abs() < EPS, "{l:?}");
            }
        }
        // Spectrum of the 3-path: 0, 1, 2 (to f32 rounding of 1/√2).
        let ev = eigenvalues(&to_f64(&l));
        for (e, w) in ev.iter().zip([0.0, 1.0, 2.0]) {
            assert!((e - w).abs() < 1e-7, "{ev:?}");
        }
    }

    #[test]
    fn star_by_hand() {
        // Centre 0 with leaves 1..=4: centre degree 4, leaves 1, neighbour entries −1/2.
        let a: [[f32; 5]; 5] = adjacency_of(&[(0, 1), (0, 2), (0, 3), (0, 4)], |_| true);
        assert_eq!(degree(&a), [4.0, 1.0, 1.0, 1.0, 1.0]);
        let l = normalized_laplacian(&a);
        for (i, row) in l.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                let want = if i == j {
                    1.0
                } else if i == 0 || j == 0 {
                    -0.5
                } else {
                    0.0
                };
                assert_eq!(x, want, "({i},{j})");
            }
        }
        // A star K_{1,n} has normalised-Laplacian spectrum 0, 1 (n−1 times), 2.
        let ev = eigenvalues(&to_f64(&l));
        for (e, w) in ev.iter().zip([0.0, 1.0, 1.0, 1.0, 2.0]) {
            assert!((e - w).abs() < 1e-9, "{ev:?}");
        }
    }

    #[test]
    fn isolated_node_keeps_unit_diagonal() {
        let a: [[f32; 3]; 3] = adjacency_of(&[(0, 1)], |_| true);
        let l = normalized_laplacian(&a);
        assert_eq!(l[2], [0.0, 0.0, 1.0]);
        assert_eq!(l[0], [1.0, -1.0, 0.0]);
    }

    #[test]
    fn out_of_range_edges_are_ignored() {
        let a: [[f32; 2]; 2] = adjacency_of(&[(0, 1), (1, 7), (9, 0)], |_| true);
        assert_eq!(a, [[0.0, 1.0], [1.0, 0.0]]);
    }

    #[test]
    fn edge_counts_from_the_matrix() {
        for (set, want) in [(GraphKind::C, C_EDGES), (GraphKind::CM, CM_EDGES)] {
            let a = adjacency(set);
            let ones: f32 = a.iter().flatten().sum();
            assert_eq!(ones as usize, 2 * want, "{set:?}");
            for (i, row) in a.iter().enumerate() {
                assert_eq!(row[i], 0.0, "self loop at {i}");
            }
        }
        assert_eq!((C_EDGES, CM_EDGES), (49, 67));
    }

    #[test]
    fn degrees_of_named_joints() {
        let d = degree(&adjacency(GraphKind::C));
        assert_eq!(d[NOSE], 1.0);
        assert_eq!(d[NECK], 3.0);
        assert_eq!(d[R_WRIST], 2.0); // elbow and hand wrist point
        assert_eq!(d[L_HAND], 6.0); // body wrist + five finger bases
        assert_eq!(d[L_HAND + 20], 1.0); // pinky tip
        let d = degree(&adjacency(GraphKind::CM));
        // Middle PIP: its MCP, DIP, index PIP and ring PIP.
        assert_eq!(d[R_HAND + 10], 4.0);
        // Index MCP: wrist, PIP, middle MCP.
        assert_eq!(d[R_HAND + 5], 3.0);
        assert_eq!(d[R_HAND + 4], 1.0); // thumb tip gains no motion edge
    }

    #[test]
    fn part_adjacencies_sum_to_the_whole_graph() {
        for set in GraphKind::ALL {
            let mut sum = [[0.0f32; JOINTS]; JOINTS];
            for part in Part::ALL {
                let a = part_adjacency(set, part);
                for (s, r) in sum.iter_mut().zip(&a) {
                    for (x, y) in s.iter_mut().zip(r) {
                        *x += y;
                    }
                }
            }
            assert_eq!(sum, adjacency(set));
        }
    }

    #[test]
    fn matrices_are_symmetric() {
        for set in GraphKind::ALL {
            let mats = [adjacency(set), graph_lsym(set), spatial_lsym(set)];
            for m in &mats {
                for (i, row) in m.iter().enumerate() {
                    for (j, &x) in row.iter().enumerate() {
                        assert_eq!(x.to_bits(), m[j][i].to_bits(), "{set:?} ({i},{j})");
                    }
                }
            }
        }
    }

    #[test]
    fn part_rows_annihilate_sqrt_degree() {
        // L_p D_p^{1/2} 1 = 0 on each part: the row structure of a normalised Laplacian.
        for set in GraphKind::ALL {
            for part in Part::ALL {
                let d = degree(&part_adjacency(set, part));
                let l = part_lsym(set, part);
                for (i, row) in l.iter().enumerate() {
                    let s: f32 = row.iter().zip(&d).map(|(x, dj)| x * dj.sqrt()).sum();
                    assert!(s.abs() < 1e-5, "{set:?} {part:?} row {i}: {s}");
                    if part.contains(i) {
                        assert_eq!(row[i], 1.0);
                    } else {
                        assert!(row.iter().all(|&x| x == 0.0));
                    }
                }
            }
        }
    }

    #[test]
    fn spatial_lsym_is_block_structured() {
        let h = core::f32::consts::FRAC_1_SQRT_2;
        for set in GraphKind::ALL {
            let l = spatial_lsym(set);
            let a = adjacency(set);
            for i in 0..JOINTS {
                assert_eq!(l[i][i], 1.0, "diagonal {i}");
                for j in 0..JOINTS {
                    let same_part = Part::ALL.iter().any(|p| p.contains(i) && p.contains(j));
                    if !same_part {
                        assert_eq!(l[i][j], 0.0, "({i},{j}) across parts");
                    }
                    if i != j && a[i][j] == 0.0 {
                        assert_eq!(l[i][j], 0.0, "({i},{j}) not neighbours");
                    }
                }
            }
            // Away from the shared wrist points the entries are the part's own.
            let lu = part_lsym(set, Part::UpperLimb);
            assert_eq!(l[NOSE][NECK], lu[NOSE][NECK]);
            assert_eq!(l[NOSE][NECK], -1.0 / 3.0f32.sqrt()); // degrees 1 and 3
            // Hand wrist point 29: degree 1 in the upper limb (body wrist 4, degree 2 there) and 5 in the
            // hand (finger bases; the index MCP has degree 2 in C, 3 in C&M).
            assert!((l[R_HAND][R_WRIST] - (-0.5)).abs() < EPS); // −1/√(1·2) · 1/√2
            let d_mcp = if set == GraphKind::C { 2.0 } else { 3.0f32 };
            let want = -h / (5.0 * d_mcp).sqrt();
            assert!((l[R_HAND][R_HAND + 5] - want).abs() < EPS);
            // The whole graph, unpartitioned, differs exactly there.
            let g = graph_lsym(set);
            assert!((g[R_HAND][R_WRIST] - (-1.0 / 12.0f32.sqrt())).abs() < EPS);
            for i in 0..JOINTS {
                for j in 0..JOINTS {
                    if multiplicity(i) == 1 && multiplicity(j) == 1 {
                        assert!((l[i][j] - g[i][j]).abs() < EPS, "({i},{j})");
                    }
                }
            }
            // Nothing ties the left hand to the right hand or the nose to a hand.
            assert_eq!(l[L_HAND][R_HAND], 0.0);
            assert_eq!(l[L_WRIST][R_WRIST], 0.0);
        }
    }

    #[test]
    fn spectra_lie_in_zero_two() {
        for set in GraphKind::ALL {
            let mut mats = vec![("whole", graph_lsym(set)), ("spatial", spatial_lsym(set))];
            for part in Part::ALL {
                mats.push((part.name(), part_lsym(set, part)));
            }
            for (name, m) in &mats {
                let ev = eigenvalues(&to_f64(m));
                let (lo, hi) = (ev[0], ev[ev.len() - 1]);
                assert!(
                    lo > -1e-6 && hi < 2.0 + 1e-6,
                    "{set:?} {name}: [{lo}, {hi}]"
                );
            }
            // The whole graph is connected: exactly one zero eigenvalue.
            let ev = eigenvalues(&to_f64(&graph_lsym(set)));
            assert!(
                ev[0].abs() < 1e-6 && ev[1] > 1e-3,
                "{set:?}: {:?}",
                &ev[..3]
            );
        }
    }
}
