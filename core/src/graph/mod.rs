//! The 50-joint sign skeleton and its graphs (paper §III-A, eq. 1–3; docs/DESIGN.md §3).
//!
//! - [`joints`]: the layout (Progressive Transformers' 50 joints);
//! - [`edges`]: the edge sets C and C&M as `const` data;
//! - [`partition`]: left hand, right hand, upper limb, sharing the hands' wrist points;
//! - [`laplacian`]: adjacency, degree, `L_sym` per part, block-assembled and whole-graph;
//! - [`temporal`]: the chain Laplacian over frames and its relative-offset form.
//!
//! Everything here is `const` data or pure functions returning fixed-size arrays or filling caller
//! buffers: no heap, no panic.

pub mod edges;
pub mod joints;
pub mod laplacian;
pub mod partition;
pub mod temporal;
#[cfg(test)]
mod test_support;

pub use edges::{CONNECTIVITY, CONNECTIVITY_MOTION, Edge, GraphKind, MOTION, edges_of};
pub use joints::*;
pub use laplacian::{
    JointMatrix, adjacency, degree, graph_lsym, normalized_laplacian, part_adjacency, part_lsym,
    spatial_lsym,
};
pub use partition::{Part, multiplicity};
pub use temporal::{temporal_lsym, temporal_offset_bias};
