//! Host side of STGT. The commands of the `host-tools` binary are [`cmd`], one module each;
//! everything else is the library they call, which tests, benchmarks and fuzz targets use
//! directly.
//!
//! The float model (candle: training, float inference, evaluation, conversion, checks and
//! benchmarks) is the `float` feature. Without it the crate is the lean front door: `sign`,
//! `render`, data sets, the avatar and signed files build in a fraction of the time, since
//! `sign` needs only the int8 device path.

pub mod avatar;
#[cfg(feature = "float")]
pub mod backtranslate;
#[cfg(feature = "float")]
pub mod bench;
#[cfg(feature = "float")]
pub mod check;
pub mod cmd;
#[cfg(feature = "float")]
pub mod convert;
pub mod data;
pub mod dataset;
pub mod device;
#[cfg(feature = "float")]
pub mod eval;
pub mod font;
#[cfg(feature = "float")]
pub mod forward;
pub mod graph_stats;
#[cfg(feature = "float")]
pub mod infer;
pub mod input;
#[cfg(feature = "float")]
pub mod model;
pub mod output;
pub mod pose;
#[cfg(feature = "float")]
pub mod process;
pub mod render;
pub mod rest;
pub mod rng;
pub mod seal;
pub mod sign;
pub mod spectral;
pub mod spell;
#[cfg(feature = "float")]
pub mod train;
