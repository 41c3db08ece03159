//! Spatial edge sets of the skeleton graph (paper eq. 1): connectivity C and motion M.
//!
//! Contract: every set is `const` data, checked at compile time to hold only joints `< JOINTS`, no self
//! loops and no duplicate edge (in either orientation). Edges are undirected; each is listed once as
//! `(a, b)` with `a < b` where that reads naturally, but users must not rely on the orientation.
//!
//! Connectivity C (49 edges):
//! - upper-limb tree (7): nose–neck, neck–shoulder, shoulder–elbow, elbow–wrist on both sides;
//! - arm–hand ties (2): body wrist 4 – right hand wrist 29, body wrist 7 – left hand wrist 8. The PT layout
//!   keeps the body model's wrist estimate and the hand model's wrist point as two joints; without these
//!   edges each hand would be a component of its own and the whole-graph Laplacian (used for the
//!   positional encoding) would have three zero eigenvalues instead of one;
//! - each hand's OpenPose tree (20 per hand): wrist → thumb CMC and wrist → each finger MCP, then along
//!   each finger to its tip.
//!
//! Motion M (18 edges, paper §III-A and Table 1): per hand, chains across the four non-thumb fingers
//! (index–middle, middle–ring, ring–pinky) at each of the MCP, PIP and DIP joints: 3 × 3 × 2.
//!
//! The paper reports 55 C and 73 C&M edges for its (unpublished) layout; ours are 49 and 67. The 18 motion
//! edges agree; the difference of 6 is in the connectivity tree, which the paper does not list.

use super::joints::{HAND_POINTS, JOINTS, L_HAND, R_HAND};

/// An undirected edge between two joints.
pub type Edge = (u8, u8);

/// Which spatial edges make up the graph (paper Table 1): C or C&M. The model file's tag
/// (`stgt-weights`), so the file, the configs and the graph code name the same two sets.
pub use stgt_weights::GraphKind;

/// The edges of `kind`.
pub const fn edges_of(kind: GraphKind) -> &'static [Edge] {
    match kind {
        GraphKind::C => &CONNECTIVITY,
        GraphKind::CM => &CONNECTIVITY_MOTION,
    }
}

/// Edges of the upper-limb tree.
pub const UPPER_LIMB_EDGES: [Edge; 7] = [(0, 1), (1, 2), (2, 3), (3, 4), (1, 5), (5, 6), (6, 7)];

/// Edges tying each hand's wrist point to the body's wrist estimate (signer's right, then left).
pub const WRIST_TIES: [Edge; 2] = [(4, R_HAND as u8), (7, L_HAND as u8)];

/// Edges of one hand's OpenPose tree.
pub const HAND_TREE_EDGES: usize = 20;
/// Motion edges of one hand.
pub const HAND_MOTION_EDGES: usize = 9;

/// The OpenPose hand tree for the hand whose wrist point is `base`: five chains of four from the wrist.
#[allow(
    clippy::indexing_slicing,
    reason = "evaluated only in const items, where an out-of-bounds index is a compile error"
)]
const fn hand_tree(base: u8) -> [Edge; HAND_TREE_EDGES] {
    let mut out = [(0, 0); HAND_TREE_EDGES];
    let mut finger = 0;
    while finger < 5 {
        // Finger f occupies hand points 1 + 4f ..= 4 + 4f (thumb: CMC, MCP, IP, tip; others MCP..tip).
        let first = base + 1 + 4 * finger;
        let k = 4 * finger as usize;
        out[k] = (base, first);
        out[k + 1] = (first, first + 1);
        out[k + 2] = (first + 1, first + 2);
        out[k + 3] = (first + 2, first + 3);
        finger += 1;
    }
    out
}

/// Motion edges for the hand whose wrist point is `base`: for MCP, PIP, DIP in turn, index–middle,
/// middle–ring, ring–pinky.
#[allow(
    clippy::indexing_slicing,
    reason = "evaluated only in const items, where an out-of-bounds index is a compile error"
)]
const fn hand_motion(base: u8) -> [Edge; HAND_MOTION_EDGES] {
    let mut out = [(0, 0); HAND_MOTION_EDGES];
    let mut level = 0; // 0 MCP, 1 PIP, 2 DIP
    while level < 3 {
        let mut pair = 0; // index–middle, middle–ring, ring–pinky
        while pair < 3 {
            // Non-thumb finger f (0 index .. 3 pinky) starts at hand point 5 + 4f.
            let a = base + 5 + 4 * pair + level;
            out[(3 * level + pair) as usize] = (a, a + 4);
            pair += 1;
        }
        level += 1;
    }
    out
}

#[allow(
    clippy::indexing_slicing,
    reason = "evaluated only in const items, where an out-of-bounds index is a compile error"
)]
const fn concat<const A: usize, const B: usize, const N: usize>(
    a: [Edge; A],
    b: [Edge; B],
) -> [Edge; N] {
    assert!(A + B == N);
    let mut out = [(0, 0); N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// Left hand tree (points 8–28).
pub const LEFT_HAND_EDGES: [Edge; HAND_TREE_EDGES] = hand_tree(L_HAND as u8);
/// Right hand tree (points 29–49).
pub const RIGHT_HAND_EDGES: [Edge; HAND_TREE_EDGES] = hand_tree(R_HAND as u8);

/// Number of connectivity edges.
pub const C_EDGES: usize = UPPER_LIMB_EDGES.len() + WRIST_TIES.len() + 2 * HAND_TREE_EDGES;
/// Number of motion edges.
pub const M_EDGES: usize = 2 * HAND_MOTION_EDGES;
/// Number of edges of C&M.
pub const CM_EDGES: usize = C_EDGES + M_EDGES;

/// Connectivity C: upper limb, wrist ties, left hand, right hand.
pub const CONNECTIVITY: [Edge; C_EDGES] = concat::<9, 40, C_EDGES>(
    concat::<7, 2, 9>(UPPER_LIMB_EDGES, WRIST_TIES),
    concat::<20, 20, 40>(LEFT_HAND_EDGES, RIGHT_HAND_EDGES),
);
/// Motion M: left hand, then right hand.
pub const MOTION: [Edge; M_EDGES] =
    concat::<9, 9, M_EDGES>(hand_motion(L_HAND as u8), hand_motion(R_HAND as u8));
/// C&M: C followed by M.
pub const CONNECTIVITY_MOTION: [Edge; CM_EDGES] =
    concat::<C_EDGES, M_EDGES, CM_EDGES>(CONNECTIVITY, MOTION);

/// Compile-time validity: joints in range, no self loops, no duplicates in either orientation.
#[allow(
    clippy::indexing_slicing,
    reason = "evaluated only in const items, where an out-of-bounds index is a compile error"
)]
const fn valid(edges: &[Edge]) -> bool {
    let mut i = 0;
    while i < edges.len() {
        let (a, b) = edges[i];
        if a as usize >= JOINTS || b as usize >= JOINTS || a == b {
            return false;
        }
        let mut j = i + 1;
        while j < edges.len() {
            let (c, d) = edges[j];
            if (a == c && b == d) || (a == d && b == c) {
                return false;
            }
            j += 1;
        }
        i += 1;
    }
    true
}

const _: () = assert!(valid(&CONNECTIVITY_MOTION));
const _: () = assert!(C_EDGES == 49 && M_EDGES == 18 && CM_EDGES == 67);
const _: () = assert!(HAND_POINTS == 21 && HAND_TREE_EDGES == HAND_POINTS - 1);

#[cfg(test)]
mod tests {
    use super::super::joints::JOINT_NAMES;
    use super::*;

    fn named(e: Edge) -> (&'static str, &'static str) {
        (JOINT_NAMES[e.0 as usize], JOINT_NAMES[e.1 as usize])
    }

    #[test]
    fn counts() {
        assert_eq!(edges_of(GraphKind::C).len(), 49);
        assert_eq!(MOTION.len(), 18);
        assert_eq!(edges_of(GraphKind::CM).len(), 67);
        assert_eq!(&CONNECTIVITY_MOTION[..C_EDGES], &CONNECTIVITY[..]);
    }

    #[test]
    fn connectivity_is_a_spanning_tree() {
        // 49 edges on 50 joints, all reachable from the nose: a tree.
        let mut seen = [false; JOINTS];
        seen[0] = true;
        let mut grew = true;
        while grew {
            grew = false;
            for &(a, b) in &CONNECTIVITY {
                let (a, b) = (a as usize, b as usize);
                if seen[a] != seen[b] {
                    seen[a] = true;
                    seen[b] = true;
                    grew = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(CONNECTIVITY.len(), JOINTS - 1);
    }

    #[test]
    fn edges_by_name() {
        let c: Vec<_> = CONNECTIVITY.iter().map(|&e| named(e)).collect();
        for want in [
            ("NOSE", "NECK"),
            ("NECK", "L_SHOULDER"),
            ("R_ELBOW", "R_WRIST"),
            ("R_WRIST", "R_WRIST_H"),
            ("L_WRIST", "L_WRIST_H"),
            ("L_WRIST_H", "L_THUMB_CMC"),
            ("L_THUMB_IP", "L_THUMB_TIP"),
            ("R_WRIST_H", "R_PINKY_MCP"),
            ("R_RING_DIP", "R_RING_TIP"),
        ] {
            assert!(c.contains(&want), "{want:?} missing");
        }
        // No bone between fingers in C.
        assert!(!c.contains(&("L_INDEX_MCP", "L_MIDDLE_MCP")));
        let m: Vec<_> = MOTION.iter().map(|&e| named(e)).collect();
        assert_eq!(
            &m[..9],
            &[
                ("L_INDEX_MCP", "L_MIDDLE_MCP"),
                ("L_MIDDLE_MCP", "L_RING_MCP"),
                ("L_RING_MCP", "L_PINKY_MCP"),
                ("L_INDEX_PIP", "L_MIDDLE_PIP"),
                ("L_MIDDLE_PIP", "L_RING_PIP"),
                ("L_RING_PIP", "L_PINKY_PIP"),
                ("L_INDEX_DIP", "L_MIDDLE_DIP"),
                ("L_MIDDLE_DIP", "L_RING_DIP"),
                ("L_RING_DIP", "L_PINKY_DIP"),
            ]
        );
        assert_eq!(m[9], ("R_INDEX_MCP", "R_MIDDLE_MCP"));
        assert_eq!(m[17], ("R_RING_DIP", "R_PINKY_DIP"));
    }
}
