//! The avatar panel's inputs: an avatar file turned into a [`SkinnedMesh`], and a [`Poser`] that
//! runs `stgt_core::ik` (joints → local rotations, forward kinematics) and turns the posed bones
//! into skinning matrices with `stgt_core::skin::rigid`.

use anyhow::{Context, Result};
use stgt_core::graph::JOINTS;
use stgt_core::ik::{self, IkState};
use stgt_core::math::{QUAT_IDENTITY, Quat, Vec3};
use stgt_core::skin::{Mat3x4, rigid};
use stgt_weights::avatar::AvatarView;

use super::scene::SkinnedMesh;

/// Host copy of the avatar's mesh: dequantised positions, rest normals (from the file, else
/// area-weighted from the full mesh), influences and every level of detail.
pub fn mesh_from_avatar(view: &AvatarView<'_>) -> Result<SkinnedMesh> {
    let rest: Vec<[f32; 3]> = view.positions().collect();
    let lods: Vec<Vec<[u16; 3]>> = (0..view.lod_count())
        .map(|l| view.triangles(l).collect())
        .collect();
    anyhow::ensure!(!lods.is_empty(), "avatar has no triangle list");
    let normals = match view.normals() {
        Some(n) => n.collect(),
        None => {
            let mut n = vec![[0.0; 3]; rest.len()];
            stgt_core::raster::vertex_normals(&rest, &lods[0], &mut n)
                .context("deriving avatar normals")?;
            n
        }
    };
    let (bones, weights) = view.skin().unzip();
    Ok(SkinnedMesh {
        rest,
        normals,
        bones,
        weights,
        lods,
    })
}

/// IK state and bone buffers for one clip.
#[derive(Debug)]
pub struct Poser<'v, 'a> {
    view: &'v AvatarView<'a>,
    state: IkState,
    local: Vec<Quat>,
    global: Vec<Quat>,
    head: Vec<Vec3>,
}

impl<'v, 'a> Poser<'v, 'a> {
    /// Starts at the rest pose.
    pub fn new(view: &'v AvatarView<'a>) -> Self {
        let n = view.bones().len();
        Poser {
            view,
            state: IkState::new(),
            local: vec![QUAT_IDENTITY; n],
            global: vec![QUAT_IDENTITY; n],
            head: vec![[0.0; 3]; n],
        }
    }

    /// Solves one frame (avatar axes; NaN joints are missing) and writes one skinning matrix per
    /// bone into `out`.
    pub fn pose(&mut self, joints: &[[f32; 3]; JOINTS], out: &mut Vec<Mat3x4>) -> Result<()> {
        ik::solve(self.view, joints, &mut self.state, &mut self.local).context("IK")?;
        ik::forward(self.view, &self.local, &mut self.global, &mut self.head)
            .context("forward kinematics")?;
        out.clear();
        out.extend(
            self.view
                .bones()
                .iter()
                .zip(self.global.iter().zip(&self.head))
                .map(|(b, (g, h))| rigid(*g, b.head, *h)),
        );
        Ok(())
    }

    /// The 50 joints' anchors on the avatar as posed by the last [`Poser::pose`].
    pub fn joints(&self) -> Result<[[f32; 3]; JOINTS]> {
        let mut out = [[0.0; 3]; JOINTS];
        ik::joint_positions(self.view, &self.global, &self.head, &mut out)
            .context("posed joint anchors")?;
        Ok(out)
    }
}

/// Everything the avatar panel needs for a whole clip, prepared before drawing: the mesh, one set
/// of skinning matrices and posed joint anchors per frame, and a camera that holds still over the
/// clip (upper-body framing of the posed anchors plus the top of the head; depth over the posed mesh).
#[derive(Debug)]
pub struct AvatarClip {
    /// The mesh.
    pub mesh: SkinnedMesh,
    /// Skinning matrices per frame.
    pub matrices: Vec<Vec<Mat3x4>>,
    /// Posed joint anchors per frame (for the overlay).
    pub anchors: Vec<[[f32; 3]; JOINTS]>,
    /// The panel camera.
    pub camera: stgt_core::raster::Camera,
}

impl AvatarClip {
    /// Solves IK for every frame of `frames` and fits the camera to a `width × height` panel.
    pub fn prepare(
        view: &AvatarView<'_>,
        frames: &[[[f32; 3]; JOINTS]],
        width: usize,
        height: usize,
    ) -> Result<AvatarClip> {
        use stgt_core::raster::{Bounds, Camera};
        let mesh = mesh_from_avatar(view)?;
        let skin = mesh.view()?;
        let mut work = super::scene::Work::new(mesh.rest.len());
        let mut poser = Poser::new(view);
        let (mut matrices, mut anchors) = (Vec::new(), Vec::new());
        let mut depth = Bounds::EMPTY;
        for (f, joints) in frames.iter().enumerate() {
            let mut m = Vec::new();
            poser
                .pose(joints, &mut m)
                .with_context(|| format!("frame {f}"))?;
            super::scene::skin(&skin, &m, &mut work)?;
            depth = depth.union(&Bounds::of(&work.posed));
            anchors.push(poser.joints()?);
            matrices.push(m);
        }
        let mut frame = super::framing_bounds(anchors.iter());
        // The nose anchor is mid-face: reach up to the crown, the top of the rest mesh, so the
        // head is not cut off.
        let crown = Bounds::of(&mesh.rest).max[1];
        if let Some(nose) = anchors.first().map(|a| a[stgt_core::graph::NOSE]) {
            frame.include([nose[0], crown, nose[2]]);
        }
        let camera = Camera::frame(&frame, &depth, width, height, 0.06);
        Ok(AvatarClip {
            mesh,
            matrices,
            anchors,
            camera,
        })
    }
}
