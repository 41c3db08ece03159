//! What a frame is made of: the avatar panel (host memory for core's avatar-frame pipeline,
//! `stgt_core::avatar`, and the raster stage for meshes that are not avatar files) and the
//! skeleton panel, drawn exactly as a device would, into RGB888 buffers.

use anyhow::{Context, Result};
use stgt_core::avatar::{FramePlan, Storage, draw_posed};
use stgt_core::raster::{
    Bounds, Camera, Color, DrawStats, ScreenVertex, Target, draw_lines, draw_points,
};
use stgt_core::skin::{Mat3x4, Mesh, RestNormals, RestPositions};

pub use stgt_core::avatar::{BACKGROUND, SHADING, SKIN};

/// Host memory for one `stgt_core::avatar::Pipeline`: core's owning [`Storage`] over vectors
/// (a firmware puts the same type over fixed arrays in a `static`).
pub type AvatarBuffers = Storage<Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<ScreenVertex>, Vec<[i16; 2]>>;

/// [`AvatarBuffers`] of exactly the plan's sizes.
pub fn avatar_buffers(plan: &FramePlan) -> AvatarBuffers {
    let v = plan.vertices;
    Storage::from_parts(
        vec![[0.0; 3]; plan.derived_normals],
        vec![[0.0; 3]; v],
        vec![[0.0; 3]; v],
        vec![ScreenVertex::default(); v],
        vec![[0; 2]; plan.chunks],
    )
}

/// A skinned mesh held by the host: dequantised rest positions, rest normals, influences and the
/// triangles of one level of detail. What the glTF export writes, and the shape of
/// the procedural test arm; avatar files are drawn by `stgt_core::avatar::Pipeline`.
#[derive(Debug, Clone, Default)]
pub struct SkinnedMesh {
    /// Rest positions.
    pub rest: Vec<[f32; 3]>,
    /// Rest unit normals.
    pub normals: Vec<[f32; 3]>,
    /// Bone indices per vertex.
    pub bones: Vec<[u8; 4]>,
    /// Weights per vertex (sum 255).
    pub weights: Vec<[u8; 4]>,
    /// Triangles.
    pub triangles: Vec<[u16; 3]>,
    /// Surface colour per vertex (clothes, face); empty paints [`SKIN`] everywhere.
    pub colors: Vec<[u8; 3]>,
}

impl SkinnedMesh {
    /// The validated core view (done once; skinning afterwards only checks matrix count).
    pub fn view(&self) -> Result<Mesh<'_>> {
        let normals = (!self.normals.is_empty()).then_some(RestNormals::Float(&self.normals));
        Mesh::new(
            RestPositions::Float(&self.rest),
            normals,
            &self.bones,
            &self.weights,
        )
        .context("skinned mesh: inconsistent per-vertex arrays")
    }
}

/// Per-frame working memory of a [`SkinnedMesh`], sized once.
#[derive(Debug, Clone)]
pub struct Work {
    /// Posed positions.
    pub posed: Vec<[f32; 3]>,
    /// Posed normals.
    pub posed_normals: Vec<[f32; 3]>,
    /// Projected vertices.
    pub scratch: Vec<ScreenVertex>,
}

impl Work {
    /// Buffers for `vertices` vertices.
    pub fn new(vertices: usize) -> Work {
        Work {
            posed: vec![[0.0; 3]; vertices],
            posed_normals: vec![[0.0; 3]; vertices],
            scratch: vec![ScreenVertex::default(); vertices],
        }
    }
}

/// An RGB888 panel with its depth buffer.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB888 pixels, row-major.
    pub rgb: Vec<u8>,
    /// Depth buffer.
    pub depth: Vec<u16>,
}

impl Panel {
    /// A cleared panel.
    pub fn new(width: usize, height: usize) -> Panel {
        Panel {
            width,
            height,
            rgb: vec![0; 3 * width * height],
            depth: vec![0; width * height],
        }
    }

    /// The core's view of this panel.
    pub fn target(&mut self) -> Result<Target<'_>> {
        Target::new(
            self.width,
            self.height,
            Color::Rgb888(&mut self.rgb),
            &mut self.depth,
        )
        .with_context(|| format!("framebuffer {}x{}", self.width, self.height))
    }
}

/// Skins `mesh` with `matrices` into `work`.
pub fn skin(mesh: &Mesh<'_>, matrices: &[Mat3x4], work: &mut Work) -> Result<()> {
    let normals = mesh.has_normals().then_some(&mut work.posed_normals[..]);
    mesh.skin(matrices, &mut work.posed, normals)
        .context("skinning")
}

/// Clears `target` and draws the posed mesh of `work` (smooth-shaded when the mesh has normals),
/// in the per-vertex `colors` when there are any: core's raster stage (`avatar::draw_posed`).
pub fn draw_avatar(
    target: &mut Target<'_>,
    camera: &Camera,
    triangles: &[[u16; 3]],
    smooth: bool,
    colors: &[[u8; 3]],
    work: &mut Work,
) -> Result<DrawStats> {
    let normals = smooth.then_some(&work.posed_normals[..]);
    draw_posed(
        target,
        camera,
        &work.posed,
        normals,
        (!colors.is_empty()).then_some(colors),
        triangles,
        &mut work.scratch,
    )
    .context("rasterising the avatar")
}

/// Colours of the skeleton panel: body, signer's left hand, signer's right hand.
pub const BODY_COLOR: [u8; 3] = [235, 235, 235];
/// Signer's left hand (joints 8–28).
pub const LEFT_COLOR: [u8; 3] = [255, 160, 40];
/// Signer's right hand (joints 29–49).
pub const RIGHT_COLOR: [u8; 3] = [60, 200, 255];

/// Bones (pairs of joint indices) drawn in one colour.
pub type EdgeGroup<'a> = (&'a [(u8, u8)], [u8; 3]);

/// Edge groups of the skeleton overlay, drawn in order.
pub struct Skeleton<'a> {
    /// The groups.
    pub groups: &'a [EdgeGroup<'a>],
}

impl std::fmt::Debug for Skeleton<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Skeleton({} groups)", self.groups.len())
    }
}

/// Draws the joints (avatar axes: y up, +z towards the viewer) as lines and dots on top of what
/// `target` holds; the caller clears it first when the skeleton is a panel of its own.
pub fn draw_skeleton(
    target: &mut Target<'_>,
    camera: &Camera,
    joints: &[[f32; 3]],
    skeleton: &Skeleton<'_>,
) -> Result<()> {
    for (edges, color) in skeleton.groups {
        draw_lines(target, camera, joints, edges, *color, 0).context("skeleton overlay")?;
    }
    draw_points(target, camera, joints, BODY_COLOR, 1);
    Ok(())
}

/// Bounds of the finite points over all frames.
pub fn bounds_over<'a>(frames: impl IntoIterator<Item = &'a [[f32; 3]]>) -> Bounds {
    frames
        .into_iter()
        .fold(Bounds::EMPTY, |b, f| b.union(&Bounds::of(f)))
}
