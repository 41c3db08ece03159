//! The three-part partition of the skeleton (paper §III-A-1, eq. 3): left hand, right hand, upper limb.
//!
//! Membership (joint indices of [`super::joints`]):
//! - [`Part::LeftHand`] (21 joints): the left hand 8–28, i.e. exactly its OpenPose hand graph;
//! - [`Part::RightHand`] (21 joints): the right hand 29–49;
//! - [`Part::UpperLimb`] (10 joints): nose, neck, shoulders, elbows, body wrists 0–7 and both hands'
//!   wrist points 8 and 29, reached by the tie edges 7–8 and 4–29.
//!
//! Adjacent parts share a wrist, as the paper requires ("adjacent sub-graphs have at least one common
//! joint (the wrist joint)"): each hand's wrist point (8, 29) is the hand's root and the end of the arm.
//! Parts hold 10 + 21 + 21 = 52 joint slots for 50 joints; only 8 and 29 are shared.
//!
//! Why the hand's wrist point and not the body's wrist estimate (4, 7): the body wrist has degree 1 on
//! each side (elbow; hand), so with the overlap normalisation of [`super::laplacian::spatial_lsym`] the
//! partitioned matrix would equal the whole-graph `L_sym` entry for entry and the partition would have
//! no effect. Sharing the hand root (degree 5 in the hand, 1 in the arm) keeps the per-part degree
//! normalisation that the paper's partition is for.
//!
//! An edge belongs to the part that contains both of its ends. Checked at compile time: every edge of
//! C&M belongs to exactly one part (no edge joins the two shared wrist points), so the part
//! adjacencies sum to the whole-graph adjacency.

use super::edges::CONNECTIVITY_MOTION;
use super::joints::{HAND_POINTS, JOINTS, L_HAND, L_WRIST, R_HAND};

/// One part of the partition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Part {
    /// The signer's left hand (its 21 points).
    LeftHand,
    /// The signer's right hand (its 21 points).
    RightHand,
    /// Nose, neck, shoulders, elbows, body wrists and both hands' wrist points.
    UpperLimb,
}

impl Part {
    /// All parts, in the block order of eq. 3 (`L^l`, `L^r`, `L^u`).
    pub const ALL: [Part; 3] = [Part::LeftHand, Part::RightHand, Part::UpperLimb];

    /// Whether `joint` is in this part (false for any joint `>= JOINTS`).
    pub const fn contains(self, joint: usize) -> bool {
        match self {
            Part::LeftHand => joint >= L_HAND && joint < L_HAND + HAND_POINTS,
            Part::RightHand => joint >= R_HAND && joint < R_HAND + HAND_POINTS,
            Part::UpperLimb => joint <= L_WRIST || joint == L_HAND || joint == R_HAND,
        }
    }

    /// Number of joints in this part.
    pub const fn len(self) -> usize {
        let mut n = 0;
        let mut j = 0;
        while j < JOINTS {
            if self.contains(j) {
                n += 1;
            }
            j += 1;
        }
        n
    }

    /// Always false: no part is empty (present for the `len` convention).
    pub const fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// Whether both ends of the edge `(a, b)` are in this part.
    pub const fn contains_edge(self, (a, b): (u8, u8)) -> bool {
        self.contains(a as usize) && self.contains(b as usize)
    }

    /// Short name for reports.
    pub const fn name(self) -> &'static str {
        match self {
            Part::LeftHand => "left hand",
            Part::RightHand => "right hand",
            Part::UpperLimb => "upper limb",
        }
    }
}

/// In how many parts `joint` lies: 2 for the shared hand wrist points 8 and 29, 1 otherwise, 0 out of
/// range.
pub const fn multiplicity(joint: usize) -> usize {
    Part::LeftHand.contains(joint) as usize
        + Part::RightHand.contains(joint) as usize
        + Part::UpperLimb.contains(joint) as usize
}

#[allow(
    clippy::indexing_slicing,
    reason = "evaluated only in const items, where an out-of-bounds index is a compile error"
)]
const fn every_edge_in_one_part() -> bool {
    let mut i = 0;
    while i < CONNECTIVITY_MOTION.len() {
        let mut n = 0;
        let mut p = 0;
        while p < Part::ALL.len() {
            if Part::ALL[p].contains_edge(CONNECTIVITY_MOTION[i]) {
                n += 1;
            }
            p += 1;
        }
        if n != 1 {
            return false;
        }
        i += 1;
    }
    true
}

const fn every_joint_covered() -> bool {
    let mut j = 0;
    while j < JOINTS {
        let m = multiplicity(j);
        let shared = j == L_HAND || j == R_HAND;
        if (shared && m != 2) || (!shared && m != 1) {
            return false;
        }
        j += 1;
    }
    true
}

const _: () = assert!(every_edge_in_one_part());
const _: () = assert!(every_joint_covered());
const _: () = assert!(
    Part::LeftHand.len() == 21 && Part::RightHand.len() == 21 && Part::UpperLimb.len() == 10
);

#[cfg(test)]
mod tests {
    use super::super::joints::*;
    use super::*;

    #[test]
    fn membership() {
        assert_eq!(
            Part::ALL.map(Part::len),
            [21, 21, 10],
            "left hand, right hand, upper limb"
        );
        for j in 0..JOINTS {
            let want = if j == L_HAND || j == R_HAND { 2 } else { 1 };
            assert_eq!(multiplicity(j), want, "joint {j}");
        }
        assert!(Part::LeftHand.contains(L_HAND) && Part::UpperLimb.contains(L_HAND));
        assert!(Part::RightHand.contains(R_HAND) && !Part::RightHand.contains(R_WRIST));
        assert!(!Part::LeftHand.contains(L_WRIST) && Part::UpperLimb.contains(L_WRIST));
        assert!(Part::LeftHand.contains(L_HAND + 20) && !Part::LeftHand.contains(R_HAND));
        assert!(Part::UpperLimb.contains(NOSE) && !Part::UpperLimb.contains(L_HAND + 1));
        assert_eq!(multiplicity(JOINTS), 0);
    }

    #[test]
    fn wrist_ties_belong_to_the_upper_limb() {
        assert!(Part::UpperLimb.contains_edge((R_WRIST as u8, R_HAND as u8)));
        assert!(Part::UpperLimb.contains_edge((L_WRIST as u8, L_HAND as u8)));
        assert!(!Part::LeftHand.contains_edge((L_WRIST as u8, L_HAND as u8)));
        assert!(Part::LeftHand.contains_edge((L_HAND as u8, L_HAND as u8 + 1)));
        assert!(Part::UpperLimb.contains_edge((L_ELBOW as u8, L_WRIST as u8)));
    }
}
