//! Owned, fixed-capacity memory behind [`Buffers`], for a firmware's `static`.

use super::{Buffers, Poser};
use crate::math::Vec3;
use crate::raster::ScreenVertex;

const BLANK: ScreenVertex = ScreenVertex {
    x: 0,
    y: 0,
    depth: 0.0,
    shade: 0.0,
    valid: false,
};

/// The buffers of a [`super::Pipeline`] for a level of at most `V` vertices and `C` chunks of
/// triangles (`raster::chunk_count` of its triangle count), with room for `N` derived rest
/// normals (0 for an avatar file with normals), all zero, so a `static` of it lands
/// in `.bss` and costs no flash. Check the capacities against [`super::FramePlan::for_avatar`] at
/// start-up: [`super::Pipeline::start`] rejects buffers that are too small with a typed error
/// either way.
#[derive(Debug)]
pub struct Storage<const V: usize, const C: usize, const N: usize> {
    rest_normals: [Vec3; N],
    posed: [Vec3; V],
    posed_normals: [Vec3; V],
    scratch: [ScreenVertex; V],
    chunk_rows: [[i16; 2]; C],
    poser: Poser,
}

impl<const V: usize, const C: usize, const N: usize> Storage<V, C, N> {
    /// All zero.
    pub const fn new() -> Self {
        Storage {
            rest_normals: [[0.0; 3]; N],
            posed: [[0.0; 3]; V],
            posed_normals: [[0.0; 3]; V],
            scratch: [BLANK; V],
            chunk_rows: [[0; 2]; C],
            poser: Poser::new(),
        }
    }

    /// The buffers, borrowed from this storage.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest_normals: &mut self.rest_normals,
            posed: &mut self.posed,
            posed_normals: &mut self.posed_normals,
            scratch: &mut self.scratch,
            chunk_rows: &mut self.chunk_rows,
            poser: &mut self.poser,
        }
    }
}

impl<const V: usize, const C: usize, const N: usize> Default for Storage<V, C, N> {
    fn default() -> Self {
        Self::new()
    }
}
