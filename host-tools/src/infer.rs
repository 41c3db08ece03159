//! Honest float decoding of a gloss sequence (`host-tools infer`, and every float row of `eval`).
//!
//! Decoding starts from the checkpoint's rest frame (the mean first frame of the training set, a
//! statistic stored at training time, never a test sample's frame), feeds each predicted frame back
//! through the KV-cached step decoder, and stops at the first frame whose predicted counter reaches
//! `--stop-at`, or after `--max-frames`. Joints never observed in training (confidence 0 throughout)
//! are written at the rest frame with confidence 0, exactly as they were fed to the model in training.

use anyhow::Context;
use candle_core::{IndexOp, Tensor};
use stgt_core::graph::JOINTS;

use crate::model::Stgt;

/// Most frames one float decode may run: the KV caches grow with every frame and T-GSA's cost
/// with its square, so memory is bounded here (40 s at 25 fps; the device default is 400).
pub const MAX_FRAMES: usize = 1000;
/// Most glosses one float decode may encode (the device default is 64).
pub const MAX_GLOSSES: usize = 256;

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
    use candle_core::Device;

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
    }

    #[test]
    fn unknown_glosses_are_a_clear_error() {
        let err = decode(&model(), &["A".into(), "Z".into()], 5, 0.9)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "unknown gloss \"Z\"; the model knows: A B Ä ß");
    }
}
