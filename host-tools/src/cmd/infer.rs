//! `host-tools infer`: honest float decoding of a gloss sequence to a 50-joint `.pose`
//! ([`crate::infer`]).

use std::path::{Path, PathBuf};

use anyhow::Context;
use candle_core::Device;
use stgt_core::graph::JOINTS;

use crate::dataset::Sample;
use crate::infer::{MAX_FRAMES, decode};
use crate::model::checkpoint;

/// Parses `--max-frames` (here and in `eval`): an integer in `1..=MAX_FRAMES`.
pub fn frames_arg(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (1..=MAX_FRAMES).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} is outside 1..={MAX_FRAMES}"))
    }
}

/// Parses a float argument that must be finite (not NaN, not ±inf): `--stop-at` here and in
/// `eval`, `--counter-stop` of `convert-weights`.
pub fn finite_arg(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s} is not a finite number"))
    }
}

/// Decode glosses with a trained float checkpoint.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["glosses", "word"])))]
pub struct Args {
    /// Checkpoint directory written by `host-tools train` (uses its model.safetensors).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Space-separated gloss sequence, e.g. "B E R L I N".
    #[arg(long)]
    pub glosses: Option<String>,
    /// A word to fingerspell letter by letter in the model's alphabet, e.g. Berlin (letters match
    /// case-insensitively, longest first: Spanish LL is one letter).
    #[arg(long)]
    pub word: Option<String>,
    /// The signed language of --word, for a model of several (e.g. ase; the error lists the
    /// model's).
    #[arg(long, requires = "word")]
    pub language: Option<String>,
    /// Output `.pose` file (50-joint layout, pose-format v0.2), written atomically.
    #[arg(long)]
    pub out: PathBuf,
    /// Stop after this many frames if the counter has not ended the sequence (1..=1000: memory
    /// grows with every frame).
    #[arg(long, default_value_t = 400, value_parser = frames_arg)]
    pub max_frames: usize,
    /// The sequence ends at the first frame whose predicted counter (progress 0→1) reaches this
    /// (a finite number).
    #[arg(long, default_value_t = 0.97, value_parser = finite_arg)]
    pub stop_at: f32,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs = checkpoint::files(&args.checkpoint, "model.safetensors").to_vec();
    inputs.push(args.checkpoint.clone());
    crate::output::check_output(&args.out, &inputs)?;
    let (model, _, meta) = checkpoint::load(&args.checkpoint, "model.safetensors", &Device::Cpu)
        .with_context(|| format!("loading checkpoint {}", args.checkpoint.display()))?;
    let glosses: Vec<String> = match (&args.glosses, &args.word) {
        (Some(g), _) => g.split_whitespace().map(str::to_string).collect(),
        (None, Some(w)) => {
            let vocab: Vec<&str> = model.vocab.iter().map(String::as_str).collect();
            crate::spell::glosses_for(w, &vocab, args.language.as_deref())?
        }
        (None, None) => anyhow::bail!("give --glosses or --word"),
    };
    anyhow::ensure!(!glosses.is_empty(), "no glosses to decode");
    let (frames, stopped) = decode(&model, &glosses, args.max_frames, args.stop_at)?;
    let observed: Vec<f32> = model.buffers.joint_observed.to_vec1()?;
    let mut conf = [0f32; JOINTS];
    conf.copy_from_slice(&observed);
    let sample = Sample {
        id: glosses.join(" "),
        glosses: glosses.clone(),
        confidence: vec![conf; frames.len()],
        frames,
    };
    write_pose(&sample, meta.fps, &args.out)?;
    println!(
        "{}: {} frames at {} fps ({}) -> {}",
        sample.id,
        sample.frames.len(),
        meta.fps,
        if stopped {
            "counter reached the end"
        } else {
            "stopped at --max-frames"
        },
        args.out.display()
    );
    Ok(())
}

/// Writes the decoded word as a 50-joint `.pose`.
fn write_pose(sample: &Sample, fps: f32, path: &Path) -> anyhow::Result<()> {
    sample
        .to_pose(fps)
        .write(path)
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_limits_and_stops_parse_within_their_bounds() {
        assert_eq!(frames_arg("1000"), Ok(1000));
        assert_eq!(frames_arg("0").unwrap_err(), "0 is outside 1..=1000");
        assert_eq!(frames_arg("3200").unwrap_err(), "3200 is outside 1..=1000");
        for bad in ["NaN", "inf", "-inf"] {
            assert_eq!(
                finite_arg(bad).unwrap_err(),
                format!("{bad} is not a finite number")
            );
        }
        assert_eq!(finite_arg("0.5"), Ok(0.5));
    }
}
