//! The device path every firmware image of this repository links, so that the std simulator
//! (`firmware-sim`), the freestanding proof (`firmware-sim/freestanding`) and the Cortex-M7 images
//! (`firmware-sim/m7`) run the same code: `core` only, no heap, nothing that panics on input.
//!
//! - [`sign`]: a word spelled into glosses and decoded by the int8 decoder in static memory.
//! - [`avatar`]: the embedded avatar and pose, drawn into a banded RGB565 framebuffer.
//! - [`paint`]: stack painting, the peak stack of a call.
//! - [`reserved`]: working memory reserved at link time, handed out once.
//!
//! Only [`paint`] and [`reserved`] hold unsafe code, each block with its `// SAFETY:` reason.
//!
//! The device path's functions are `#[inline]`, so that each image compiles them as its own code:
//! under LTO a dependency's functions are optimised twice, the image's once, and without the hint
//! the move into this crate grew the Cortex-M7 decode stack by 2 KB and a drawn frame by 0.5 %
//! (`firmware-sim/m7/run.sh` counts both).
#![no_std]
#![deny(missing_docs)]
// Kept from the freestanding and Cortex-M7 workspaces, which compiled these modules before.
#![deny(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

pub mod avatar;
pub mod paint;
pub mod reserved;
pub mod sign;
