//! The commands of the `host-tools` binary, one module each: its arguments (clap) and its `run`,
//! which checks them, reads the inputs, calls the library and prints or writes the results. The
//! library modules beside `cmd` never call into it, so tests and tools use them without a
//! command line.

#[cfg(feature = "float")]
pub mod bench;
#[cfg(feature = "float")]
pub mod check;
#[cfg(feature = "float")]
pub mod convert_weights;
pub mod data;
#[cfg(feature = "float")]
pub mod eval;
#[cfg(feature = "float")]
pub mod forward;
pub mod graph;
pub mod import_avatar;
pub mod import_font;
#[cfg(feature = "float")]
pub mod infer;
pub mod pose;
pub mod render;
#[cfg(feature = "float")]
pub mod schema;
pub mod seal;
pub mod sign;
#[cfg(feature = "float")]
pub mod train;
