//! `host-tools eval`: DTW-MJE of predictions against held-out recordings, and the two baselines.
//!
//! Contract: nothing here sees a test sample's frames before scoring it. The baselines are fitted on the
//! training split only and predict from the gloss sequence alone (the mean-pose length comes from the
//! number of glosses, never from the test sample); a model plugs in through [`evaluate_split`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail, ensure};
use indicatif::{ProgressBar, ProgressStyle};
use stgt_core::graph::JOINTS;

use crate::dataset::{Dataset, Sample};

/// One frame of joints, in shoulder widths.
pub type Frame = [[f32; 3]; JOINTS];

/// DTW mean joint error, in shoulder widths (the data are normalised to unit shoulder width).
///
/// With prediction frames `pᵢ` (i = 1..n) and ground-truth frames `tⱼ` (j = 1..m):
///
/// - frame cost `c(i, j) = (1/|Vⱼ|) Σ_{k ∈ Vⱼ} ‖pᵢₖ − tⱼₖ‖₂`, the mean Euclidean distance over the joints
///   `Vⱼ = {k : truth_conf[j][k] > 0}` observed in truth frame j. Truth frames with no observed joint
///   (or without a confidence row) are dropped before alignment: they carry no evidence, and keeping
///   them at cost 0 would let a prediction park frames on them for free;
/// - alignment: classic DTW, `D(i, j) = c(i, j) + min(D(i−1, j−1), D(i−1, j), D(i, j−1))`, `D(0, 0) = 0`,
///   `D(i, 0) = D(0, j) = ∞`, i.e. steps (1,1), (1,0), (0,1), no window, no slope weights;
/// - result `D(n, m) / K`, where K is the number of cells on the optimal path
///   (`max(n, m) ≤ K ≤ n + m − 1`; on equal cost the diagonal step is preferred), so the score is the
///   mean joint error per aligned frame pair.
///
/// Returns NaN if either sequence is empty after dropping unobserved frames, or if any coordinate is
/// NaN; [`evaluate_split`] turns that into an error naming the sample.
///
/// How this differs from Progressive Transformers (verified in its code, BenSaunders27/
/// ProgressiveTransformersSLP `helpers.py::calculate_dtw` with `dtw.py`, commit b2cc229): PT's frame cost
/// is `Σ |x − y|` over all 150 coordinates (an L1 sum, not a per-joint Euclidean mean, and no masking),
/// its DTW is the same three-step recursion, and it divides the accumulated cost by the number of
/// *reference* frames (`acc_cost_matrix.shape[0]`), not by the path length. For an error of the same
/// size δ in every coordinate PT reports `150·δ·K/m` against our `√3·δ`, about 87 times ours when the
/// path does not stretch, more when it does. PT also cuts both sequences at the maximum of the counter
/// channel and drops the hypothesis's first frame before aligning.
pub fn dtw_mje(pred: &[Frame], truth: &[Frame], truth_conf: &[[f32; JOINTS]]) -> f32 {
    let observed: Vec<(&Frame, &[f32; JOINTS])> = truth
        .iter()
        .zip(truth_conf)
        .filter(|(_, c)| c.iter().any(|&x| x > 0.0))
        .collect();
    let m = observed.len();
    if pred.is_empty() || m == 0 {
        return f32::NAN;
    }
    let cost = |p: &Frame, (t, c): (&Frame, &[f32; JOINTS])| -> f64 {
        let (mut sum, mut k) = (0.0f64, 0u32);
        for ((pj, tj), &cj) in p.iter().zip(t).zip(c) {
            if cj > 0.0 {
                let d2: f64 = pj
                    .iter()
                    .zip(tj)
                    .map(|(&a, &b)| (f64::from(a) - f64::from(b)).powi(2))
                    .sum();
                sum += d2.sqrt();
                k += 1;
            }
        }
        sum / f64::from(k)
    };
    // Two rolling rows of (accumulated cost, path length).
    let mut prev = vec![(f64::INFINITY, 0u64); m + 1];
    let mut cur = prev.clone();
    prev[0] = (0.0, 0);
    for p in pred {
        cur[0] = (f64::INFINITY, 0);
        for (j, &t) in observed.iter().enumerate() {
            let (diag, up, left) = (prev[j], prev[j + 1], cur[j]);
            let mut best = diag;
            for cand in [up, left] {
                if cand.0 < best.0 {
                    best = cand;
                }
            }
            let c = cost(p, t);
            cur[j + 1] = (best.0 + c, best.1 + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
        prev[0] = (f64::INFINITY, 0);
    }
    let (total, len) = prev[m];
    if len == 0 {
        return f32::NAN;
    }
    (total / len as f64) as f32
}

/// The mean-pose baseline: one average training frame, held for a length predicted from the number of
/// glosses.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanPose {
    /// Per joint, the mean over all training frames where it is observed (the neck origin, 0, if never).
    pub frame: Frame,
    /// Mean training length (frames, rounded) per number of glosses.
    pub length_by_glosses: BTreeMap<usize, usize>,
    /// Training frames per gloss over the whole split, for gloss counts never seen in training.
    pub frames_per_gloss: f64,
}

impl MeanPose {
    /// Predicted number of frames for `glosses` glosses (at least 1).
    pub fn length(&self, glosses: usize) -> usize {
        let len = self
            .length_by_glosses
            .get(&glosses)
            .copied()
            .unwrap_or_else(|| (self.frames_per_gloss * glosses as f64).round() as usize);
        len.max(1)
    }

    /// The mean frame, repeated for the length predicted from the number of glosses.
    pub fn predict(&self, glosses: &[String]) -> Vec<Frame> {
        vec![self.frame; self.length(glosses.len())]
    }
}

/// Fits [`MeanPose`] on training samples (only confident joints enter the mean).
pub fn mean_pose_baseline(train: &[Sample]) -> MeanPose {
    let mut sum = [[0.0f64; 3]; JOINTS];
    let mut count = [0u64; JOINTS];
    let mut lengths: BTreeMap<usize, (usize, usize)> = BTreeMap::new();
    let (mut frames, mut glosses) = (0usize, 0usize);
    for s in train {
        for (f, c) in s.frames.iter().zip(&s.confidence) {
            for ((acc, n), (p, &cj)) in sum.iter_mut().zip(&mut count).zip(f.iter().zip(c)) {
                if cj > 0.0 {
                    for (a, &x) in acc.iter_mut().zip(p) {
                        *a += f64::from(x);
                    }
                    *n += 1;
                }
            }
        }
        let e = lengths.entry(s.glosses.len()).or_default();
        e.0 += s.frames.len();
        e.1 += 1;
        frames += s.frames.len();
        glosses += s.glosses.len();
    }
    let mut frame = [[0.0f32; 3]; JOINTS];
    for ((out, acc), &n) in frame.iter_mut().zip(&sum).zip(&count) {
        if n > 0 {
            for (o, &a) in out.iter_mut().zip(acc) {
                *o = (a / n as f64) as f32;
            }
        }
    }
    MeanPose {
        frame,
        length_by_glosses: lengths
            .into_iter()
            .map(|(k, (total, n))| (k, (total as f64 / n as f64).round() as usize))
            .collect(),
        frames_per_gloss: if glosses > 0 {
            frames as f64 / glosses as f64
        } else {
            0.0
        },
    }
}

/// Levenshtein distance between two token sequences (unit insert, delete and substitute costs).
pub fn edit_distance(a: &[String], b: &[String]) -> usize {
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, x) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            let sub = diag + usize::from(x != y);
            diag = row[j + 1];
            row[j + 1] = sub.min(row[j] + 1).min(diag + 1);
        }
    }
    row[b.len()]
}

/// The retrieval baseline: the frames of the training sample whose gloss sequence is nearest to
/// `glosses` by [`edit_distance`] (for fingerspelling: the nearest word by letters); ties go to the
/// earliest training sample. Empty if `train` is empty.
pub fn nearest_word_baseline(train: &[Sample], glosses: &[String]) -> Vec<Frame> {
    train
        .iter()
        .min_by_key(|s| edit_distance(&s.glosses, glosses))
        .map(|s| s.frames.clone())
        .unwrap_or_default()
}

/// DTW-MJE of `predict` on every sample of `split`, one score per sample in order.
///
/// `predict` receives only the gloss sequence. Errors if `split` is empty, if `predict` fails, or if a
/// score is not finite (empty prediction, NaN output, a sample with no observed frame), naming the
/// sample.
pub fn evaluate_split_scores(
    split: &[Sample],
    predict: &mut dyn FnMut(&[String]) -> anyhow::Result<Vec<Frame>>,
) -> anyhow::Result<Vec<f32>> {
    ensure!(!split.is_empty(), "the split has no samples to evaluate");
    let bar = ProgressBar::new(split.len() as u64).with_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} samples, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("DTW-MJE");
    let mut scores = Vec::with_capacity(split.len());
    for s in split {
        let pred = predict(&s.glosses).with_context(|| format!("predicting sample {:?}", s.id))?;
        let score = dtw_mje(&pred, &s.frames, &s.confidence);
        if !score.is_finite() {
            bail!(
                "sample {:?}: DTW-MJE is not finite ({} predicted frames, {} truth frames); \
                 expected a non-empty, finite prediction and at least one observed truth frame",
                s.id,
                pred.len(),
                s.frames.len()
            );
        }
        scores.push(score);
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(scores)
}

/// Mean DTW-MJE of `predict` over `split` (see [`evaluate_split_scores`]): the hook through which a
/// checkpoint's inference is evaluated beside the baselines.
pub fn evaluate_split(
    split: &[Sample],
    predict: &mut dyn FnMut(&[String]) -> anyhow::Result<Vec<Frame>>,
) -> anyhow::Result<f32> {
    let scores = evaluate_split_scores(split, predict)?;
    let sum: f64 = scores.iter().map(|&x| f64::from(x)).sum();
    Ok((sum / scores.len() as f64) as f32)
}

/// Which split to score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Split {
    /// Development words (model selection).
    Dev,
    /// Held-out test words, never trained on.
    Test,
}

impl Split {
    /// Its name in `manifest.json`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Dev => "dev",
            Split::Test => "test",
        }
    }

    /// Its samples in `data`.
    pub fn of(self, data: &Dataset) -> &[Sample] {
        match self {
            Split::Dev => &data.dev,
            Split::Test => &data.test,
        }
    }

    fn of_mut(self, data: &mut Dataset) -> &mut Vec<Sample> {
        match self {
            Split::Dev => &mut data.dev,
            Split::Test => &mut data.test,
        }
    }
}

/// Arguments of `host-tools eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Data set directory (manifest.json and {train,dev,test}/*.pose, as written by `data build`).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Split to score; the baselines are always fitted on the training split.
    #[arg(long, value_enum, default_value = "test")]
    pub split: Split,
    /// Also score this float checkpoint (a `host-tools train` output directory), decoded honestly:
    /// from its rest frame, stopping on its own counter (never the sample's length or first frame).
    #[arg(long, value_name = "DIR")]
    pub checkpoint: Option<PathBuf>,
    /// Frame limit for checkpoint decoding when the counter never ends a sequence (1..=1000:
    /// memory grows with every frame).
    #[arg(long, default_value_t = 400, value_parser = crate::infer::frames_arg)]
    pub max_frames: usize,
    /// Counter value (progress 0→1) that ends a decoded sequence (a finite number).
    #[arg(long, default_value_t = 0.97, value_parser = crate::infer::finite_arg)]
    pub stop_at: f32,
    /// Print the results as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// In a corpus of several languages, score only this one (each language is scored on its
    /// own words, with baselines fitted on its own training words).
    #[arg(long)]
    pub language: Option<String>,
}

/// One row of the results table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Signed language of the scored words ("" for a corpus of one language).
    pub language: String,
    /// Method name.
    pub method: String,
    /// Mean DTW-MJE, shoulder widths.
    pub dtw_mje: f32,
    /// Samples scored.
    pub n: usize,
}

/// Scores both baselines, fitted on `data.train`, on the chosen split.
pub fn baseline_rows(data: &Dataset, split: Split) -> anyhow::Result<Vec<Row>> {
    ensure!(
        !data.train.is_empty(),
        "the training split is empty: no baseline can be fitted"
    );
    let samples = split.of(data);
    let mean = mean_pose_baseline(&data.train);
    let mean_score =
        evaluate_split(samples, &mut |g| Ok(mean.predict(g))).context("mean-pose baseline")?;
    let near_score = evaluate_split(samples, &mut |g| Ok(nearest_word_baseline(&data.train, g)))
        .context("nearest-word baseline")?;
    Ok(vec![
        Row {
            language: String::new(),
            method: "mean pose".into(),
            dtw_mje: mean_score,
            n: samples.len(),
        },
        Row {
            language: String::new(),
            method: "nearest training word".into(),
            dtw_mje: near_score,
            n: samples.len(),
        },
    ])
}

/// The language of a sample: its leading language token (`<ase>` → `ase`), if any.
pub fn language_of(sample: &Sample) -> Option<&str> {
    crate::spell::token_language(sample.glosses.first()?)
}

/// The corpus by language (training, dev and test samples of each language token), or the whole
/// corpus under "" when it has no language tokens. Moves the samples: a corpus of all languages
/// is hundreds of MB of frames.
pub fn by_language(data: Dataset) -> BTreeMap<String, Dataset> {
    let mut out: BTreeMap<String, Dataset> = BTreeMap::new();
    let fps = data.fps;
    for (k, samples) in [data.train, data.dev, data.test].into_iter().enumerate() {
        for s in samples {
            let d = out
                .entry(language_of(&s).unwrap_or("").to_string())
                .or_insert_with(|| Dataset {
                    fps,
                    ..Dataset::default()
                });
            [&mut d.train, &mut d.dev, &mut d.test][k].push(s);
        }
    }
    out
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let data = Dataset::load(&args.data)?;
    let fps = data.fps;
    let mut groups = by_language(data);
    if let Some(l) = &args.language {
        let names: Vec<String> = groups.keys().filter(|k| !k.is_empty()).cloned().collect();
        groups.retain(|k, _| k == l);
        ensure!(
            !groups.is_empty(),
            "--language {l}: {} has {}",
            args.data.display(),
            if names.is_empty() {
                "no language tokens (one language)".to_string()
            } else {
                format!("the languages {}", names.join(", "))
            }
        );
    }
    let model = match &args.checkpoint {
        Some(dir) => {
            let (model, _, meta) =
                crate::model::checkpoint::load(dir, "model.safetensors", &candle_core::Device::Cpu)
                    .with_context(|| format!("loading checkpoint {}", dir.display()))?;
            if let Some(w) = crate::model::checkpoint::fps_mismatch(&meta, dir, fps) {
                eprintln!("{w}");
            }
            Some((dir, model))
        }
        None => None,
    };
    if let Some((dir, model)) = &model {
        let known: std::collections::HashSet<&str> =
            model.vocab.iter().map(String::as_str).collect();
        for sub in groups.values_mut() {
            let samples = args.split.of_mut(sub);
            // A letter no training word has cannot be signed by any model trained on them; such
            // words are left out of every row alike, and named.
            samples.retain(|s| {
                let ok = s.glosses.iter().all(|g| known.contains(g.as_str()));
                if !ok {
                    eprintln!(
                        "{}: left out {:?}: it has a gloss {} never saw in training",
                        args.data.display(),
                        s.id,
                        dir.display()
                    );
                }
                ok
            });
        }
    }
    let mut rows = Vec::new();
    for (language, sub) in &groups {
        let context = || {
            let of = if language.is_empty() {
                String::new()
            } else {
                format!(" ({language})")
            };
            format!("evaluating {}{of}", args.data.display())
        };
        let mut group = baseline_rows(sub, args.split).with_context(context)?;
        if let Some((dir, model)) = &model {
            group.push(
                checkpoint_row(sub, args.split, dir, model, args.max_frames, args.stop_at)
                    .with_context(context)?,
            );
        }
        rows.extend(group.into_iter().map(|r| Row {
            language: language.clone(),
            ..r
        }));
    }
    let split = args.split.name();
    if args.json {
        let results: Vec<_> = rows
            .iter()
            .map(|r| {
                let mut v =
                    serde_json::json!({ "method": r.method, "dtw_mje": r.dtw_mje, "n": r.n });
                if !r.language.is_empty() {
                    v["language"] = r.language.clone().into();
                }
                v
            })
            .collect();
        let out = serde_json::json!({
            "data": args.data.display().to_string(),
            "split": split,
            "unit": "shoulder widths",
            "results": results,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("split {split} of {}", args.data.display());
        let multi = rows.iter().any(|r| !r.language.is_empty());
        if multi {
            println!(
                "{:<9}{:<32} {:>10} {:>6}",
                "language", "method", "DTW-MJE", "n"
            );
        } else {
            println!("{:<32} {:>10} {:>6}", "method", "DTW-MJE", "n");
        }
        for r in &rows {
            if multi {
                print!("{:<9}", r.language);
            }
            println!("{:<32} {:>10.4} {:>6}", r.method, r.dtw_mje, r.n);
        }
    }
    Ok(())
}

/// Scores a float checkpoint with honest decoding ([`crate::infer::decode`]).
fn checkpoint_row(
    data: &Dataset,
    split: Split,
    dir: &Path,
    model: &crate::model::Stgt,
    max_frames: usize,
    stop_at: f32,
) -> anyhow::Result<Row> {
    let samples = split.of(data);
    let score = evaluate_split(samples, &mut |g| {
        Ok(crate::infer::decode(model, g, max_frames, stop_at)?.0)
    })
    .with_context(|| format!("checkpoint {}", dir.display()))?;
    let variant = serde_json::to_value(model.config.variant)?;
    Ok(Row {
        language: String::new(),
        method: format!("float checkpoint ({})", variant.as_str().unwrap_or("?")),
        dtw_mje: score,
        n: samples.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f32 = 1e-5;

    /// A frame whose joint k sits at (k·0.1 + t, sin k, t²·0.01), distinct per frame t.
    fn frame(t: f32) -> Frame {
        let mut f = [[0.0; 3]; JOINTS];
        for (k, j) in f.iter_mut().enumerate() {
            *j = [k as f32 * 0.1 + t, (k as f32).sin(), t * t * 0.01];
        }
        f
    }

    fn seq(n: usize) -> Vec<Frame> {
        (0..n).map(|t| frame(t as f32)).collect()
    }

    fn all_conf(n: usize) -> Vec<[f32; JOINTS]> {
        vec![[1.0; JOINTS]; n]
    }

    /// A one-joint-observed frame at x = v (others masked in truth).
    fn scalar(v: f32) -> Frame {
        let mut f = [[0.0; 3]; JOINTS];
        f[0][0] = v;
        f
    }

    fn only_joint0(n: usize) -> Vec<[f32; JOINTS]> {
        let mut c = [0.0; JOINTS];
        c[0] = 1.0;
        vec![c; n]
    }

    fn sample(id: &str, glosses: &str, frames: Vec<Frame>) -> Sample {
        let n = frames.len();
        Sample {
            id: id.into(),
            glosses: glosses.split(' ').map(String::from).collect(),
            frames,
            confidence: all_conf(n),
        }
    }

    fn g(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    #[test]
    fn identical_is_zero() {
        let s = seq(7);
        assert_eq!(dtw_mje(&s, &s, &all_conf(7)), 0.0);
    }

    #[test]
    fn time_stretched_copy_is_zero() {
        let s = seq(6);
        let stretched: Vec<Frame> = s.iter().flat_map(|&f| [f, f]).collect();
        assert_eq!(dtw_mje(&stretched, &s, &all_conf(6)), 0.0);
        assert_eq!(dtw_mje(&s, &stretched, &all_conf(12)), 0.0);
    }

    #[test]
    fn constant_offset_of_one_is_one() {
        let s = seq(5);
        let shifted: Vec<Frame> = s
            .iter()
            .map(|f| f.map(|[x, y, z]| [x, y + 1.0, z]))
            .collect();
        let e = dtw_mje(&shifted, &s, &all_conf(5));
        assert!((e - 1.0).abs() < TOL, "{e}");
        // A 3-4-5 offset is 0.5 shoulder widths, whatever the warping.
        let off: Vec<Frame> = s
            .iter()
            .map(|f| f.map(|[x, y, z]| [x + 0.3, y + 0.4, z]))
            .collect();
        let e = dtw_mje(&off, &s, &all_conf(5));
        assert!((e - 0.5).abs() < TOL, "{e}");
    }

    #[test]
    fn masked_joint_is_ignored() {
        let s = seq(4);
        let mut bad = s.clone();
        for f in &mut bad {
            f[9] = [100.0, -100.0, 5.0];
        }
        let mut conf = all_conf(4);
        for c in &mut conf {
            c[9] = 0.0;
        }
        assert_eq!(dtw_mje(&bad, &s, &conf), 0.0);
        // Unmasked, the same joint dominates.
        assert!(dtw_mje(&bad, &s, &all_conf(4)) > 1.0);
    }

    #[test]
    fn hand_computed_alignment() {
        // pred x = 0, 1, 2; truth x = 0, 2 (one joint observed). Costs |pᵢ − tⱼ|:
        //   [[0, 2], [1, 1], [2, 0]]. Best paths (0,0)(1,0)(2,1) or (0,0)(1,1)(2,1): total 1 over 3 cells.
        let pred = [scalar(0.0), scalar(1.0), scalar(2.0)];
        let truth = [scalar(0.0), scalar(2.0)];
        let e = dtw_mje(&pred, &truth, &only_joint0(2));
        assert!((e - 1.0 / 3.0).abs() < TOL, "{e}");
        // A single prediction frame against truth 0, 2: both cells on the path, (0 + 2)/2.
        let e = dtw_mje(&[scalar(0.0)], &truth, &only_joint0(2));
        assert!((e - 1.0).abs() < TOL, "{e}");
    }

    #[test]
    fn unobserved_truth_frames_are_dropped() {
        let truth = [scalar(0.0), scalar(50.0), scalar(2.0)];
        let mut conf = only_joint0(3);
        conf[1] = [0.0; JOINTS];
        let pred = [scalar(0.0), scalar(2.0)];
        assert_eq!(dtw_mje(&pred, &truth, &conf), 0.0);
    }

    #[test]
    fn undefined_cases_are_nan() {
        let s = seq(3);
        assert!(dtw_mje(&[], &s, &all_conf(3)).is_nan());
        assert!(dtw_mje(&s, &[], &[]).is_nan());
        assert!(dtw_mje(&s, &s, &[[0.0; JOINTS]; 3]).is_nan());
        let mut nan = s.clone();
        nan[1][0][0] = f32::NAN;
        assert!(dtw_mje(&nan, &s, &all_conf(3)).is_nan());
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance(&g("B E R L I N"), &g("B E R L I N")), 0);
        assert_eq!(edit_distance(&g("B O N N"), &g("B E R N")), 2);
        assert_eq!(edit_distance(&g("K I E L"), &g("K O E L N")), 2);
        assert_eq!(edit_distance(&[], &g("U L M")), 3);
    }

    #[test]
    fn mean_pose_uses_training_only_and_gloss_counts() {
        let mut a = sample("AB", "A B", vec![scalar(1.0); 4]);
        a.confidence[0][0] = 0.0; // one masked frame: mean of x over the 3 observed ones of a...
        let b = sample("CD", "C D", vec![scalar(3.0); 6]);
        let c = sample("EFG", "E F G", vec![scalar(5.0); 9]);
        let m = mean_pose_baseline(&[a, b, c]);
        // ...and all of b and c: (3·1 + 6·3 + 9·5) / 18.
        assert!(
            (m.frame[0][0] - 66.0 / 18.0).abs() < TOL,
            "{}",
            m.frame[0][0]
        );
        assert_eq!(m.length(2), 5); // mean of 4 and 6
        assert_eq!(m.length(3), 9);
        // Unseen count: 19 frames / 7 glosses per gloss, times 5 glosses = 13.57 → 14.
        assert_eq!(m.length(5), 14);
        assert_eq!(m.predict(&g("X Y")).len(), 5);
        assert!(m.predict(&g("X Y")).iter().all(|f| *f == m.frame));
        assert_eq!(mean_pose_baseline(&[]).length(4), 1);
    }

    #[test]
    fn nearest_word_retrieves_by_letters() {
        let train = [
            sample("BONN", "B O N N", vec![scalar(1.0); 3]),
            sample("BERLIN", "B E R L I N", vec![scalar(2.0); 5]),
            sample("BREMEN", "B R E M E N", vec![scalar(3.0); 4]),
        ];
        let got = nearest_word_baseline(&train, &g("B E R L I N E R"));
        assert_eq!(got, vec![scalar(2.0); 5]);
        // BONN is one substitution away, the others at least three.
        assert_eq!(
            nearest_word_baseline(&train, &g("B O R N")),
            vec![scalar(1.0); 3]
        );
        assert!(nearest_word_baseline(&[], &g("A")).is_empty());
    }

    #[test]
    fn evaluate_split_means_and_names_bad_samples() {
        let split = [
            sample("X", "A", vec![scalar(0.0), scalar(1.0)]),
            sample("Y", "B", vec![scalar(2.0)]),
        ];
        let mut zero = |_: &[String]| Ok(vec![scalar(0.0)]);
        // Every joint is observed and only joint 0 differs, so a frame cost is |Δx| / 50.
        // X: path (0,0), (0,1) with |Δx| 0 and 1 → 0.5/50; Y: 2/50; mean 1.25/50.
        let e = evaluate_split(&split, &mut zero).unwrap();
        assert!((e - 1.25 / 50.0).abs() < TOL, "{e}");
        let mut empty = |_: &[String]| Ok(Vec::new());
        let err = evaluate_split(&split, &mut empty).unwrap_err().to_string();
        assert!(err.contains("\"X\""), "{err}");
        assert!(evaluate_split(&[], &mut zero).is_err());
    }

    #[test]
    fn a_corpus_of_several_languages_is_scored_per_language() {
        let data = Dataset {
            fps: 25.0,
            train: vec![
                sample("ase:AB", "<ase> ase:A ase:B", vec![scalar(1.0); 4]),
                sample("gsg:AB", "<gsg> gsg:A gsg:B", vec![scalar(3.0); 4]),
            ],
            dev: vec![],
            test: vec![
                sample("ase:BA", "<ase> ase:B ase:A", vec![scalar(1.0); 4]),
                sample("gsg:BA", "<gsg> gsg:B gsg:A", vec![scalar(3.0); 4]),
            ],
        };
        let groups = by_language(data);
        assert_eq!(groups.keys().collect::<Vec<_>>(), ["ase", "gsg"]);
        for (lang, sub) in &groups {
            assert_eq!((sub.train.len(), sub.test.len()), (1, 1));
            // Fitted on its own language only, the mean pose is that language's pose: exact.
            let rows = baseline_rows(sub, Split::Test).unwrap();
            assert_eq!(rows[0].dtw_mje, 0.0, "{lang}: {rows:?}");
        }
        let one = Dataset {
            fps: 25.0,
            train: vec![sample("AB", "A B", vec![scalar(1.0); 4])],
            dev: vec![],
            test: vec![],
        };
        assert_eq!(language_of(&one.train[0]), None);
        assert_eq!(by_language(one).keys().collect::<Vec<_>>(), [""]);
    }

    #[test]
    fn baselines_on_an_in_memory_dataset() {
        let data = Dataset {
            fps: 25.0,
            train: vec![
                sample("AB", "A B", vec![scalar(1.0); 4]),
                sample("CD", "C D", vec![scalar(3.0); 4]),
            ],
            dev: vec![],
            test: vec![sample("AD", "A D", vec![scalar(1.0); 4])],
        };
        let rows = baseline_rows(&data, Split::Test).unwrap();
        // Mean pose: x = 2 for 4 frames vs x = 1: |Δx| = 1 on one of 50 joints.
        assert_eq!(rows[0].method, "mean pose");
        assert!((rows[0].dtw_mje - 1.0 / 50.0).abs() < TOL, "{rows:?}");
        // Nearest word: "A B" and "C D" are both 1 edit away; the first ("AB", x = 1) is exact.
        assert_eq!(rows[1].dtw_mje, 0.0);
        assert_eq!(rows[1].n, 1);
        assert!(baseline_rows(&data, Split::Dev).is_err());
    }
}
