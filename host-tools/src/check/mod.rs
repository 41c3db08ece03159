//! `host-tools check`: the int8 device decoder (a model file) against the float reference (the
//! candle checkpoint it was converted from) on the same glosses (docs/DESIGN.md §5 "fidelity").
//!
//! - Teacher-forced: both get the same previous frames (the rest frame, then the sequence's
//!   ground truth with never-observed joints at rest) and their raw outputs are compared frame by
//!   frame. Per layer, the device's int8 path is compared with the same decoder in its f32
//!   calibration mode (same int8 weights, f32 activations) through the decoder's taps: that
//!   isolates activation quantisation per block; the float model exposes no per-block outputs.
//! - Free-running: each decodes from the rest frame on its own outputs and stops on its own counter
//!   (`counter_stop` of the model file, or `max_frames`); neither sees the ground-truth length or
//!   first frame. Errors are over the overlapping frames; the stop difference is in frames.
//!
//! Joint error: Euclidean distance per joint in shoulder widths, averaged over frames and the joints
//! observed in training (the others are the rest frame in both by construction), pooled over all
//! sequences. Bars ([`MAX_FREE_ERROR`], [`MIN_STOP_AGREEMENT`]): free-running mean ≤ 0.01 shoulder
//! widths; the stop within ±1 frame of the float model's in ≥ 95% of sequences. A failed bar is an error (exit 1) after the report.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use candle_core::{Device, IndexOp, Tensor};
use serde::Serialize;
use stgt_core::decode::{Decoder, Frame, MemoryPlan, Observer, Tap};
use stgt_core::graph::JOINTS;
use stgt_weights::model::ModelView;

use crate::dataset::Sample;
use crate::device::{core_err, decode_to_end, forced_input, observed_joints};
use crate::model::Stgt;

/// Free-running mean joint error bar, shoulder widths.
pub const MAX_FREE_ERROR: f64 = 0.01;
/// Share of sequences whose stop must be within ±1 frame of the float model's.
pub const MIN_STOP_AGREEMENT: f64 = 0.95;

/// Error of one tapped block, teacher-forced.
#[derive(Debug, Clone, Serialize)]
pub struct LayerError {
    /// Block name (stgt-core taps).
    pub block: String,
    /// ‖int8 − f32‖ / ‖f32‖ over every value and frame.
    pub rel_rms: f64,
}

/// Free-running error of one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SequenceError {
    /// Sample id.
    pub id: String,
    /// Mean joint error over the overlapping frames, shoulder widths.
    pub error: f64,
    /// Frames the device / float decoder produced.
    pub frames: [usize; 2],
}

/// How many of the worst sequences the report names.
const WORST: usize = 5;

/// The figures.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Split checked.
    pub split: String,
    /// Sequences compared.
    pub sequences: usize,
    /// Sequences skipped for glosses the model does not know.
    pub skipped: usize,
    /// Teacher-forced mean joint error, device vs float, shoulder widths.
    pub forced_joint_error: f64,
    /// Teacher-forced mean joint error of the device decoder's f32 mode (int8 weights dequantised,
    /// f32 activations) vs float: weight quantisation plus any implementation difference.
    pub forced_f32_joint_error: f64,
    /// Teacher-forced mean absolute counter difference.
    pub forced_counter_error: f64,
    /// Free-running mean joint error over overlapping frames.
    pub free_joint_error: f64,
    /// Largest per-sequence free-running mean joint error.
    pub free_joint_error_max: f64,
    /// Free-running mean joint error of the device decoder's f32 mode vs float: what weight
    /// quantisation alone does to a free decode, the floor of any activation scheme.
    pub free_f32_joint_error: f64,
    /// The sequences with the largest free-running error, worst first.
    pub worst: Vec<SequenceError>,
    /// Share of sequences whose stop frames differ by at most 1.
    pub stop_within_1: f64,
    /// Mean |device length − float length|.
    pub stop_diff_mean: f64,
    /// Sequences in which the float / device counter never stopped before `max_frames`.
    pub float_unstopped: usize,
    /// See `float_unstopped`.
    pub device_unstopped: usize,
    /// Per-block activation-quantisation error (int8 vs f32 activations, same weights).
    pub layers: Vec<LayerError>,
    /// Whether both bars hold.
    pub pass: bool,
}

/// Every tapped value of one sequence, per block, in call order (both decoders tap the same
/// blocks in the same order, so the sequences line up element by element).
#[derive(Debug, Default)]
struct Taps {
    cur: BTreeMap<String, Vec<f32>>,
}

impl Tap for Taps {
    fn tap(&mut self, name: &str, values: &[f32]) {
        self.cur
            .entry(name.to_string())
            .or_default()
            .extend_from_slice(values);
    }
}

#[derive(Debug)]
struct Ignore;

impl Observer for Ignore {
    fn observe(&mut self, _: &str, _: &[f32]) {}
}

/// Sums for a relative RMS.
#[derive(Debug, Default, Clone, Copy)]
struct Rel {
    diff: f64,
    reference: f64,
}

fn compare_taps(q: &mut Taps, f: &mut Taps, acc: &mut BTreeMap<String, Rel>) {
    for (name, fv) in &f.cur {
        if let Some(qv) = q.cur.get(name) {
            let r = acc.entry(name.clone()).or_default();
            for (&a, &b) in qv.iter().zip(fv) {
                r.diff += f64::from(a - b).powi(2);
                r.reference += f64::from(b).powi(2);
            }
        }
    }
    q.cur.clear();
    f.cur.clear();
}

/// Sum of per-joint distances over observed joints, and their count.
fn joint_error(a: &Frame, b: &Frame, observed: &[bool; JOINTS]) -> (f64, usize) {
    let mut sum = 0.0;
    let mut n = 0;
    for ((p, q), &o) in a.iter().zip(b).zip(observed) {
        if o {
            let d: f64 = p.iter().zip(q).map(|(x, y)| f64::from(x - y).powi(2)).sum();
            sum += d.sqrt();
            n += 1;
        }
    }
    (sum, n)
}

/// Joint error sums over the frames two decodes share.
fn frames_error(a: &[Frame], b: &[Frame], observed: &[bool; JOINTS]) -> (f64, usize) {
    a.iter().zip(b).fold((0.0, 0), |(e, n), (p, q)| {
        let (se, sn) = joint_error(p, q, observed);
        (e + se, n + sn)
    })
}

fn to_frame(t: &Tensor) -> Result<Frame> {
    let v: Vec<f32> = t.flatten_all()?.to_vec1()?;
    let mut f = [[0f32; 3]; JOINTS];
    for (j, xyz) in f.iter_mut().enumerate() {
        xyz.copy_from_slice(v.get(j * 3..j * 3 + 3).context("float frame too short")?);
    }
    Ok(f)
}

fn frame_tensor(f: &Frame, device: &Device) -> Result<Tensor> {
    let v: Vec<f32> = f.iter().flatten().copied().collect();
    Ok(Tensor::from_vec(v, (1, JOINTS, 3), device)?)
}

struct Bufs {
    f: Vec<f32>,
    i: Vec<i8>,
    cf: Vec<f32>,
    ci: Vec<i8>,
}

#[derive(Default)]
struct Sums {
    forced: (f64, usize),
    forced_f32: (f64, usize),
    counter: (f64, usize),
    free: (f64, usize),
    free_f32: (f64, usize),
    sequences: Vec<SequenceError>,
    within: usize,
    stop_diff: f64,
    float_unstopped: usize,
    device_unstopped: usize,
    layers: BTreeMap<String, Rel>,
}

fn check_one(
    model: &Stgt,
    view: &ModelView<'_>,
    s: &Sample,
    ids: &[u16],
    bufs: &mut Bufs,
    sums: &mut Sums,
) -> Result<()> {
    let cfg = view.config();
    let max_frames = usize::from(cfg.max_frames);
    let observed = observed_joints(view);
    let device = model.device().clone();
    // Teacher-forced: float step, device int8, device f32 (for the per-block taps).
    let tokens = model.tokens(&s.glosses)?;
    let enc = model.encode_one(&tokens)?;
    let mut state = model.start(&enc)?;
    let (mut tq, mut tf) = (Taps::default(), Taps::default());
    let mut ignore = Ignore;
    {
        let mut dq = Decoder::start_with(view, ids, &mut bufs.f, &mut bufs.i, None, Some(&mut tq))
            .map_err(core_err)?;
        let mut df = Decoder::start_with(
            view,
            ids,
            &mut bufs.cf,
            &mut bufs.ci,
            Some(&mut ignore),
            Some(&mut tf),
        )
        .map_err(core_err)?;
        let rest = *dq.rest_frame();
        let mut prev = rest;
        let (mut oq, mut of) = ([[0f32; 3]; JOINTS], [[0f32; 3]; JOINTS]);
        for gt in s.frames.iter().take(max_frames) {
            let (fj, fc) = model.step(&enc, &mut state, &frame_tensor(&prev, &device)?)?;
            let fj = to_frame(&fj.i(0)?)?;
            let fc: f32 = fc.i(0)?.to_scalar()?;
            let cq = dq.next_frame_forced(&prev, &mut oq).map_err(core_err)?;
            df.next_frame_forced(&prev, &mut of).map_err(core_err)?;
            let (e, n) = joint_error(&oq, &fj, &observed);
            sums.forced.0 += e;
            sums.forced.1 += n;
            let (e, n) = joint_error(&of, &fj, &observed);
            sums.forced_f32.0 += e;
            sums.forced_f32.1 += n;
            sums.counter.0 += f64::from((cq - fc).abs());
            sums.counter.1 += 1;
            prev = forced_input(gt, &rest, &observed);
        }
    }
    compare_taps(&mut tq, &mut tf, &mut sums.layers);

    // Free-running.
    let (float_frames, float_stopped) =
        crate::infer::decode(model, &s.glosses, max_frames, cfg.counter_stop)?;
    let (dev_frames, _, dev_stopped) =
        decode_to_end(Decoder::start(view, ids, &mut bufs.f, &mut bufs.i).map_err(core_err)?)?;
    let (e, n) = frames_error(&dev_frames, &float_frames, &observed);
    sums.free.0 += e;
    sums.free.1 += n;
    if n > 0 {
        sums.sequences.push(SequenceError {
            id: s.id.clone(),
            error: e / n as f64,
            frames: [dev_frames.len(), float_frames.len()],
        });
    }
    // The same free decode in the device's f32 mode.
    let mut ignore = Ignore;
    let (f32_frames, _, _) = decode_to_end(
        Decoder::start_with(
            view,
            ids,
            &mut bufs.cf,
            &mut bufs.ci,
            Some(&mut ignore),
            None,
        )
        .map_err(core_err)?,
    )?;
    let (e, n) = frames_error(&f32_frames, &float_frames, &observed);
    sums.free_f32.0 += e;
    sums.free_f32.1 += n;
    let diff = dev_frames.len().abs_diff(float_frames.len());
    sums.stop_diff += diff as f64;
    if diff <= 1 {
        sums.within += 1;
    }
    sums.float_unstopped += usize::from(!float_stopped);
    sums.device_unstopped += usize::from(!dev_stopped);
    Ok(())
}

/// Compares the device decoder of `view` with the float reference `model` on every sequence of
/// `split` (named `split_name`) whose glosses the model file knows, both teacher-forced and
/// free-running; `progress` is called once per sequence.
pub fn compare(
    view: &ModelView<'_>,
    model: &Stgt,
    split: &[Sample],
    split_name: &str,
    progress: &mut dyn FnMut(),
) -> Result<Report> {
    let max_glosses = usize::from(view.config().max_glosses);
    let plan = MemoryPlan::for_model(view, max_glosses).map_err(core_err)?;
    let cplan = MemoryPlan::for_calibration(view, max_glosses).map_err(core_err)?;
    let mut bufs = Bufs {
        f: vec![0.0; plan.f32_words],
        i: vec![0; plan.i8_bytes],
        cf: vec![0.0; cplan.f32_words],
        ci: vec![0; cplan.i8_bytes],
    };
    let mut sums = Sums::default();
    let (mut used, mut skipped) = (0, 0);
    for s in split {
        progress();
        let ids: Option<Vec<u16>> = s.glosses.iter().map(|g| view.gloss_id(g)).collect();
        match ids {
            Some(ids) if !ids.is_empty() && ids.len() <= max_glosses => {
                check_one(model, view, s, &ids, &mut bufs, &mut sums)
                    .with_context(|| format!("sequence {}", s.id))?;
                used += 1;
            }
            _ => skipped += 1,
        }
    }
    anyhow::ensure!(
        used > 0,
        "no sequence of split {split_name} uses only known glosses"
    );
    let mean = |(s, n): (f64, usize)| if n == 0 { f64::NAN } else { s / n as f64 };
    let free = mean(sums.free);
    let within = sums.within as f64 / used as f64;
    let report = Report {
        split: split_name.to_string(),
        sequences: used,
        skipped,
        forced_joint_error: mean(sums.forced),
        forced_f32_joint_error: mean(sums.forced_f32),
        forced_counter_error: mean(sums.counter),
        free_joint_error: free,
        free_joint_error_max: sums.sequences.iter().map(|q| q.error).fold(0.0, f64::max),
        free_f32_joint_error: mean(sums.free_f32),
        worst: {
            let mut w = std::mem::take(&mut sums.sequences);
            w.sort_by(|a, b| b.error.total_cmp(&a.error));
            w.truncate(WORST);
            w
        },
        stop_within_1: within,
        stop_diff_mean: sums.stop_diff / used as f64,
        float_unstopped: sums.float_unstopped,
        device_unstopped: sums.device_unstopped,
        layers: sums
            .layers
            .iter()
            .map(|(b, r)| LayerError {
                block: b.clone(),
                rel_rms: if r.reference > 0.0 {
                    (r.diff / r.reference).sqrt()
                } else {
                    0.0
                },
            })
            .collect(),
        pass: free <= MAX_FREE_ERROR && within >= MIN_STOP_AGREEMENT,
    };
    Ok(report)
}
