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
//!   fixed size) and the framebuffer is a caller `raster::Target`, the whole image or a band of its
//!   rows ([`Pipeline::draw_banded`]). Longer buffers are fine, their tail is unused.
//! - Read in place: each level of detail has its own vertices in the file; its rest positions,
//!   normals, skin, colours and triangles stay there (flash on a device) and RAM holds only what
//!   changes per frame, for the level's own vertices (posed positions and normals, projected
//!   vertices) and the pixels of one band.
//! - Validate once: [`Pipeline::start`] checks every buffer ([`Error::CapacityExceeded`] naming
//!   what the avatar needs, before anything is written) and the level's arrays. Per frame,
//!   [`Pipeline::pose`] and [`Pipeline::draw`] only run the stages.
//! - No panic for any avatar that parsed, any pose (NaN joints are missing joints), any buffer.
//! - Deterministic: a fresh (or [`Pipeline::reset`]) pipeline given the same poses writes the same
//!   pixels, bit for bit, whole or in bands.
//!
//! An avatar file without normals gets area-weighted rest normals from the level's triangles at
//! start, in [`Buffers::rest_normals`].

mod framing;
mod pose;
mod storage;

pub use framing::{Fit, Framing, Landmarks, framed};
pub use pose::Poser;
pub use storage::{StaticStorage, Storage};

use stgt_weights::avatar::{AvatarView, LevelView, NORMAL_BYTES, POSITION_BYTES, TRIANGLE_BYTES};

use crate::Error;
use crate::graph::JOINTS;
use crate::math::{Quat, Vec3};
use crate::profile::{Op, span};
use crate::raster::{self, Camera, Cull, DrawStats, MAX_DIM, ScreenVertex, Shading, Target};
use crate::skin::{INFLUENCES, Mesh, RestNormals, RestPositions};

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
    /// Entries of each per-vertex buffer of [`Buffers`]: the level's own vertex count.
    pub vertices: usize,
    /// Entries of [`Buffers::chunk_rows`]: one per `raster::CHUNK_TRIANGLES` of the level's
    /// triangles.
    pub chunks: usize,
    /// Entries of [`Buffers::rest_normals`]: the level's vertex count when its file has no
    /// normals (they are derived at start), else 0 (they are read in place).
    pub derived_normals: usize,
    /// Width of the image, pixels.
    pub width: usize,
    /// Height of the image, pixels.
    pub height: usize,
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
        let level = level_of(view, lod)?;
        let vertices = level.vertex_count();
        Ok(FramePlan {
            vertices,
            chunks: raster::chunk_count(level.triangle_count()),
            derived_normals: if level.repr().normals.is_some() {
                0
            } else {
                vertices
            },
            width,
            height,
        })
    }

    /// Pixels of the whole framebuffer: entries of its depth buffer and of an RGB565 colour
    /// buffer (three bytes each in RGB888), what `raster::Target::new` checks.
    pub fn pixels(&self) -> usize {
        self.width.saturating_mul(self.height)
    }

    /// Bytes of an RGB565 colour buffer and its u16 depth buffer holding `rows` rows (a band, or
    /// the whole image with `rows = height`), what `raster::Target::band` checks.
    pub fn band_bytes(&self, rows: usize) -> usize {
        self.width
            .saturating_mul(rows)
            .saturating_mul(size_of::<u16>() + size_of::<u16>())
    }

    /// The most rows of a band whose [`FramePlan::band_bytes`] fit `bytes` (at least 1, at most
    /// the image's height).
    pub fn band_rows(&self, bytes: usize) -> usize {
        (bytes / self.band_bytes(1).max(1)).clamp(1, self.height)
    }

    /// Bytes of the slices of [`Buffers`] (the fixed-size [`Poser`] and the framebuffer not
    /// included): only what changes per frame, for the level's own vertices (the rest mesh,
    /// skin, colours and triangles are read in place from the avatar file).
    pub fn mesh_bytes(&self) -> usize {
        let per_vertex = 2 * size_of::<Vec3>() + size_of::<ScreenVertex>();
        self.vertices
            .saturating_mul(per_vertex)
            .saturating_add(self.chunks.saturating_mul(size_of::<[i16; 2]>()))
            .saturating_add(self.derived_normals.saturating_mul(size_of::<Vec3>()))
    }
}

/// Level `lod` of `view`, or the typed error naming the levels there are.
fn level_of<'a>(view: &AvatarView<'a>, lod: usize) -> Result<LevelView<'a>, Error> {
    view.level(lod).ok_or(Error::CapacityExceeded {
        needed: lod.saturating_add(1),
        max: view.lod_count(),
    })
}

/// The caller's buffers, each slice at least as long as [`FramePlan`] says. All of it changes
/// per frame except `rest_normals`, which only a file without normals needs.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Rest unit normals derived at start ([`FramePlan::derived_normals`]; empty when the file
    /// has normals).
    pub rest_normals: &'a mut [Vec3],
    /// Posed positions ([`FramePlan::vertices`]).
    pub posed: &'a mut [Vec3],
    /// Posed normals ([`FramePlan::vertices`]).
    pub posed_normals: &'a mut [Vec3],
    /// Projected vertices ([`FramePlan::vertices`]).
    pub scratch: &'a mut [ScreenVertex],
    /// The rows each chunk of triangles touches, for drawing in bands ([`FramePlan::chunks`]).
    pub chunk_rows: &'a mut [[i16; 2]],
    /// The pose stage's fixed-size memory (IK state and per-bone arrays).
    pub poser: &'a mut Poser,
}

impl Buffers<'_> {
    /// The same buffers, borrowed for a shorter time (to start a pipeline and keep these).
    pub fn reborrow(&mut self) -> Buffers<'_> {
        Buffers {
            rest_normals: &mut *self.rest_normals,
            posed: &mut *self.posed,
            posed_normals: &mut *self.posed_normals,
            scratch: &mut *self.scratch,
            chunk_rows: &mut *self.chunk_rows,
            poser: &mut *self.poser,
        }
    }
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
    /// The level's triangles, read in place from the file.
    triangles: &'a [[u8; TRIANGLE_BYTES]],
    colors: Option<&'a [[u8; 3]]>,
    posed: &'a mut [Vec3],
    posed_normals: &'a mut [Vec3],
    scratch: &'a mut [ScreenVertex],
    chunk_rows: &'a mut [[i16; 2]],
}

impl<'a> Pipeline<'a> {
    /// Checks `buffers` against [`FramePlan::for_avatar`]`(view, lod, ..)` and starts level `lod`
    /// at the rest pose with a fresh IK state ([`Poser::reset`]). The level's rest mesh, normals,
    /// skin, colours and triangles stay in the file and are read in place every frame; only a file
    /// without normals has them derived here, from the level's own triangles.
    ///
    /// Errors: those of [`FramePlan::for_avatar`]; [`Error::CapacityExceeded`] for the first
    /// buffer that is too short, before anything is written; the skin's own errors
    /// (`skin::Mesh::new`) for an avatar whose arrays disagree.
    pub fn start(
        view: &'a AvatarView<'a>,
        lod: usize,
        buffers: Buffers<'a>,
    ) -> Result<Self, Error> {
        let level = level_of(view, lod)?;
        let n = level.vertex_count();
        let arrays = level.repr();
        let derived = if arrays.normals.is_some() { 0 } else { n };
        let rest_normals = part(buffers.rest_normals, derived)?;
        let posed = part(buffers.posed, n)?;
        let posed_normals = part(buffers.posed_normals, n)?;
        let scratch = part(buffers.scratch, n)?;
        let chunk_rows = part(
            buffers.chunk_rows,
            raster::chunk_count(level.triangle_count()),
        )?;

        // `as_chunks` reads the file's arrays per vertex and per triangle, zero-copy.
        let triangles = arrays.triangles.as_chunks::<TRIANGLE_BYTES>().0;
        let colors = level.colors();
        raster::check_vertices(n, colors, triangles)?;
        let normals = match arrays.normals {
            Some(packed) => RestNormals::Packed(packed.as_chunks::<NORMAL_BYTES>().0),
            None => {
                // `posed` holds the dequantised rest mesh until the first frame is skinned.
                posed
                    .iter_mut()
                    .zip(level.positions())
                    .for_each(|(o, p)| *o = p);
                raster::vertex_normals(posed, triangles, rest_normals)?;
                RestNormals::Float(rest_normals)
            }
        };
        let mesh = Mesh::new(
            RestPositions::Quantised {
                positions: arrays.positions.as_chunks::<POSITION_BYTES>().0,
                scale: level.position_scale(),
                offset: level.position_offset(),
            },
            Some(normals),
            arrays.skin_bones.as_chunks::<INFLUENCES>().0,
            arrays.skin_weights.as_chunks::<INFLUENCES>().0,
        )?;
        let poser = buffers.poser;
        poser.reset();
        Ok(Pipeline {
            view,
            landmarks: Landmarks::of(view),
            poser,
            mesh,
            triangles,
            colors,
            posed,
            posed_normals,
            scratch,
            chunk_rows,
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
        span(Op::Skin, || {
            self.mesh.skin(
                self.poser.matrices(),
                self.posed,
                Some(&mut *self.posed_normals),
            )
        })
    }

    /// Adds the last posed frame to a camera fit (its depth range over the level's vertices).
    pub fn fit(&self, fit: &mut Fit) {
        span(Op::Fit, || fit.add(self.poser.anchors(), self.posed));
    }

    /// Clears `target` to [`BACKGROUND`] and draws the posed level into it (see [`draw_posed`]).
    /// `target` is the whole image; for a band of it, see [`Pipeline::draw_banded`].
    pub fn draw(&mut self, camera: &Camera, target: &mut Target<'_>) -> Result<DrawStats, Error> {
        self.draw_banded(camera, target, |_| {})
    }

    /// Draws the posed level band by band: projects its vertices once, then for each band of
    /// `target`'s rows from the top (`target.rows()` at a time, the last one shorter) clears it
    /// to [`BACKGROUND`], draws into it and hands it to `sink` (a display driver's DMA, or a copy
    /// into a whole image; the sink may draw over the band first, as a caption does). The bands hold exactly the pixels [`Pipeline::draw`] writes into a
    /// whole image, and the returned stats are the same. A whole-image `target` is one band.
    pub fn draw_banded(
        &mut self,
        camera: &Camera,
        target: &mut Target<'_>,
        mut sink: impl FnMut(&mut Target<'_>),
    ) -> Result<DrawStats, Error> {
        let posed: &[Vec3] = self.posed;
        span(Op::Raster, || {
            raster::project_vertices(
                camera,
                posed,
                Some(&*self.posed_normals),
                &SHADING,
                self.scratch,
            )
        })?;
        // A band skips the chunks of triangles that miss it (a whole image needs no index).
        let index = if target.is_whole() {
            None
        } else {
            span(Op::Raster, || {
                raster::chunk_rows(self.triangles, self.scratch, self.chunk_rows)
            })?;
            Some(&*self.chunk_rows)
        };
        let mut stats = DrawStats::default();
        let mut top = 0;
        while top < target.height() {
            target.set_top(top);
            span(Op::Clear, || target.clear(BACKGROUND));
            let band = span(Op::Raster, || {
                raster::raster_triangles(
                    target,
                    posed,
                    true,
                    self.colors,
                    self.triangles,
                    &SHADING,
                    self.scratch,
                    index,
                )
            });
            stats = stats.plus(&band);
            sink(target);
            top += target.rows();
        }
        target.set_top(0);
        Ok(stats)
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

    /// Posed positions from the last [`Pipeline::skin`], one per vertex of the level.
    pub fn posed(&self) -> &[Vec3] {
        self.posed
    }

    /// Vertices skinned per frame (the level's own).
    pub fn vertices(&self) -> usize {
        self.posed.len()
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
    span(Op::Clear, || target.clear(BACKGROUND));
    span(Op::Raster, || {
        raster::draw_mesh_painted(
            target, camera, posed, normals, colors, triangles, &SHADING, scratch,
        )
    })
}

#[cfg(test)]
mod tests;
