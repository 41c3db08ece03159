//! One avatar frame the way a device draws it, shared by both firmware builds (this crate and
//! `freestanding/`, which takes this file by `#[path]`): so it uses `core` only and no heap.
//!
//! The avatar file (`assets/avatar.stga`) and one 50-joint pose (`../frame_gsg_b.rs`, frame 12 of
//! the German fingerspelled B) are embedded as flash would hold them. [`draw`] runs the whole
//! device pipeline into caller buffers: `ik::lift_planar` (the fixture's z is flat), `ik::solve`,
//! `ik::forward`, `skin::rigid` per bone, LBS of every vertex (`skin::Mesh` over the file's
//! quantised positions and its influence bytes, zero-copy), then `raster::draw_mesh` of the full
//! mesh into a `WIDTH × HEIGHT` RGB565 framebuffer with a u16 z-buffer, the camera framing the upper
//! body as `host-tools render` does. Every buffer too small for the avatar is a typed
//! `stgt_core::Error` before anything is written; nothing here can panic.

use stgt_core::graph::{JOINTS, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE, R_SHOULDER, R_WRIST};
use stgt_core::ik::{self, IkState};
use stgt_core::math::{Quat, Vec3};
use stgt_core::raster::{Bounds, Camera, Color, Cull, DrawStats, ScreenVertex, Shading, Target};
use stgt_core::skin::{INFLUENCES, Mat3x4, Mesh, RestPositions, rigid};
use stgt_core::{Error, raster};
use stgt_weights::avatar::{AvatarView, MAX_BONES};

/// The avatar file, as flash would hold it.
pub static AVATAR: &[u8] = include_bytes!("../../assets/avatar.stga");

/// The embedded pose: frame 12 of the German fingerspelled B in avatar axes (NaN: not tracked).
pub static FRAME: [Vec3; JOINTS] = include!("../frame_gsg_b.rs");

/// Framebuffer size: the 320×240 of issue 5's budget.
pub const WIDTH: usize = 320;
/// See [`WIDTH`].
pub const HEIGHT: usize = 240;
/// Vertex capacity of the static buffers: the bundled avatar's 13,524 with headroom.
pub const MAX_VERTICES: usize = 14_000;
/// Triangle capacity: the bundled avatar's full mesh has 27,036 (body and eyeballs).
pub const MAX_TRIANGLES: usize = 27_500;

/// Background and skin colours and the lighting of `host-tools render`'s avatar panel.
pub const BACKGROUND: [u8; 3] = [24, 26, 32];
/// See [`BACKGROUND`]: key light from the upper front left of the viewer, ambient fill.
pub const SHADING: Shading = Shading {
    color: [222, 178, 148],
    light: [-0.35, 0.45, 1.0],
    ambient: 0.22,
    diffuse: 0.78,
    cull: Cull::Back,
};
/// Framing margin (fraction of each side), as `host-tools render`.
const MARGIN: f32 = 0.06;

/// Every working buffer of [`draw`], caller-owned (a firmware gives each a `static`). Sizes for
/// the bundled avatar: [`MAX_VERTICES`] per-vertex entries, [`MAX_TRIANGLES`] triangles,
/// `WIDTH × HEIGHT` pixels.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Rest positions, quantised as in the file.
    pub rest: &'a mut [[i16; 3]],
    /// Rest normals.
    pub rest_normals: &'a mut [Vec3],
    /// Full-mesh triangles.
    pub triangles: &'a mut [[u16; 3]],
    /// Posed positions.
    pub posed: &'a mut [Vec3],
    /// Posed normals.
    pub posed_normals: &'a mut [Vec3],
    /// Projected vertices.
    pub scratch: &'a mut [ScreenVertex],
    /// RGB565 colour.
    pub color: &'a mut [u16],
    /// Depth.
    pub depth: &'a mut [u16],
}

/// What [`draw`] produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Avatar bones posed.
    pub bones: usize,
    /// Vertices skinned.
    pub vertices: usize,
    /// Triangles of the full mesh.
    pub triangles: usize,
    /// Raster statistics (`pixels`: written by the depth test, so a pixel may count twice).
    pub stats: DrawStats,
    /// Framebuffer pixels that differ from the background.
    pub covered: usize,
    /// FNV-1a (32-bit) over the framebuffer's RGB565 values, little-endian, row by row.
    pub checksum: u32,
}

impl core::fmt::Display for Frame {
    /// One line for a firmware log: the avatar drawn and what the raster did.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} bytes, {} bones, {} vertices, {} triangles -> {}x{} RGB565: {} pixels covered, \
             {} triangles drawn, {} culled, {} skipped, framebuffer FNV-1a {:08x}",
            AVATAR.len(),
            self.bones,
            self.vertices,
            self.triangles,
            WIDTH,
            HEIGHT,
            self.covered,
            self.stats.drawn,
            self.stats.culled,
            self.stats.skipped,
            self.checksum
        )
    }
}

fn need(needed: usize, max: usize) -> Result<(), Error> {
    if max < needed {
        return Err(Error::CapacityExceeded { needed, max });
    }
    Ok(())
}

/// Poses `avatar` to `joints` (avatar axes; planar input is lifted) and draws it into `b`.
/// `state` carries IK's unobservable twist to the next frame.
pub fn draw(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    state: &mut IkState,
    b: &mut Buffers<'_>,
) -> Result<Frame, Error> {
    draw_lod(avatar, joints, 0, state, b)
}

/// [`draw`] with the triangles of level of detail `lod` (0: the full mesh; every level skins all
/// vertices, the levels share them).
pub fn draw_lod(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    lod: usize,
    state: &mut IkState,
    b: &mut Buffers<'_>,
) -> Result<Frame, Error> {
    let n = avatar.vertex_count();
    let nt = avatar.triangle_count(lod);
    for have in [
        b.rest.len(),
        b.rest_normals.len(),
        b.posed.len(),
        b.posed_normals.len(),
        b.scratch.len(),
    ] {
        need(n, have)?;
    }
    need(nt, b.triangles.len())?;
    let pixels = WIDTH * HEIGHT;
    need(pixels, b.color.len())?;
    need(pixels, b.depth.len())?;

    // The file's positions are little-endian i16 triples; the skinning loop reads them as i16.
    let repr = avatar.repr();
    for (o, c) in b.rest.iter_mut().zip(repr.positions.chunks_exact(6)) {
        let q = |i: usize| match (c.get(2 * i), c.get(2 * i + 1)) {
            (Some(&lo), Some(&hi)) => i16::from_le_bytes([lo, hi]),
            _ => 0,
        };
        *o = [q(0), q(1), q(2)];
    }
    let rest_n = b.rest_normals.get_mut(..n).unwrap_or_default();
    let has_normals = match avatar.normals() {
        Some(it) => {
            for (o, v) in rest_n.iter_mut().zip(it) {
                *o = v;
            }
            true
        }
        None => false,
    };
    for (o, t) in b.triangles.iter_mut().zip(avatar.triangles(lod)) {
        *o = t;
    }

    let mut lifted = [[0.0; 3]; JOINTS];
    ik::lift_planar(avatar, joints, &mut lifted);
    let nb = avatar.bones().len();
    let mut local: [Quat; MAX_BONES] = [[0.0, 0.0, 0.0, 1.0]; MAX_BONES];
    let mut global = local;
    let mut head: [Vec3; MAX_BONES] = [[0.0; 3]; MAX_BONES];
    ik::solve(avatar, &lifted, state, &mut local)?;
    ik::forward(avatar, &local, &mut global, &mut head)?;
    let mut matrices: [Mat3x4; MAX_BONES] = [stgt_core::skin::IDENTITY; MAX_BONES];
    for (m, (bone, (g, h))) in matrices
        .iter_mut()
        .zip(avatar.bones().iter().zip(global.iter().zip(&head)))
    {
        *m = rigid(*g, bone.head, *h);
    }

    // `as_chunks` reinterprets the file's n × 4 influence bytes as `[u8; 4]` per vertex, zero-copy.
    let (bones, _) = repr.skin_bones.as_chunks::<INFLUENCES>();
    let (weights, _) = repr.skin_weights.as_chunks::<INFLUENCES>();
    let rest = b.rest.get(..n).unwrap_or_default();
    let mesh = Mesh::new(
        RestPositions::Quantised {
            positions: rest,
            scale: repr.position_scale,
            offset: repr.position_offset,
        },
        has_normals.then_some(&*rest_n),
        bones,
        weights,
    )?;
    let posed = b.posed.get_mut(..n).unwrap_or_default();
    let posed_n = b.posed_normals.get_mut(..n).unwrap_or_default();
    mesh.skin(
        matrices.get(..nb).unwrap_or_default(),
        posed,
        has_normals.then_some(&mut *posed_n),
    )?;

    // Upper-body framing of the posed joint anchors (head, shoulders, wrists, hands) up to the
    // crown, the top of the rest mesh; depth over the posed mesh.
    let mut anchors = [[0.0; 3]; JOINTS];
    ik::joint_positions(avatar, &global, &head, &mut anchors)?;
    let mut frame = Bounds::EMPTY;
    for (j, p) in anchors.iter().enumerate() {
        if [NOSE, NECK, R_SHOULDER, L_SHOULDER, R_WRIST, L_WRIST].contains(&j) || j >= L_HAND {
            frame.include(*p);
        }
    }
    let crown = avatar
        .positions()
        .map(|p| p[1])
        .fold(f32::NEG_INFINITY, f32::max);
    if let Some(nose) = anchors.get(NOSE) {
        frame.include([nose[0], crown, nose[2]]);
    }
    let camera = Camera::frame(&frame, &Bounds::of(posed), WIDTH, HEIGHT, MARGIN);

    let color = b.color.get_mut(..pixels).unwrap_or_default();
    let mut target = Target::new(WIDTH, HEIGHT, Color::Rgb565(color), &mut *b.depth)?;
    target.clear(BACKGROUND);
    // The file's per-vertex colours (clothes, face) are read in place, zero-copy.
    let stats = raster::draw_mesh_painted(
        &mut target,
        &camera,
        posed,
        has_normals.then_some(&*posed_n),
        avatar.colors(),
        b.triangles.get(..nt).unwrap_or_default(),
        &SHADING,
        &mut *b.scratch,
    )?;

    let bg = raster::pack_rgb565(BACKGROUND);
    let color = b.color.get(..pixels).unwrap_or_default();
    let mut checksum: u32 = 0x811c_9dc5;
    for &px in color {
        for byte in px.to_le_bytes() {
            checksum = (checksum ^ u32::from(byte)).wrapping_mul(0x0100_0193);
        }
    }
    Ok(Frame {
        bones: nb,
        vertices: n,
        triangles: nt,
        stats,
        covered: color.iter().filter(|&&p| p != bg).count(),
        checksum,
    })
}

/// The static storage behind [`Buffers`] for the bundled avatar, 1,340,200 bytes of zero-initialised
/// memory (`.bss`): what a firmware reserves at link time.
#[derive(Debug)]
pub struct Storage {
    rest: [[i16; 3]; MAX_VERTICES],
    rest_normals: [Vec3; MAX_VERTICES],
    triangles: [[u16; 3]; MAX_TRIANGLES],
    posed: [Vec3; MAX_VERTICES],
    posed_normals: [Vec3; MAX_VERTICES],
    scratch: [ScreenVertex; MAX_VERTICES],
    color: [u16; WIDTH * HEIGHT],
    depth: [u16; WIDTH * HEIGHT],
}

const BLANK: ScreenVertex = ScreenVertex {
    x: 0,
    y: 0,
    depth: 0.0,
    shade: 0.0,
    valid: false,
};

impl Storage {
    /// All zero, so a `static` of it costs no flash.
    pub const fn new() -> Self {
        Storage {
            rest: [[0; 3]; MAX_VERTICES],
            rest_normals: [[0.0; 3]; MAX_VERTICES],
            triangles: [[0; 3]; MAX_TRIANGLES],
            posed: [[0.0; 3]; MAX_VERTICES],
            posed_normals: [[0.0; 3]; MAX_VERTICES],
            scratch: [BLANK; MAX_VERTICES],
            color: [0; WIDTH * HEIGHT],
            depth: [0; WIDTH * HEIGHT],
        }
    }

    /// The buffers of [`draw`], borrowed from this storage.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest: &mut self.rest,
            rest_normals: &mut self.rest_normals,
            triangles: &mut self.triangles,
            posed: &mut self.posed,
            posed_normals: &mut self.posed_normals,
            scratch: &mut self.scratch,
            color: &mut self.color,
            depth: &mut self.depth,
        }
    }
}

impl Default for Storage {
    fn default() -> Self {
        Self::new()
    }
}
