//! `host-tools infer`: honest float decoding of a gloss sequence to a 50-joint `.pose`.
//!
//! Decoding starts from the checkpoint's rest frame (the mean first frame of the training set, a
//! statistic stored at training time, never a test sample's frame), feeds each predicted frame back
//! through the KV-cached step decoder, and stops at the first frame whose predicted counter reaches
//! `--stop-at`, or after `--max-frames`. Joints never observed in training (confidence 0 throughout)
//! are written at the rest frame with confidence 0, exactly as they were fed to the model in training.

use std::path::{Path, PathBuf};

use anyhow::Context;
use candle_core::{Device, IndexOp, Tensor};
use stgt_core::graph::JOINTS;

use crate::dataset::Sample;
use crate::model::Stgt;
use crate::model::checkpoint;

/// Most frames one float decode may run: the KV caches grow with every frame and T-GSA's cost
/// with its square, so memory is bounded here (40 s at 25 fps; the device default is 400).
pub const MAX_FRAMES: usize = 1000;
/// Most glosses one float decode may encode (the device default is 64).
pub const MAX_GLOSSES: usize = 256;

/// Parses `--max-frames`: an integer in `1..=MAX_FRAMES`.
pub fn frames_arg(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if (1..=MAX_FRAMES).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} is outside 1..={MAX_FRAMES}"))
    }
}

/// Parses a float argument that must be finite (not NaN, not ±inf).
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

fn write_pose(sample: &Sample, fps: f32, path: &Path) -> anyhow::Result<()> {
    sample
        .to_pose(fps)
        .write(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Decodes `glosses` from the rest frame until the counter reaches `stop_at` or `max_frames`
/// frames; returns the frames and whether the counter ended the sequence. At most [`MAX_GLOSSES`]
/// glosses and [`MAX_FRAMES`] frames; `stop_at` must be finite.
pub fn decode(
    model: &Stgt,
    glosses: &[String],
    max_frames: usize,
    stop_at: f32,
) -> anyhow::Result<(Vec<[[f32; 3]; JOINTS]>, bool)> {
    anyhow::ensure!(
        (1..=MAX_GLOSSES).contains(&glosses.len()),
        "{} glosses: a float decode takes 1..={MAX_GLOSSES}",
        glosses.len()
    );
    anyhow::ensure!(
        (1..=MAX_FRAMES).contains(&max_frames),
        "a frame limit of {max_frames}: a float decode runs 1..={MAX_FRAMES} frames"
    );
    anyhow::ensure!(
        stop_at.is_finite(),
        "the counter stop {stop_at} is not finite"
    );
    let tokens = model.tokens(glosses)?;
    let enc = model.encode_one(&tokens)?;
    let mut state = model.start(&enc)?;
    let rest = model.buffers.rest_frame.unsqueeze(0)?;
    // 1 where a joint was ever observed: the others stay at rest, as in training inputs.
    let keep = model.buffers.joint_observed.reshape((1, JOINTS, 1))?;
    let mut prev = rest.clone();
    let mut frames = Vec::new();
    for _ in 0..max_frames {
        let (joints, counter) = model.step(&enc, &mut state, &prev)?;
        let joints =
            (joints.broadcast_mul(&keep)? + rest.broadcast_mul(&keep.affine(-1.0, 1.0)?)?)?;
        let frame = to_frame(&joints.i(0)?)?;
        crate::device::check_frame(&frame, frames.len()).context("the float decoder")?;
        frames.push(frame);
        prev = joints;
        if counter.i(0)?.to_scalar::<f32>()? >= stop_at {
            return Ok((frames, true));
        }
    }
    Ok((frames, false))
}

fn to_frame(t: &Tensor) -> anyhow::Result<[[f32; 3]; JOINTS]> {
    let v: Vec<f32> = t.flatten_all()?.to_vec1()?;
    let mut f = [[0f32; 3]; JOINTS];
    for (j, xyz) in f.iter_mut().enumerate() {
        xyz.copy_from_slice(&v[j * 3..j * 3 + 3]);
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Buffers, PAD};
    use crate::model::{DecoderVariant, tests::tiny};

    fn model() -> Stgt {
        let dev = Device::Cpu;
        let cfg = tiny(DecoderVariant::StGsaGcn);
        let vocab = [PAD, "A", "B", "Ä", "ß"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut b = Buffers::from_graph(&cfg, &dev).unwrap();
        b.rest_frame = Tensor::full(0.25f32, (JOINTS, 3), &dev).unwrap();
        let mut obs = vec![1f32; JOINTS];
        obs[9] = 0.0;
        b.joint_observed = Tensor::from_vec(obs, JOINTS, &dev).unwrap();
        Stgt::new(&cfg, vocab, b, 5, &dev).unwrap()
    }

    #[test]
    fn spelling_follows_the_letter_tokens() {
        let letters: Vec<String> = ('A'..='Z')
            .map(String::from)
            .chain(["Ä", "Ö", "Ü", "ß"].map(String::from))
            .collect();
        let vocab: Vec<&str> = std::iter::once("<pad>")
            .chain(letters.iter().map(String::as_str))
            .collect();
        let spell = |w| crate::spell::glosses_for(w, &vocab, None).unwrap();
        assert_eq!(spell("Bad Tölz"), ["B", "A", "D", "T", "Ö", "L", "Z"]);
        assert_eq!(spell("Straße"), ["S", "T", "R", "A", "ß", "E"]);
    }

    #[test]
    fn decoding_stops_at_max_frames_or_the_counter() {
        let m = model();
        let g: Vec<String> = ["A", "ß", "B"].iter().map(|s| s.to_string()).collect();
        // An untrained counter is below 2 everywhere and above −2: never / at once.
        let (frames, stopped) = decode(&m, &g, 7, 2.0).unwrap();
        assert_eq!((frames.len(), stopped), (7, false));
        let (frames, stopped) = decode(&m, &g, 7, -2.0).unwrap();
        assert_eq!((frames.len(), stopped), (1, true));
        // The never-observed joint stays at the rest frame.
        let (frames, _) = decode(&m, &g, 3, 2.0).unwrap();
        assert!(frames.iter().all(|f| f[9] == [0.25; 3]));
        assert!(frames.iter().any(|f| f[10] != [0.25; 3]));
    }

    #[test]
    fn decoding_equals_feeding_the_outputs_back_through_forward() {
        let m = model();
        let g: Vec<String> = ["B", "A"].iter().map(|s| s.to_string()).collect();
        let (frames, _) = decode(&m, &g, 5, 2.0).unwrap();
        // Inputs: rest, then the decoded frames 0..3.
        let mut inputs = vec![[[0.25f32; 3]; JOINTS]];
        inputs.extend_from_slice(&frames[..4]);
        let x =
            Tensor::from_vec(inputs.concat().concat(), (1, 5, JOINTS, 3), &Device::Cpu).unwrap();
        let enc = m.encode_one(&m.tokens(&g).unwrap()).unwrap();
        let (j, _) = m.forward(&enc, &x).unwrap();
        let last = j.i((0, 4)).unwrap().to_vec2::<f32>().unwrap();
        for (jj, row) in last.iter().enumerate().filter(|&(jj, _)| jj != 9) {
            for k in 0..3 {
                assert!((row[k] - frames[4][jj][k]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn frames_glosses_and_the_stop_are_bounded() {
        let m = model();
        let long: Vec<String> = std::iter::repeat_n("A".to_string(), MAX_GLOSSES + 1).collect();
        let e = decode(&m, &long, 5, 0.9).unwrap_err().to_string();
        assert_eq!(e, "257 glosses: a float decode takes 1..=256");
        let g = vec!["A".to_string()];
        let e = decode(&m, &g, MAX_FRAMES + 1, 0.9).unwrap_err().to_string();
        assert_eq!(
            e,
            "a frame limit of 1001: a float decode runs 1..=1000 frames"
        );
        for bad in [f32::NAN, f32::INFINITY] {
            assert!(decode(&m, &g, 5, bad).is_err());
        }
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

    #[test]
    fn unknown_glosses_are_a_clear_error() {
        let err = decode(&model(), &["A".into(), "Z".into()], 5, 0.9)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "unknown gloss \"Z\"; the model knows: A B Ä ß");
    }
}
