//! `.pose` files (pose-format): reading v0.0/v0.1/v0.2, writing v0.2, inspecting, and mapping
//! recorded layouts to the 50 joints of `stgt_core::graph`.
//!
//! Contract: everything we write loads in pose-format's own Python reader with identical values
//! (checked by `.ci/check_pose_python.py`); names are stored with their UTF-8 byte length.

pub mod format;
pub mod layout;

pub use format::{Component, Header, Pose, Version};

use anyhow::Result;
use std::path::Path;

/// The human-readable summary printed by `pose info`.
pub fn describe(pose: &Pose) -> Result<String> {
    use std::fmt::Write;
    let h = &pose.header;
    let mut s = String::new();
    writeln!(
        s,
        "version     {} (stored {})",
        pose.version()?.as_str(),
        h.version
    )?;
    writeln!(
        s,
        "canvas      {} × {} × {} (width × height × depth)",
        h.width, h.height, h.depth
    )?;
    writeln!(s, "components  {}", h.components.len())?;
    for c in &h.components {
        writeln!(
            s,
            "  {:<24} {:>4} points  {:<5} {:>5} limbs {:>4} colors",
            c.name,
            c.points.len(),
            c.format,
            c.limbs.len(),
            c.colors.len()
        )?;
    }
    writeln!(s, "points      {}", pose.points())?;
    writeln!(s, "dims        {}", pose.dims())?;
    writeln!(s, "fps         {}", pose.fps)?;
    writeln!(s, "frames      {}", pose.frames)?;
    writeln!(s, "people      {}", pose.people)?;
    writeln!(
        s,
        "missing     {:.6} (fraction of frame × person × point with confidence 0)",
        pose.missing_ratio()
    )?;
    Ok(s)
}

/// Every field and value as JSON (f32 printed shortest-round-trip; NaN becomes null).
pub fn dump(pose: &Pose) -> Result<String> {
    let h = &pose.header;
    let components: Vec<_> = h
        .components
        .iter()
        .map(|c| {
            serde_json::json!({
                "name": c.name,
                "format": c.format,
                "points": c.points,
                "limbs": c.limbs,
                "colors": c.colors,
            })
        })
        .collect();
    let v = serde_json::json!({
        "version": pose.version()?.as_str(),
        "width": h.width,
        "height": h.height,
        "depth": h.depth,
        "components": components,
        "fps": pose.fps,
        "frames": pose.frames,
        "people": pose.people,
        "points": pose.points(),
        "dims": pose.dims(),
        "data": pose.data,
        "confidence": pose.confidence,
    });
    Ok(serde_json::to_string(&v)?)
}

/// Read a `.pose` file (convenience re-export for other modules).
pub fn read(path: &Path) -> Result<Pose> {
    Pose::read(path)
}
