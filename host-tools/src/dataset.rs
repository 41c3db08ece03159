//! In-memory training data, shared by `data` (which builds and loads it) and `train`/`eval` (which use it).
//!
//! On disk a data set is a directory: `manifest.json` plus `{train,dev,test}/<id>.pose`, each `.pose` in
//! the 50-joint layout of `stgt_core::graph`, already normalised (neck at origin, unit shoulder width).

use stgt_core::graph::JOINTS;

/// One sign sequence in the 50-joint layout, normalised.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Stable identifier: the word, or the PT file name.
    pub id: String,
    /// Gloss tokens (for fingerspelling: one letter each, e.g. `["B", "E", "R", "L", "I", "N"]`).
    pub glosses: Vec<String>,
    /// Joint positions per frame, in shoulder widths with the neck at the origin.
    pub frames: Vec<[[f32; 3]; JOINTS]>,
    /// Per frame and joint, 1.0 where the position is observed or interpolated, 0.0 where it is
    /// unknown and must be masked out of any loss or metric.
    pub confidence: Vec<[f32; JOINTS]>,
}

/// A data set split by item: test ids never occur in train.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    /// Frames per second of every sample.
    pub fps: f32,
    /// Training samples.
    pub train: Vec<Sample>,
    /// Development samples (model selection).
    pub dev: Vec<Sample>,
    /// Held-out test samples.
    pub test: Vec<Sample>,
}
