//! The pose stage: 50 joints → IK → forward kinematics → one skinning matrix per bone, and the
//! posed joint anchors.

use stgt_weights::avatar::{AvatarView, MAX_BONES};

use crate::Error;
use crate::graph::JOINTS;
use crate::ik::{self, IkState};
use crate::math::{Quat, Vec3};
use crate::skin::{self, Mat3x4};

/// IK state and every per-bone array of one avatar, in fixed arrays of the file format's
/// [`MAX_BONES`] (about 8 KiB): working memory of a fixed size, so a firmware keeps it in a
/// `static` (it is part of [`super::Storage`]) rather than on the stack. [`Poser::new`] is all
/// zero bytes, so such a `static` lands in `.bss` and costs no flash.
///
/// [`Poser::solve`] runs `ik::solve` (carrying the unobservable twist in its [`IkState`]),
/// `ik::forward`, `skin::rigid` per bone and `ik::joint_positions`; it cannot fail on any pose
/// (NaN joints are missing joints) of an avatar that parsed.
#[derive(Debug, Clone)]
pub struct Poser {
    /// `None` until the first frame: the rest pose, as `IkState::new` (whose identity rotations
    /// are not zero bytes) is made then.
    state: Option<IkState>,
    local: [Quat; MAX_BONES],
    global: [Quat; MAX_BONES],
    head: [Vec3; MAX_BONES],
    matrices: [Mat3x4; MAX_BONES],
    anchors: [Vec3; JOINTS],
    bones: usize,
}

impl Default for Poser {
    fn default() -> Self {
        Self::new()
    }
}

impl Poser {
    /// Nothing solved yet, a fresh IK state. Every array is written by [`Poser::solve`] before it
    /// is read.
    pub const fn new() -> Self {
        Poser {
            state: None,
            local: [[0.0; 4]; MAX_BONES],
            global: [[0.0; 4]; MAX_BONES],
            head: [[0.0; 3]; MAX_BONES],
            matrices: [[[0.0; 4]; 3]; MAX_BONES],
            anchors: [[0.0; 3]; JOINTS],
            bones: 0,
        }
    }

    /// Forgets the previous frames: the next [`Poser::solve`] starts from the rest pose, exactly as
    /// a new poser would.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Solves one frame of `view` (avatar axes, NaN joints missing; planar input goes through
    /// `ik::lift_planar` first).
    pub fn solve(&mut self, view: &AvatarView<'_>, joints: &[Vec3; JOINTS]) -> Result<(), Error> {
        let state = self.state.get_or_insert_with(IkState::new);
        ik::solve(view, joints, state, &mut self.local)?;
        ik::forward(view, &self.local, &mut self.global, &mut self.head)?;
        for (m, (bone, (g, h))) in self
            .matrices
            .iter_mut()
            .zip(view.bones().iter().zip(self.global.iter().zip(&self.head)))
        {
            *m = skin::rigid(*g, bone.head, *h);
        }
        self.bones = view.bones().len().min(MAX_BONES);
        ik::joint_positions(view, &self.global, &self.head, &mut self.anchors)
    }

    /// Bones posed by the last [`Poser::solve`] (0 before the first).
    pub fn bones(&self) -> usize {
        self.bones
    }

    /// One skinning matrix per bone from the last [`Poser::solve`].
    pub fn matrices(&self) -> &[Mat3x4] {
        self.matrices.get(..self.bones).unwrap_or_default()
    }

    /// Each bone's local rotation `[x, y, z, w]` from the last [`Poser::solve`].
    pub fn local(&self) -> &[Quat] {
        self.local.get(..self.bones).unwrap_or_default()
    }

    /// The 50 joints' anchors on the avatar as posed by the last [`Poser::solve`].
    pub fn anchors(&self) -> &[Vec3; JOINTS] {
        &self.anchors
    }

    /// What IK carries to the next frame (to carry it from one poser to another).
    pub fn state_mut(&mut self) -> &mut IkState {
        self.state.get_or_insert_with(IkState::new)
    }
}
