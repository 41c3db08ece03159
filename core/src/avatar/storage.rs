//! Owned memory behind [`Buffers`]: the one owning type, for a firmware's `static` (fixed arrays,
//! [`StaticStorage`]) and for a host (vectors sized by a [`super::FramePlan`]) alike.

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

/// The buffers of a [`super::Pipeline`], owned: derived rest normals `R`, posed positions and
/// normals `P`, projected vertices `S` and the triangle chunks' row ranges `C`, each anything
/// that lends a mutable slice (an array, a `Vec`), and the IK state. Check the capacities against
/// [`super::FramePlan::for_avatar`] at start-up: [`super::Pipeline::start`] rejects buffers that
/// are too small with a typed error either way.
#[derive(Debug)]
pub struct Storage<R, P, S, C> {
    rest_normals: R,
    posed: P,
    posed_normals: P,
    scratch: S,
    chunk_rows: C,
    poser: Poser,
}

/// [`Storage`] in fixed arrays for a level of at most `V` vertices and `C` chunks of triangles
/// (`raster::chunk_count` of its triangle count), with room for `N` derived rest normals (0 for
/// an avatar file with normals), all zero, so a `static` of it lands in `.bss` and costs no flash.
pub type StaticStorage<const V: usize, const C: usize, const N: usize> =
    Storage<[Vec3; N], [Vec3; V], [ScreenVertex; V], [[i16; 2]; C]>;

impl<const V: usize, const C: usize, const N: usize> StaticStorage<V, C, N> {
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
}

impl<const V: usize, const C: usize, const N: usize> Default for StaticStorage<V, C, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<R, P, S, C> Storage<R, P, S, C>
where
    R: AsMut<[Vec3]>,
    P: AsMut<[Vec3]>,
    S: AsMut<[ScreenVertex]>,
    C: AsMut<[[i16; 2]]>,
{
    /// Storage over these arrays (a host's vectors of a plan's sizes) with a fresh IK state.
    pub fn from_parts(
        rest_normals: R,
        posed: P,
        posed_normals: P,
        scratch: S,
        chunk_rows: C,
    ) -> Self {
        Storage {
            rest_normals,
            posed,
            posed_normals,
            scratch,
            chunk_rows,
            poser: Poser::new(),
        }
    }

    /// The buffers, borrowed from this storage.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            rest_normals: self.rest_normals.as_mut(),
            posed: self.posed.as_mut(),
            posed_normals: self.posed_normals.as_mut(),
            scratch: self.scratch.as_mut(),
            chunk_rows: self.chunk_rows.as_mut(),
            poser: &mut self.poser,
        }
    }
}
