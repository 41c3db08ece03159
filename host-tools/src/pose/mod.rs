//! `.pose` files (pose-format): reading v0.0/v0.1/v0.2, writing v0.2, inspecting, and mapping
//! recorded layouts to the 50 joints of `stgt_core::graph`.
//!
//! Contract: everything we write loads in pose-format's own Python reader with identical values
//! (checked by `.ci/check_pose_python.py`); names are stored with their UTF-8 byte length.

pub mod format;
pub mod layout;

pub use format::{Component, Header, Pose, Version};

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// `host-tools pose …`
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Print version, components, fps, frames, people, dimensions and the missing-point ratio.
    Info {
        /// The `.pose` file to inspect (pose-format v0.0, v0.1 or v0.2).
        file: PathBuf,
        /// Also write every header field and every value (data and confidence, flat, row-major
        /// frames × people × points × dims) as JSON to this path (`-` for stdout); used to compare
        /// our reader with pose-format's.
        #[arg(long, value_name = "JSON")]
        dump_json: Option<PathBuf>,
    },
    /// Map a MediaPipe Holistic (full or reduced) or OpenPose BODY_25+hands recording to the 50-joint
    /// layout (one component, named points, our graph's edges as limbs) and write it as v0.2.
    Convert {
        /// Input `.pose` file.
        input: PathBuf,
        /// Output `.pose` file, written atomically (temporary file, then rename).
        #[arg(long, value_name = "OUT.pose")]
        out: PathBuf,
    },
}

/// Run a `pose` subcommand.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Info { file, dump_json } => {
            if let Some(out) = dump_json.as_deref().filter(|o| o.as_os_str() != "-") {
                crate::output::check_output(out, &[&file])?;
            }
            let pose = Pose::read(&file)?;
            print!("{}", describe(&pose)?);
            if let Some(out) = dump_json {
                let json = dump(&pose)?;
                if out.as_os_str() == "-" {
                    println!("{json}");
                } else {
                    crate::output::write_atomic(&out, json.as_bytes())?;
                }
            }
            Ok(())
        }
        Command::Convert { input, out } => {
            crate::output::check_output(&out, &[&input])?;
            let pose = Pose::read(&input)?;
            let mapping = layout::Mapping::for_header(&pose.header)
                .with_context(|| format!("converting {}", input.display()))?;
            let converted = layout::convert(&pose)?;
            converted
                .write(&out)
                .with_context(|| format!("writing {}", out.display()))?;
            println!(
                "{} ({}, {} frames) -> {} (50 joints, missing {:.4})",
                input.display(),
                mapping.layout,
                converted.frames,
                out.display(),
                converted.missing_ratio()
            );
            Ok(())
        }
    }
}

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
