//! What the host commands that run the int8 device decoder share (`convert-weights`' calibration,
//! `check`, `bench decode`, `sign`, `eval`): the decoder's input as it is fed ground truth, a free
//! decode to the end, and its errors as `anyhow` errors.

use anyhow::Context;
use stgt_core::decode::{Decoder, Frame};
use stgt_core::graph::JOINTS;
use stgt_core::model::{TensorName, joint_observed};
use stgt_weights::model::ModelView;

/// Joints observed in training, read from `buffers.joint_observed` as the decoder reads it
/// ([`joint_observed`]); all of them when the file has no such tensor.
pub fn observed_joints(view: &ModelView<'_>) -> [bool; JOINTS] {
    let mut obs = [true; JOINTS];
    let name = TensorName::JOINT_OBSERVED.to_string();
    if let Some(v) = view.tensor(&name).and_then(|t| t.f32s()) {
        for (j, o) in obs.iter_mut().enumerate() {
            *o = joint_observed(v.get(j).unwrap_or(1.0));
        }
    }
    obs
}

/// A ground-truth frame as the model is fed it: joints never observed in training at rest (as in
/// training inputs and in `infer::decode`).
pub fn forced_input(gt: &Frame, rest: &Frame, observed: &[bool; JOINTS]) -> Frame {
    let mut f = *gt;
    for ((x, r), &o) in f.iter_mut().zip(rest).zip(observed) {
        if !o {
            *x = *r;
        }
    }
    f
}

/// Decodes from the rest frame on the decoder's own outputs until its counter (or the model's
/// frame limit) ends the sequence: each frame, its counter, and whether the counter ended it.
/// A frame outside [`MAX_COORDINATE`] fails the decode ([`check_frame`]).
pub fn decode_to_end(mut dec: Decoder<'_, '_>) -> anyhow::Result<(Vec<Frame>, Vec<f32>, bool)> {
    let (mut frames, mut counters) = (Vec::new(), Vec::new());
    let mut frame = [[0f32; 3]; JOINTS];
    while let Some(c) = dec.next_frame(&mut frame).map_err(core_err)? {
        check_frame(&frame, frames.len()).context("the int8 decoder")?;
        frames.push(frame);
        counters.push(c);
    }
    Ok((frames, counters, dec.finished()))
}

/// Largest coordinate a decoded joint may have, in shoulder widths: a signer reaches about 2 from
/// the neck; anything past 100 is a broken model (huge or overflowing weights), not a pose.
pub const MAX_COORDINATE: f32 = 100.0;

/// Fails, naming the frame and joint, when a decoded coordinate is not finite or beyond
/// [`MAX_COORDINATE`]: float and int8 decodes alike, so no command writes NaN or 1e30 joints.
pub fn check_frame(frame: &Frame, index: usize) -> anyhow::Result<()> {
    for (j, xyz) in frame.iter().enumerate() {
        if let Some(v) = xyz
            .iter()
            .find(|v| !v.is_finite() || v.abs() > MAX_COORDINATE)
        {
            anyhow::bail!(
                "decoded frame {index}, joint {j} has the coordinate {v}: beyond ±{MAX_COORDINATE} \
                 shoulder widths, so the model's weights are broken"
            );
        }
    }
    Ok(())
}

/// An stgt-core error as an anyhow error.
pub fn core_err(e: stgt_core::Error) -> anyhow::Error {
    anyhow::anyhow!("device decoder: {e}")
}
