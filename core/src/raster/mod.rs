//! Software rasterizer for the skinned avatar (docs/DESIGN.md §8): fixed-point edge functions, a
//! 16-bit z-buffer, Lambert shading with one directional light plus ambient, of one surface colour
//! or of colours per vertex (clothes, face), into a caller framebuffer in RGB565 or RGB888; an
//! optional skeleton overlay drawn as lines on top.
//!
//! Contract:
//! - All memory is the caller's: a colour buffer (`&mut [u16]` RGB565 or `&mut [u8]` RGB888), a depth
//!   buffer `&mut [u16]` of `width × height`, and a scratch buffer of one [`ScreenVertex`] per mesh
//!   vertex. [`Target::new`] checks the sizes once ([`Error::FramebufferSize`],
//!   [`Error::CapacityExceeded`]). No heap, no panic on any input.
//! - Triangles with a non-finite vertex (NaN, ±∞) or a vertex outside the guard band
//!   (±[`GUARD_PX`] pixels around the framebuffer origin) are skipped, not clipped; zero-area
//!   (degenerate) triangles are skipped; triangles outside the framebuffer cost only their
//!   bounding-box test. Triangle indices are range-checked up front ([`Error::VertexOutOfRange`]).
//! - Camera: orthographic, looking along −z with +y up (the avatar faces +z). [`Camera::frame`] fits
//!   a bounding box (the caller passes the posed head, shoulders and hands) into the framebuffer.
//!   Orthographic because the signer stands at conversational distance relative to the arm's reach,
//!   so perspective would add little, and it has no near plane to clip against: every finite vertex
//!   projects to a finite point.
//!
//! Precision: screen coordinates are 28.4 fixed point ([`SUBPIXEL_BITS`] = 4, 1/16 pixel), the
//! usual choice for 1–2k pixel framebuffers. Accepted vertices satisfy |x|, |y| ≤ [`GUARD_PX`] =
//! 2¹³ px, so fixed coordinates are within ±2¹⁷ and edge deltas within ±2¹⁸. An edge function
//! `E(p) = Δx·(p.y − a.y) − Δy·(p.x − a.x)` evaluated at any sample inside the bounding box is then
//! bounded by 2·2¹⁸·2¹⁸ = 2³⁷, which is why it is held in `i64` (it would overflow `i32` beyond a
//! guard band of ±2¹⁰ px) and can never overflow there: 2³⁷ ≪ 2⁶³. The pixel steps add ±16·Δ
//! (≤ 2²²) and stay inside the same bound because samples never leave the bounding box. Framebuffers
//! are limited to [`MAX_DIM`] = 2048 pixels a side, well inside the guard band.
//!
//! Fill rule: top-left, with samples at pixel centres. Edge values are exact integers, so "E = 0 on a
//! non-top-left edge" is excluded by a bias of −1 and two triangles sharing an edge cover each pixel
//! centre on it exactly once. Depth and the shade are interpolated from the edge values in f32
//! (fixed summation order, so bit-identical across runs and targets); depth is quantised to u16 with
//! 0 nearest, and a pixel is written only when strictly nearer than what the buffer holds.

mod camera;
mod caption;
mod line;
mod target;
mod triangle;

pub use camera::{Bounds, Camera};
pub use caption::{Caption, CaptionStats, CaptionStyle, MAX_SCALE};
pub use line::{draw_lines, draw_points};
pub use target::{Color, Target, pack_rgb565, pack_rgb888};
pub use triangle::{
    CHUNK_TRIANGLES, Cull, DrawStats, ScreenVertex, Shading, Triangles, check_vertices,
    chunk_count, chunk_rows, draw_mesh, draw_mesh_painted, project_vertices, raster_triangles,
    vertex_normals,
};

/// Largest supported framebuffer side, in pixels.
pub const MAX_DIM: usize = 2048;
/// Fractional bits of the fixed-point screen coordinates (28.4).
pub const SUBPIXEL_BITS: u32 = 4;
/// Vertices farther than this from the framebuffer origin (in pixels, either axis) are rejected.
pub const GUARD_PX: f32 = 8192.0;
/// Depth value the buffer is cleared to (farther than anything drawn).
pub const DEPTH_FAR: u16 = u16::MAX;

const _: () = assert!((MAX_DIM as f32) < GUARD_PX);
// Edge-function bound of the module docs: 2 · (2·guard·2^sub)² must fit an i64 with room to spare.
const _: () = {
    let guard_fixed = (GUARD_PX as i64) << SUBPIXEL_BITS;
    let delta = 2 * guard_fixed;
    assert!(2 * delta * delta < i64::MAX / 4);
};

use crate::Error;
