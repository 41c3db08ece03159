//! One avatar frame the way a device draws it, the same in every firmware build (`firmware-sim`,
//! `freestanding/` and `m7/`): so it uses `core` only and no heap.
//!
//! The avatar file (`assets/avatar.stga`) and one 50-joint pose (`firmware-sim/frame_gsg_b.rs`,
//! frame 12 of the German fingerspelled B) are embedded as flash would hold them. [`draw`] runs
//! core's avatar-frame pipeline (`stgt_core::avatar`) over caller buffers: the pose lifted by
//! `ik::lift_planar` (the fixture's z is flat), solved, skinned, framed by one frame's
//! `Framing::DEVICE` fit and drawn into a `WIDTH × HEIGHT` RGB565 image in bands of [`BAND_ROWS`]
//! rows with a u16 z-buffer, each band handed on as a display driver's DMA would take it (here:
//! into the checksum). The avatar's rest mesh, skin, colours and triangles are read in place; RAM
//! holds the level's posed vertices and one band. Every buffer too small for the avatar is a typed
//! `stgt_core::Error` before anything is written; nothing here can panic.

use stgt_core::Error;
use stgt_core::avatar::{self as pipeline, Fit, Framing, Pipeline};
use stgt_core::graph::JOINTS;
use stgt_core::hash::Fnv1a32;
use stgt_core::ik::{self, IkState};
use stgt_core::math::Vec3;
use stgt_core::raster::{self, Caption, Color, DrawStats, Target};
use stgt_weights::avatar::AvatarView;

pub use stgt_core::avatar::BACKGROUND;

/// The avatar file, as flash would hold it.
pub static AVATAR: &[u8] = include_bytes!("../../../assets/avatar.stga");

/// The caption font (`assets/caption.stgf`: every letter of the 19 alphabets), as flash would
/// hold it.
pub static FONT: &[u8] = include_bytes!("../../../assets/caption.stgf");

/// The embedded pose: frame 12 of the German fingerspelled B in avatar axes (NaN: not tracked).
pub static FRAME: [Vec3; JOINTS] = include!("../../frame_gsg_b.rs");

/// Framebuffer size: the 320×240 signage panel of the device budget (docs/DESIGN.md §8,
/// docs/BUDGETS.md).
pub const WIDTH: usize = 320;
/// See [`WIDTH`].
pub const HEIGHT: usize = 240;
/// Rows of a band: 48 rows of RGB565 and depth are 61,440 bytes (five bands a frame), within
/// the 64 KiB of frame memory a 1 MiB part can spare.
pub const BAND_ROWS: usize = 48;
/// Vertex capacity of the static buffers: the bundled avatar's full mesh, 13,524, with headroom
/// (a firmware that only draws a lower level reserves that level's count).
pub const MAX_VERTICES: usize = 14_000;
/// Triangle capacity of the band index: the bundled avatar's full mesh has 27,036.
pub const MAX_TRIANGLES: usize = 27_500;

/// Every working buffer of [`draw`], caller-owned (a firmware gives each a `static`): the
/// pipeline's per-frame buffers (`stgt_core::avatar::FramePlan` gives their sizes) and one band.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Posed and projected vertices of the level drawn.
    pub mesh: pipeline::Buffers<'a>,
    /// RGB565 colour, `WIDTH × BAND_ROWS`.
    pub color: &'a mut [u16],
    /// Depth, `WIDTH × BAND_ROWS`.
    pub depth: &'a mut [u16],
}

/// What [`draw`] produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Avatar bones posed.
    pub bones: usize,
    /// Vertices skinned.
    pub vertices: usize,
    /// Triangles of the level drawn.
    pub triangles: usize,
    /// Raster statistics (`pixels`: written by the depth test, so a pixel may count twice).
    pub stats: DrawStats,
    /// Framebuffer pixels that differ from the background.
    pub covered: usize,
    /// FNV-1a (32-bit) over the image's RGB565 values, little-endian, row by row (band by band).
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

/// Poses `avatar` to `joints` (avatar axes; planar input is lifted) and draws it into `b`.
/// `state` carries IK's unobservable twist to the next frame.
#[inline]
pub fn draw(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    state: &mut IkState,
    b: &mut Buffers<'_>,
) -> Result<Frame, Error> {
    draw_lod(avatar, joints, 0, state, b)
}

/// [`draw`] at level of detail `lod` (0: the full mesh; each level has its own, fewer vertices).
#[inline]
pub fn draw_lod(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    lod: usize,
    state: &mut IkState,
    b: &mut Buffers<'_>,
) -> Result<Frame, Error> {
    draw_lod_marked(avatar, joints, lod, state, b, None, &mut || {})
}

/// [`draw_lod`], with a `caption` along the bottom of the image (the avatar framed above it,
/// each band captioned before it is handed on), calling `mark` once the pipeline has started
/// (once per level on a device) and once the frame is drawn and handed on: what a counter needs
/// to tell the per-frame work apart.
#[inline]
pub fn draw_lod_marked(
    avatar: &AvatarView<'_>,
    joints: &[Vec3; JOINTS],
    lod: usize,
    state: &mut IkState,
    b: &mut Buffers<'_>,
    caption: Option<&Caption<'_>>,
    mark: &mut dyn FnMut(),
) -> Result<Frame, Error> {
    // The band is checked first: `Target::band` writes nothing, `Pipeline::start` checks all its
    // buffers before it writes any.
    let mut band = Target::band(
        WIDTH,
        HEIGHT,
        BAND_ROWS,
        Color::Rgb565(&mut *b.color),
        &mut *b.depth,
    )?;
    let mut p = Pipeline::start(avatar, lod, b.mesh.reborrow())?;
    mark();
    let mut lifted = [[0.0; 3]; JOINTS];
    ik::lift_planar(avatar, joints, &mut lifted);
    core::mem::swap(p.poser_mut().state_mut(), state);
    let posed = p.pose(&lifted);
    core::mem::swap(p.poser_mut().state_mut(), state);
    posed?;
    let mut fit = Fit::new(p.landmarks(), Framing::DEVICE);
    p.fit(&mut fit);
    let strip = caption.map_or(0, Caption::rows);
    if strip >= HEIGHT {
        return Err(Error::CaptionTooTall {
            rows: strip,
            height: HEIGHT,
        });
    }
    let bg = raster::pack_rgb565(BACKGROUND);
    let mut checksum = Fnv1a32::new();
    let mut covered = 0;
    let mut captioned = Ok(());
    // The display driver's part: each finished band, in order.
    let stats = p.draw_banded(&fit.camera(WIDTH, HEIGHT - strip), &mut band, |band| {
        if let Some(c) = caption
            && captioned.is_ok()
        {
            captioned = c.draw(band).map(|_| ());
        }
        for &px in band.rgb565().unwrap_or_default() {
            checksum.bytes(&px.to_le_bytes());
            covered += usize::from(px != bg);
        }
    })?;
    captioned?;
    mark();
    Ok(Frame {
        bones: p.poser().bones(),
        vertices: p.vertices(),
        triangles: p.triangles(),
        stats,
        covered,
        checksum: checksum.finish(),
    })
}

/// The static storage behind [`Buffers`] for the bundled avatar, zero-initialised memory (`.bss`):
/// what a firmware reserves at link time (a file with normals needs no derived-normal buffer).
#[derive(Debug)]
pub struct Storage {
    mesh: pipeline::StaticStorage<MAX_VERTICES, { raster::chunk_count(MAX_TRIANGLES) }, 0>,
    color: [u16; WIDTH * BAND_ROWS],
    depth: [u16; WIDTH * BAND_ROWS],
}

impl Storage {
    /// All zero, so a `static` of it costs no flash.
    pub const fn new() -> Self {
        Storage {
            mesh: pipeline::StaticStorage::new(),
            color: [0; WIDTH * BAND_ROWS],
            depth: [0; WIDTH * BAND_ROWS],
        }
    }

    /// The buffers of [`draw`], borrowed from this storage.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            mesh: self.mesh.buffers(),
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
