//! The avatar-frame pipeline: 50 joints in, a shaded avatar in a caller framebuffer out. One
//! definition for every caller (the firmware builds, `host-tools render`, `sign` and `bench
//! skin`), so the same pose gives the same pixels wherever it is drawn.
//!
//! Stages, each usable on its own: [`Poser`] (`ik::solve` → `ik::forward` → `skin::rigid` per
//! bone, and the posed joint anchors), skinning (`skin::Mesh` over the file's quantised positions
//! and influence bytes, zero-copy), [`Fit`] (the upper-body camera, per frame or over a clip, in a
//! [`Framing`], from the avatar's [`Landmarks`]) and [`draw_posed`] (clear to [`BACKGROUND`],
//! `raster::draw_level_painted` in [`SHADING`] with the file's per-vertex colours).
//!
//! Contract:
//! - No heap. [`FramePlan::for_avatar`] gives the length of every buffer for an avatar, a level of
//!   detail and a framebuffer size before anything runs; [`Pipeline::start`] borrows the caller's
//!   [`Buffers`] (a firmware's [`Storage`] in a `static`, or host vectors, and a [`Poser`] of
//!   fixed size) and the framebuffer is a caller `raster::Target`. Longer buffers are fine, their
//!   tail is unused.
//! - Validate once: [`Pipeline::start`] checks every buffer ([`Error::CapacityExceeded`] naming
//!   what the avatar needs, before anything is written), decodes the rest mesh, normals and the
//!   level's triangles into them once, and validates the skin. Per frame, [`Pipeline::pose`] and
//!   [`Pipeline::draw`] only run the stages.
//! - No panic for any avatar that parsed, any pose (NaN joints are missing joints), any buffer.
//! - Deterministic: a fresh (or [`Pipeline::reset`]) pipeline given the same poses writes the same
//!   pixels, bit for bit.
//!
//! An avatar file without normals gets area-weighted rest normals from its full mesh at start
//! (so the plan's triangle buffer holds the full mesh then, whatever the level drawn).

mod framing;
mod pose;
mod storage;

pub use framing::{Fit, Framing, Landmarks, framed};
pub use pose::Poser;
pub use storage::Storage;

use stgt_weights::avatar::{AvatarView, POSITION_BYTES};

use crate::Error;
use crate::graph::JOINTS;
use crate::math::{Quat, Vec3};
use crate::profile::{Op, span};
use crate::raster::{self, Camera, Cull, DrawStats, MAX_DIM, ScreenVertex, Shading, Target};
use crate::skin::{INFLUENCES, Mesh, RestPositions};

/// Background colour of the avatar image.
pub const BACKGROUND: [u8; 3] = [24, 26, 32];
/// Surface colour where the avatar file paints none.
pub const SKIN: [u8; 3] = [222, 178, 148];
/// Lighting of the avatar: a key light from the upper front left of the viewer, ambient fill,
/// back faces culled (the mesh is closed).
pub const SHADING: Shading = Shading {
    color: SKIN,
    light: [-0.35, 0.45, 1.0],
    ambient: 0.22,
    diffuse: 0.78,
    cull: Cull::Back,
};

/// Element counts of every buffer of one avatar frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FramePlan {
    /// Entries of each per-vertex buffer of [`Buffers`] (the avatar's vertex count).
    pub vertices: usize,
    /// Entries of [`Buffers::triangles`]: the level's triangle count (the full mesh's, if larger,
    /// when the file has no normals).
    pub triangles: usize,
    /// Pixels of the framebuffer: entries of the depth buffer and of an RGB565 colour buffer
    /// (three bytes each in RGB888), what `raster::Target::new` checks.
    pub pixels: usize,
}

impl FramePlan {
    /// The buffers for drawing level of detail `lod` of `view` into a `width × height` image.
    ///
    /// Errors: [`Error::CapacityExceeded`] when the avatar has no level `lod` (`needed` is the
    /// levels that would take, `max` the levels it has); [`Error::FramebufferSize`] for a side of
    /// zero or above `raster::MAX_DIM`.
    pub fn for_avatar(
        view: &AvatarView<'_>,
        lod: usize,
        width: usize,
        height: usize,
    ) -> Result<FramePlan, Error> {
        if width == 0 || height == 0 || width > MAX_DIM || height > MAX_DIM {
            return Err(Error::FramebufferSize { width, height });
        }
        let (vertices, triangles) = mesh_plan(view, lod)?;
        Ok(FramePlan {
            vertices,
            triangles,
            pixels: width * height,
        })
    }

    /// Bytes of the slices of [`Buffers`] (the fixed-size [`Poser`] and the framebuffer not
    /// included).
    pub fn mesh_bytes(&self) -> usize {
        let per_vertex = size_of::<[i16; 3]>()
            + 3 * size_of::<Vec3>()
            + size_of::<ScreenVertex>()
            + size_of::<u16>();
        self.vertices
            .saturating_mul(per_vertex)
            .saturating_add(self.triangles.saturating_mul(size_of::<[u16; 3]>()))
    }
}

/// Vertices and triangle-buffer entries for `lod` of `view`.
fn mesh_plan(view: &AvatarView<'_>, lod: usize) -> Result<(usize, usize), Error> {
    let lods = view.lod_count();
    if lod >= lods {
        return Err(Error::CapacityExceeded {
            needed: lod.saturating_add(1),
            max: lods,
        });
    }
    let mut triangles = view.triangle_count(lod);
    if view.normals().is_none() {
        triangles = triangles.max(view.triangle_count(0));
    }
    Ok((view.vertex_count(), triangles))
}

/// The caller's buffers, each slice at least as long as [`FramePlan`] says.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Rest positions, quantised as in the file ([`FramePlan::vertices`]).
    pub rest: &'a mut [[i16; 3]],
    /// Rest unit normals ([`FramePlan::vertices`]).
    pub rest_normals: &'a mut [Vec3],
    /// Triangles of the level drawn ([`FramePlan::triangles`]).
    pub triangles: &'a mut [[u16; 3]],
    /// The vertices the level's triangles use, ascending ([`FramePlan::vertices`] at most): the
    /// only ones skinned, framed and projected per frame.
    pub level_vertices: &'a mut [u16],
    /// Posed positions ([`FramePlan::vertices`]).
    pub posed: &'a mut [Vec3],
    /// Posed normals ([`FramePlan::vertices`]).
    pub posed_normals: &'a mut [Vec3],
    /// Projected vertices ([`FramePlan::vertices`]).
    pub scratch: &'a mut [ScreenVertex],
    /// The pose stage's fixed-size memory (IK state and per-bone arrays).
    pub poser: &'a mut Poser,
}

impl Buffers<'_> {
    /// The same buffers, borrowed for a shorter time (to start a pipeline and keep these).
    pub fn reborrow(&mut self) -> Buffers<'_> {
        Buffers {
            rest: &mut *self.rest,
            rest_normals: &mut *self.rest_normals,
            triangles: &mut *self.triangles,
            level_vertices: &mut *self.level_vertices,
            posed: &mut *self.posed,
            posed_normals: &mut *self.posed_normals,
            scratch: &mut *self.scratch,
            poser: &mut *self.poser,
        }
    }
}

/// Writes the vertices `triangles` use into `buf` in ascending order (each once) and returns
/// them. `buf` holds one entry per vertex of the avatar (checked by the caller, every index of a
/// parsed file is below that), so it first serves as the marks.
fn used_vertices<'b>(triangles: &[[u16; 3]], buf: &'b mut [u16]) -> &'b [u16] {
    buf.fill(0);
    for &i in triangles.iter().flatten() {
        if let Some(m) = buf.get_mut(usize::from(i)) {
            *m = 1;
        }
    }
    // In-place compaction: the write position never passes the read position.
    let mut used = 0;
    for v in 0..buf.len() {
        if buf.get(v) == Some(&1) {
            if let Some(o) = buf.get_mut(used) {
                // Vertex indices of a file fit u16 (its triangles index them as u16).
                *o = u16::try_from(v).unwrap_or(u16::MAX);
            }
            used += 1;
        }
    }
    buf.get(..used).unwrap_or_default()
}

/// The first `n` entries of `buf`, or the typed error saying how many were needed.
fn part<T>(buf: &mut [T], n: usize) -> Result<&mut [T], Error> {
    let max = buf.len();
    buf.get_mut(..n)
        .ok_or(Error::CapacityExceeded { needed: n, max })
}

/// One avatar at one level of detail, with its buffers: pose a frame, fit a camera, draw.
#[derive(Debug)]
pub struct Pipeline<'a> {
    view: &'a AvatarView<'a>,
    landmarks: Landmarks,
    poser: &'a mut Poser,
    mesh: Mesh<'a>,
    triangles: &'a [[u16; 3]],
    level_vertices: &'a [u16],
    colors: Option<&'a [[u8; 3]]>,
    posed: &'a mut [Vec3],
    posed_normals: &'a mut [Vec3],
    scratch: &'a mut [ScreenVertex],
}

impl<'a> Pipeline<'a> {
    /// Checks `buffers` against [`FramePlan::for_avatar`]`(view, lod, ..)`, decodes the rest mesh
    /// and the triangles of `lod` into them and starts at the rest pose with a fresh IK state
    /// ([`Poser::reset`]).
    ///
    /// Errors: those of [`FramePlan::for_avatar`]; [`Error::CapacityExceeded`] for the first
    /// buffer that is too short, before anything is written; the skin's own errors
    /// (`skin::Mesh::new`) for an avatar whose arrays disagree.
    pub fn start(
        view: &'a AvatarView<'a>,
        lod: usize,
        buffers: Buffers<'a>,
    ) -> Result<Self, Error> {
        let (n, nt) = mesh_plan(view, lod)?;
        let rest = part(buffers.rest, n)?;
        let rest_n = part(buffers.rest_normals, n)?;
        let tri_buf = part(buffers.triangles, nt)?;
        let level_buf = part(buffers.level_vertices, n)?;
        let posed = part(buffers.posed, n)?;
        let posed_normals = part(buffers.posed_normals, n)?;
        let scratch = part(buffers.scratch, n)?;

        // The file's positions are little-endian i16 triples; skinning reads them as i16.
        let repr = view.repr();
        for (o, c) in rest
            .iter_mut()
            .zip(repr.positions.chunks_exact(POSITION_BYTES))
        {
            let q = |i: usize| match (c.get(2 * i), c.get(2 * i + 1)) {
                (Some(&lo), Some(&hi)) => i16::from_le_bytes([lo, hi]),
                _ => 0,
            };
            *o = [q(0), q(1), q(2)];
        }
        match view.normals() {
            Some(it) => rest_n.iter_mut().zip(it).for_each(|(o, v)| *o = v),
            None => {
                // `posed` holds the dequantised rest mesh until the first frame is skinned.
                posed
                    .iter_mut()
                    .zip(view.positions())
                    .for_each(|(o, p)| *o = p);
                let full = view.triangle_count(0);
                tri_buf
                    .iter_mut()
                    .zip(view.triangles(0))
                    .for_each(|(o, t)| *o = t);
                let full = tri_buf.get(..full).unwrap_or_default();
                raster::vertex_normals(posed, full, rest_n)?;
            }
        }
        let level = view.triangle_count(lod);
        tri_buf
            .iter_mut()
            .zip(view.triangles(lod))
            .for_each(|(o, t)| *o = t);
        let tri_buf: &'a [[u16; 3]] = tri_buf;
        let triangles = tri_buf.get(..level).unwrap_or_default();
        let level_vertices = used_vertices(triangles, level_buf);
        let rest: &'a [[i16; 3]] = rest;
        let rest_n: &'a [Vec3] = rest_n;

        // `as_chunks` reads the file's n × 4 influence bytes as `[u8; 4]` per vertex, zero-copy.
        let (bones, _) = repr.skin_bones.as_chunks::<INFLUENCES>();
        let (weights, _) = repr.skin_weights.as_chunks::<INFLUENCES>();
        let mesh = Mesh::new(
            RestPositions::Quantised {
                positions: rest,
                scale: repr.position_scale,
                offset: repr.position_offset,
            },
            Some(rest_n),
            bones,
            weights,
        )?;
        let poser = buffers.poser;
        poser.reset();
        Ok(Pipeline {
            view,
            landmarks: Landmarks::of(view),
            poser,
            mesh,
            triangles,
            level_vertices,
            colors: view.colors(),
            posed,
            posed_normals,
            scratch,
        })
    }

    /// Solves and skins one frame (avatar axes, NaN joints missing; planar input goes through
    /// `ik::lift_planar` first): [`Pipeline::solve`] then [`Pipeline::skin`].
    pub fn pose(&mut self, joints: &[Vec3; JOINTS]) -> Result<(), Error> {
        self.solve(joints)?;
        self.skin()
    }

    /// The pose stage alone: IK, forward kinematics, skinning matrices, joint anchors.
    pub fn solve(&mut self, joints: &[Vec3; JOINTS]) -> Result<(), Error> {
        span(Op::Solve, || self.poser.solve(self.view, joints))
    }

    /// The skinning stage alone: the level's vertices and normals posed by the last
    /// [`Pipeline::solve`].
    pub fn skin(&mut self) -> Result<(), Error> {
        let all = self.all_vertices();
        span(Op::Skin, || {
            let (m, posed, normals) = (
                self.poser.matrices(),
                &mut *self.posed,
                Some(&mut *self.posed_normals),
            );
            if all {
                // The same numbers in one sequential pass.
                self.mesh.skin(m, posed, normals)
            } else {
                self.mesh
                    .skin_vertices(m, self.level_vertices, posed, normals)
            }
        })
    }

    /// Adds the last posed frame to a camera fit (its depth range over the level's vertices).
    pub fn fit(&self, fit: &mut Fit) {
        span(Op::Fit, || {
            if self.all_vertices() {
                fit.add(self.poser.anchors(), self.posed);
            } else {
                fit.add_vertices(self.poser.anchors(), self.posed, self.level_vertices);
            }
        });
    }

    /// Clears `target` to [`BACKGROUND`] and draws the posed level (see [`draw_posed`]),
    /// projecting only its vertices.
    pub fn draw(&mut self, camera: &Camera, target: &mut Target<'_>) -> Result<DrawStats, Error> {
        let only = (!self.all_vertices()).then_some(self.level_vertices);
        draw_level(
            target,
            camera,
            self.posed,
            Some(&*self.posed_normals),
            self.colors,
            self.triangles,
            only,
            self.scratch,
        )
    }

    /// Whether the level uses every vertex (the full mesh), so the sequential passes apply.
    fn all_vertices(&self) -> bool {
        self.level_vertices.len() == self.mesh.vertices()
    }

    /// Back to the rest pose with a fresh IK state, as [`Pipeline::start`] left it.
    pub fn reset(&mut self) {
        self.poser.reset();
    }

    /// The avatar.
    pub fn view(&self) -> &'a AvatarView<'a> {
        self.view
    }

    /// What framing needs from the avatar ([`Fit::new`]), resolved at start.
    pub fn landmarks(&self) -> &Landmarks {
        &self.landmarks
    }

    /// The pose stage (IK state, matrices, anchors).
    pub fn poser(&self) -> &Poser {
        self.poser
    }

    /// The pose stage, mutably (to carry an [`crate::ik::IkState`] in or out).
    pub fn poser_mut(&mut self) -> &mut Poser {
        self.poser
    }

    /// The 50 joints' anchors as posed by the last [`Pipeline::solve`] (for a skeleton overlay).
    pub fn anchors(&self) -> &[Vec3; JOINTS] {
        self.poser.anchors()
    }

    /// Each bone's local rotation from the last [`Pipeline::solve`].
    pub fn local(&self) -> &[Quat] {
        self.poser.local()
    }

    /// Posed positions from the last [`Pipeline::skin`], one per vertex of the avatar; only the
    /// level's own vertices ([`Pipeline::level_vertices`]) are posed, the others keep what the
    /// buffer held.
    pub fn posed(&self) -> &[Vec3] {
        self.posed
    }

    /// The vertices of the level drawn, ascending: the ones skinned per frame.
    pub fn level_vertices(&self) -> &[u16] {
        self.level_vertices
    }

    /// Vertices skinned per frame (the level's).
    pub fn vertices(&self) -> usize {
        self.level_vertices.len()
    }

    /// Triangles drawn per frame (the level's).
    pub fn triangles(&self) -> usize {
        self.triangles.len()
    }
}

/// The raster stage on its own, for any posed mesh: clears `target` to [`BACKGROUND`] and draws
/// `triangles` of `posed` in [`SHADING`] (smooth with `normals`, flat without), in the per-vertex
/// `colors` where given. `scratch` needs one entry per vertex. Errors are `raster`'s, returned
/// before anything is drawn except the clear.
pub fn draw_posed(
    target: &mut Target<'_>,
    camera: &Camera,
    posed: &[Vec3],
    normals: Option<&[Vec3]>,
    colors: Option<&[[u8; 3]]>,
    triangles: &[[u16; 3]],
    scratch: &mut [ScreenVertex],
) -> Result<DrawStats, Error> {
    draw_level(
        target, camera, posed, normals, colors, triangles, None, scratch,
    )
}

/// [`draw_posed`] projecting only the vertices in `only` (`None`: all), as a level draws.
#[allow(clippy::too_many_arguments)]
fn draw_level(
    target: &mut Target<'_>,
    camera: &Camera,
    posed: &[Vec3],
    normals: Option<&[Vec3]>,
    colors: Option<&[[u8; 3]]>,
    triangles: &[[u16; 3]],
    only: Option<&[u16]>,
    scratch: &mut [ScreenVertex],
) -> Result<DrawStats, Error> {
    span(Op::Clear, || target.clear(BACKGROUND));
    span(Op::Raster, || {
        raster::draw_level_painted(
            target, camera, posed, normals, colors, triangles, only, &SHADING, scratch,
        )
    })
}

#[cfg(test)]
mod tests;
