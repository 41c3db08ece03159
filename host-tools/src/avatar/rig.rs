//! MakeHuman / MPFB rig and weight files (`rig.<name>.json`, `weights.<name>.json`).

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::collections::BTreeMap;

use super::obj::Obj;

/// How a bone end is placed on the base mesh.
#[derive(Debug, Deserialize)]
pub struct End {
    /// `CUBE` (mean of a helper group's vertices) or `MEAN` (mean of listed vertices).
    pub strategy: String,
    /// Helper group for `CUBE`.
    pub cube_name: Option<String>,
    /// Vertices for `MEAN`.
    pub vertex_indices: Option<Vec<u32>>,
}

/// One bone of `rig.*.json` (fields we use).
#[derive(Debug, Deserialize)]
pub struct RigBone {
    /// Parent name, empty for the root.
    pub parent: String,
    /// Blender roll, radians.
    pub roll: f32,
    /// Head placement.
    pub head: End,
    /// Tail placement.
    pub tail: End,
}

/// `weights.*.json`.
#[derive(Debug, Deserialize)]
pub struct Weights {
    /// Per bone: `[vertex, weight]` pairs.
    pub weights: BTreeMap<String, Vec<(u32, f32)>>,
}

/// Parse a rig file.
pub fn parse_rig(text: &str, name: &str) -> Result<BTreeMap<String, RigBone>> {
    serde_json::from_str(text).with_context(|| {
        format!("{name}: expected an MPFB rig (bone name → head/tail/parent/roll)")
    })
}

/// Parse a weights file.
pub fn parse_weights(text: &str, name: &str) -> Result<Weights> {
    serde_json::from_str(text).with_context(|| {
        format!("{name}: expected MPFB weights ({{\"weights\": {{bone: [[vertex, weight], …]}}}})")
    })
}

/// The position of a bone end on the base mesh, in the mesh's own units.
pub fn place(end: &End, obj: &Obj, bone: &str) -> Result<[f32; 3]> {
    let verts: Vec<u32> = match end.strategy.as_str() {
        "CUBE" => {
            let g = end
                .cube_name
                .as_deref()
                .with_context(|| format!("bone `{bone}`: CUBE end without cube_name"))?;
            obj.group_vertices(g).with_context(|| {
                format!("bone `{bone}`: helper group `{g}` is not in the base mesh")
            })?
        }
        "MEAN" => end
            .vertex_indices
            .clone()
            .with_context(|| format!("bone `{bone}`: MEAN end without vertex_indices"))?,
        s => bail!("bone `{bone}`: unknown placement strategy `{s}` (expected CUBE or MEAN)"),
    };
    if verts.is_empty() {
        bail!("bone `{bone}`: placement uses no vertices");
    }
    let mut sum = [0.0f64; 3];
    for &v in &verts {
        let p = obj
            .positions
            .get(v as usize)
            .with_context(|| format!("bone `{bone}`: vertex {v} is not in the base mesh"))?;
        for (s, c) in sum.iter_mut().zip(p) {
            *s += f64::from(*c);
        }
    }
    Ok(sum.map(|s| (s / verts.len() as f64) as f32))
}
