//! `host-tools pose`: inspect a `.pose` file, or map a recording to the 50 joints
//! ([`crate::pose`]).

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::pose::{Pose, describe, dump, layout};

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
