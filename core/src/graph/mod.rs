//! The 50-joint sign skeleton and its graphs (paper §III-A, eq. 1–3; DESIGN §3).
//!
//! Everything here is `const` data or pure functions over caller buffers: no heap, no panic.

pub mod joints;

pub use joints::*;
