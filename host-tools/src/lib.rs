//! Host side of STGT. Each command of the `host-tools` binary is one module here; `main.rs` only
//! parses arguments and calls `run`.

pub mod avatar;
pub mod backtranslate;
pub mod bench;
pub mod check;
pub mod convert;
pub mod data;
pub mod dataset;
pub mod device;
pub mod eval;
pub mod forward;
pub mod graph_stats;
pub mod infer;
pub mod input;
pub mod model;
pub mod output;
pub mod pose;
pub mod process;
pub mod render;
pub mod rest;
pub mod rng;
pub mod seal;
pub mod sign;
pub mod spectral;
pub mod spell;
pub mod train;
