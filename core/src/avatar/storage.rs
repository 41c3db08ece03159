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

/// The buffers of a [`super::Pipeline`] for at most `V` vertices and `T` triangles, all zero,
/// so a `static` of it lands in `.bss` and costs no flash. Check the capacities against
/// [`super::FramePlan::for_avatar`] at start-up: [`super::Pipeline::start`] rejects buffers that
/// are too small with a typed error either way.
#[derive(Debug)]
pub struct Storage<const V: usize, const T: usize> {
    rest: [[i16; 3]; V],
    rest_normals: [Vec3; V],
    triangles: [[u16; 3]; T],
    level_vertices: [u16; V],
    posed: [Vec3; V],
    posed_normals: [Vec3; V],
    scratch: [ScreenVertex; V],
    poser: Poser,
}

impl<const V: usize, const T: usize> Storage<V, T> {
    /// All zero.
    pub const fn new() -> Self {
        Storage {
            rest: [[0; 3]; V],
            rest_normals: [[0.0; 3]; V],
            triangles: [[0; 3]; T],
            level_vertices: [0; V],
            posed: [[0.0; 3]; V],
            posed_normals: [[0.0; 3]; V],
            scratch: [BLANK; V],
            poser: Poser::new(),
        }
    }

    /// The buffers, borrowed from this storage.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest: &mut self.rest,
            rest_normals: &mut self.rest_normals,
            triangles: &mut self.triangles,
            level_vertices: &mut self.level_vertices,
            posed: &mut self.posed,
            posed_normals: &mut self.posed_normals,
            scratch: &mut self.scratch,
            poser: &mut self.poser,
        }
    }
}

impl<const V: usize, const T: usize> Default for Storage<V, T> {
    fn default() -> Self {
        Self::new()
    }
}
