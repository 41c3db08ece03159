//! `host-tools eval`: predictions scored against held-out recordings, beside references and
//! baselines.
//!
//! Every row is one method on the same words: DTW-MJE, the length error in frames and, with
//! `--backtranslate`, what a letter recogniser ([`crate::backtranslate`]) reads from the output
//! (letter error rate, BLEU-1..4, ROUGE-L). The rows:
//!
//! - **ground truth**: the recordings themselves (DTW-MJE 0 by definition), the recogniser's ceiling;
//! - **clip stitching**: the real letter clips joined with the corpus's cross-fade, no jitter
//!   ([`ClipStitching`]), what a spoken-to-signed system shows instead of a model;
//! - **mean pose** and **nearest training word**: the floors;
//! - every float checkpoint and int8 model file given, each decoded honestly.
//!
//! Contract: nothing but the ground-truth row sees a test sample's frames before scoring it. The
//! baselines are fitted on the training split only and predict from the gloss sequence alone (the
//! mean-pose length comes from the number of glosses, never from the test sample); models decode
//! from their rest frame to their own counter stop; a method plugs in through [`score_method`].
//! The recogniser is refused for a split that holds a word it was trained on.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail, ensure};
use indicatif::{ProgressBar, ProgressStyle};
use stgt_core::graph::JOINTS;
use stgt_weights::model::ModelView;

use crate::backtranslate::{self, Recogniser, Scores, metrics::edit_distance};
use crate::data::build::{self, Letter};
use crate::data::lexicon::Lexicon;
use crate::dataset::{Dataset, Sample};
use crate::spell;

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

/// The retrieval baseline's choice: the training sample whose gloss sequence is nearest to
/// `glosses` by edit distance (for fingerspelling: the nearest word by letters); ties go to the
/// earliest training sample. `None` if `train` is empty.
pub fn nearest_word<'a>(train: &'a [Sample], glosses: &[String]) -> Option<&'a Sample> {
    train
        .iter()
        .min_by_key(|s| edit_distance(&s.glosses, glosses))
}

/// The retrieval baseline: the frames of [`nearest_word`]; empty if `train` is empty.
pub fn nearest_word_baseline(train: &[Sample], glosses: &[String]) -> Vec<Frame> {
    nearest_word(train, glosses)
        .map(|s| s.frames.clone())
        .unwrap_or_default()
}

/// What a method made for one word.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Prediction {
    /// The frames.
    pub frames: Vec<Frame>,
    /// Per frame and joint, 0 where the joint is unknown (in recordings and clips, and the joints a
    /// model never saw in training); `None` when every joint is known (the mean pose). Only the
    /// recogniser reads it.
    pub confidence: Option<Vec<[f32; JOINTS]>>,
}

impl Prediction {
    /// A prediction in which every joint is known.
    pub fn known(frames: Vec<Frame>) -> Prediction {
        Prediction {
            frames,
            confidence: None,
        }
    }

    /// A recording played back as the prediction, its unknown joints unknown.
    pub fn recorded(s: &Sample) -> Prediction {
        Prediction {
            frames: s.frames.clone(),
            confidence: Some(s.confidence.clone()),
        }
    }
}

/// The scores of one method on one split.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Signed language of the scored words ("" for a corpus of one language).
    pub language: String,
    /// Method name.
    pub method: String,
    /// Mean DTW-MJE, shoulder widths.
    pub dtw_mje: f32,
    /// Mean absolute difference of the predicted and the true number of frames (for a model: where
    /// its own counter stopped it).
    pub length_error: f64,
    /// Samples scored.
    pub n: usize,
    /// The recogniser's reading of the predictions against the words' letters (`--backtranslate`).
    pub backtranslation: Option<Reading>,
}

/// What the recogniser read from one method's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// Its scores against the words' letters.
    pub scores: Scores,
    /// Per sample in split order: its id and the letters read.
    pub hypotheses: Vec<(String, Vec<String>)>,
}

/// Scores `produce`'s output on every sample of `split`: DTW-MJE, length error and, with a
/// recogniser, the back-translation scores. Errors if `split` is empty, if `produce` fails, or if
/// a DTW-MJE is not finite (empty prediction, NaN output, a sample with no observed frame), naming
/// the sample.
fn score_samples(
    split: &[Sample],
    judge: Option<&Recogniser>,
    method: &str,
    produce: &mut dyn FnMut(&Sample) -> anyhow::Result<Prediction>,
) -> anyhow::Result<Row> {
    ensure!(!split.is_empty(), "the split has no samples to evaluate");
    let bar = ProgressBar::new(split.len() as u64).with_style(
        ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} samples, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(method.to_string());
    let (mut dtw, mut length) = (0f64, 0f64);
    let (mut hyps, mut refs) = (Vec::new(), Vec::new());
    for s in split {
        let pred = produce(s).with_context(|| format!("predicting sample {:?}", s.id))?;
        let score = dtw_mje(&pred.frames, &s.frames, &s.confidence);
        if !score.is_finite() {
            bail!(
                "sample {:?}: DTW-MJE is not finite ({} predicted frames, {} truth frames); \
                 expected a non-empty, finite prediction and at least one observed truth frame",
                s.id,
                pred.frames.len(),
                s.frames.len()
            );
        }
        dtw += f64::from(score);
        length += pred.frames.len().abs_diff(s.frames.len()) as f64;
        if let Some(r) = judge {
            hyps.push(
                r.read(&pred.frames, pred.confidence.as_deref())
                    .with_context(|| format!("reading sample {:?} back", s.id))?,
            );
            refs.push(s.glosses.clone());
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n = split.len();
    let backtranslation = match judge {
        Some(_) => Some(Reading {
            scores: backtranslate::metrics::scores(&hyps, &refs)?,
            hypotheses: split.iter().map(|s| s.id.clone()).zip(hyps).collect(),
        }),
        None => None,
    };
    Ok(Row {
        language: String::new(),
        method: method.to_string(),
        dtw_mje: (dtw / n as f64) as f32,
        length_error: length / n as f64,
        n,
        backtranslation,
    })
}

/// Scores a method that sees only each word's gloss sequence ([`score_samples`]): every baseline
/// and model row.
pub fn score_method(
    split: &[Sample],
    judge: Option<&Recogniser>,
    method: &str,
    predict: &mut dyn FnMut(&[String]) -> anyhow::Result<Prediction>,
) -> anyhow::Result<Row> {
    score_samples(split, judge, method, &mut |s| predict(&s.glosses))
}

/// The recordings scored as if predicted: DTW-MJE and length error 0 by definition, and the
/// recogniser's reading of the real thing, the ceiling of every other row.
pub fn ground_truth_row(split: &[Sample], judge: Option<&Recogniser>) -> anyhow::Result<Row> {
    score_samples(split, judge, "ground truth", &mut |s| {
        Ok(Prediction::recorded(s))
    })
}

/// Mean DTW-MJE of `predict` over `split` (see [`score_method`]).
pub fn evaluate_split(
    split: &[Sample],
    predict: &mut dyn FnMut(&[String]) -> anyhow::Result<Vec<Frame>>,
) -> anyhow::Result<f32> {
    Ok(score_method(split, None, "DTW-MJE", &mut |g| {
        Ok(Prediction::known(predict(g)?))
    })?
    .dtw_mje)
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
#[command(
    after_help = "Rows: ground truth (the recordings: the recogniser's ceiling), clip \
stitching (the real letter clips with the corpus's cross-fade, no jitter), mean pose and nearest \
training word (fitted on the training split), then each --checkpoint and --model. Columns: \
DTW-MJE in shoulder widths, len err = mean |predicted - true| frames, and with --backtranslate \
the letter error rate, corpus BLEU-1..4 and ROUGE-L of what the recogniser reads."
)]
pub struct Args {
    /// Data set directory (manifest.json and {train,dev,test}/*.pose, as written by `data build`).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Split to score; the baselines are always fitted on the training split.
    #[arg(long, value_enum, default_value = "test")]
    pub split: Split,
    /// Also score this float checkpoint (a `host-tools train` output directory), decoded honestly:
    /// from its rest frame, stopping on its own counter (never the sample's length or first
    /// frame). Repeatable; one row each.
    #[arg(long = "checkpoint", value_name = "DIR")]
    pub checkpoints: Vec<PathBuf>,
    /// Also score this int8 device model file (`convert-weights` output), decoded by the stgt-core
    /// decoder as a device runs it: from its rest frame to its own counter stop and frame limit
    /// (the file's; --max-frames and --stop-at do not apply). Repeatable; one row each.
    #[arg(long = "model", value_name = "FILE.stgt")]
    pub models: Vec<PathBuf>,
    /// Frame limit for checkpoint decoding when the counter never ends a sequence (1..=1000:
    /// memory grows with every frame).
    #[arg(long, default_value_t = 400, value_parser = crate::infer::frames_arg)]
    pub max_frames: usize,
    /// Counter value (progress 0→1) that ends a decoded checkpoint sequence (a finite number).
    #[arg(long, default_value_t = 0.97, value_parser = crate::infer::finite_arg)]
    pub stop_at: f32,
    /// Print the results as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// In a corpus of several languages, score only this one (each language is scored on its
    /// own words, with baselines fitted on its own training words).
    #[arg(long)]
    pub language: Option<String>,
    /// Also read every row's output back into letters with a letter recogniser and score the
    /// reading against the words' letters: letter error rate, BLEU-1..4, ROUGE-L. Refused for a
    /// split holding any word the recogniser was trained on, or a letter it does not read.
    #[arg(long)]
    pub backtranslate: bool,
    /// The recogniser of --backtranslate: a directory written by `python -m stgt_train.recognise
    /// train` (config.json, model.safetensors) [default: models/recogniser].
    #[arg(long, value_name = "DIR", requires = "backtranslate")]
    pub recogniser: Option<PathBuf>,
    /// The fingerspelling lexicon of the clip-stitching row (a folder holding data.csv)
    /// [default: the one the manifest's recipe names]. Without either, or when the recipe's is
    /// not on this machine, the row is left out with a note.
    #[arg(long, value_name = "DIR")]
    pub lexicon: Option<PathBuf>,
}

/// The recogniser of --backtranslate when none is named.
pub const DEFAULT_RECOGNISER: &str = "models/recogniser";

/// Scores both baselines, fitted on `data.train`, on the chosen split.
pub fn baseline_rows(
    data: &Dataset,
    split: Split,
    judge: Option<&Recogniser>,
) -> anyhow::Result<Vec<Row>> {
    ensure!(
        !data.train.is_empty(),
        "the training split is empty: no baseline can be fitted"
    );
    let samples = split.of(data);
    let mean = mean_pose_baseline(&data.train);
    let mean_row = score_method(samples, judge, "mean pose", &mut |g| {
        Ok(Prediction::known(mean.predict(g)))
    })
    .context("mean-pose baseline")?;
    let near_row = score_method(samples, judge, "nearest training word", &mut |g| {
        Ok(nearest_word(&data.train, g)
            .map(Prediction::recorded)
            .unwrap_or_default())
    })
    .context("nearest-word baseline")?;
    Ok(vec![mean_row, near_row])
}

/// The language of a sample: its leading language token (`<ase>` → `ase`), if any.
pub fn language_of(sample: &Sample) -> Option<&str> {
    spell::token_language(sample.glosses.first()?)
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

/// The clip-stitching reference: each word's real letter clips, resampled to the corpus's frame
/// rate at real speed and joined with the corpus's cross-fade ([`crate::data::build::stitch`]),
/// with no jitter: what a spoken-to-signed system shows instead of a model. It reads only the
/// gloss sequence. On a corpus built without jitter it reproduces the recordings exactly.
#[derive(Debug)]
pub struct ClipStitching {
    lexicons: BTreeMap<String, Lexicon>,
    /// Per language, gloss → the lexicon's letter name (`Ä` → `ä`).
    letters: BTreeMap<String, HashMap<String, String>>,
    /// The language of a corpus without language tokens.
    single: Option<String>,
    fps: f32,
    blend: usize,
    clips: HashMap<(String, String), Letter>,
}

impl ClipStitching {
    /// Reads the lexicon at `dir`; `languages` are the corpus's (a corpus of one has no language
    /// tokens), `fps` its frame rate and `blend` its cross-fade in frames.
    pub fn open(
        dir: &Path,
        languages: &[String],
        fps: f32,
        blend: usize,
    ) -> anyhow::Result<ClipStitching> {
        ensure!(
            fps > 0.0 && fps.is_finite(),
            "clip stitching at {fps} fps: expected a positive frame rate"
        );
        let all = Lexicon::open_all(dir)?;
        let mut lexicons = BTreeMap::new();
        let mut letters = BTreeMap::new();
        for l in languages {
            let lex = all.get(l).with_context(|| {
                format!(
                    "{} has no clips for signed language {l:?}",
                    dir.join("data.csv").display()
                )
            })?;
            letters.insert(
                l.clone(),
                lex.clips
                    .keys()
                    .map(|k| (spell::gloss(k), k.clone()))
                    .collect(),
            );
            lexicons.insert(l.clone(), lex.clone());
        }
        ensure!(
            !lexicons.is_empty(),
            "clip stitching: the corpus names no language"
        );
        Ok(ClipStitching {
            single: (languages.len() == 1).then(|| languages[0].clone()),
            lexicons,
            letters,
            fps,
            blend,
            clips: HashMap::new(),
        })
    }

    /// The stitched word of a gloss sequence (letters, or a language token and qualified
    /// letters), with the clips' confidence.
    pub fn predict(&mut self, glosses: &[String]) -> anyhow::Result<Prediction> {
        let (language, letters) = match glosses.first().and_then(|g| spell::token_language(g)) {
            Some(l) => (l.to_string(), &glosses[1..]),
            None => (
                self.single
                    .clone()
                    .context("a word without a language token in a corpus of several languages")?,
                glosses,
            ),
        };
        let (Some(lex), Some(names)) = (self.lexicons.get(&language), self.letters.get(&language))
        else {
            bail!("no {language} lexicon for clip stitching");
        };
        let mut keys = Vec::with_capacity(letters.len());
        for g in letters {
            let name = names
                .get(spell::letter_name(g))
                .with_context(|| format!("the {language} lexicon has no clip for letter {g}"))?;
            let key = (language.clone(), name.clone());
            if !self.clips.contains_key(&key) {
                self.clips.insert(key.clone(), build::prepare(lex, name)?);
            }
            keys.push(key);
        }
        let timed: Vec<(&Letter, f32)> = keys.iter().map(|k| (&self.clips[k], 1.0)).collect();
        let (m, _) = build::stitch(&timed, self.fps, self.blend);
        Ok(Prediction {
            frames: m.frames,
            confidence: Some(m.conf),
        })
    }
}

/// The clip-stitching reference of the corpus at `data_dir` (its manifest's recipe: languages,
/// cross-fade, lexicon unless `lexicon` names one), or a note saying why there is none.
fn clip_stitching(
    data_dir: &Path,
    fps: f32,
    lexicon: Option<&Path>,
) -> anyhow::Result<Result<ClipStitching, String>> {
    let recipe = Dataset::manifest(data_dir)?.recipe;
    let recorded = recipe["lexicon"].as_str().map(PathBuf::from);
    let Some(dir) = lexicon.map(Path::to_path_buf).or(recorded) else {
        return Ok(Err(format!(
            "clip stitching left out: the recipe of {} names no lexicon (pass --lexicon DIR)",
            data_dir.display()
        )));
    };
    if lexicon.is_none() && !dir.join("data.csv").is_file() {
        return Ok(Err(format!(
            "clip stitching left out: {} (the lexicon the recipe of {} names) has no data.csv \
             (pass --lexicon DIR)",
            dir.display(),
            data_dir.display()
        )));
    }
    let languages: Vec<String> = match recipe["languages"].as_array() {
        Some(v) => v
            .iter()
            .filter_map(|l| l.as_str().map(String::from))
            .collect(),
        None => recipe["language"]
            .as_str()
            .map(String::from)
            .into_iter()
            .collect(),
    };
    let blend = match recipe["blend_frames"].as_u64() {
        Some(b) => b as usize,
        None => build::blend_frames(recipe["blend_seconds"].as_f64().unwrap_or(0.2) as f32, fps),
    };
    match ClipStitching::open(&dir, &languages, fps, blend) {
        Ok(s) => Ok(Ok(s)),
        Err(e) if lexicon.is_none() => Ok(Err(format!(
            "clip stitching left out: {e:#} (the lexicon the recipe of {} names; pass --lexicon DIR)",
            data_dir.display()
        ))),
        Err(e) => Err(e.context(format!("clip stitching from --lexicon {}", dir.display()))),
    }
}

/// What scores a model row.
struct Model<'a> {
    path: &'a Path,
    /// Its glosses: a word with any other is left out of every row.
    vocab: HashSet<String>,
    /// Per joint, 1 where training ever observed it. The model outputs the others at rest, and
    /// the recogniser takes them as unknown, as in the `.pose` files `infer` writes.
    observed: [f32; JOINTS],
    kind: Kind,
}

enum Kind {
    Float(Box<crate::model::Stgt>),
    /// The file's bytes (parsed again, once, to decode).
    Int8(Vec<u8>),
}

impl<'a> Model<'a> {
    fn float(dir: &'a Path, fps: f32) -> anyhow::Result<Model<'a>> {
        let (model, _, meta) =
            crate::model::checkpoint::load(dir, "model.safetensors", &candle_core::Device::Cpu)
                .with_context(|| format!("loading checkpoint {}", dir.display()))?;
        if let Some(w) = crate::model::checkpoint::fps_mismatch(&meta, dir, fps) {
            eprintln!("{w}");
        }
        let obs: Vec<f32> = model.buffers.joint_observed.to_vec1()?;
        Ok(Model {
            path: dir,
            vocab: model.vocab.iter().cloned().collect(),
            observed: std::array::from_fn(|j| obs.get(j).copied().unwrap_or(1.0)),
            kind: Kind::Float(Box::new(model)),
        })
    }

    fn int8(path: &'a Path, fps: f32) -> anyhow::Result<Model<'a>> {
        let bytes =
            std::fs::read(path).with_context(|| format!("reading model {}", path.display()))?;
        let (model_fps, vocab, observed) = {
            let v = view(&bytes).with_context(|| path.display().to_string())?;
            let vocab: HashSet<String> = v.vocab().iter().map(|g| g.to_string()).collect();
            let observed = crate::device::observed_joints(&v).map(f32::from);
            (v.config().fps, vocab, observed)
        };
        if model_fps != fps {
            eprintln!(
                "warning: {} decodes at {model_fps} fps, the data at {fps} fps: DTW-MJE and \
                 length error compare motions of different rates",
                path.display()
            );
        }
        Ok(Model {
            path,
            vocab,
            observed,
            kind: Kind::Int8(bytes),
        })
    }

    fn knows_all(&self, glosses: &[String]) -> bool {
        glosses.iter().all(|g| self.vocab.contains(g))
    }

    /// Its output, with the joints it never saw marked unknown.
    fn prediction(&self, frames: Vec<Frame>) -> Prediction {
        Prediction {
            confidence: Some(vec![self.observed; frames.len()]),
            frames,
        }
    }
}

/// The model file's view (checked once when it was read, so this cannot fail afterwards in practice).
fn view(bytes: &[u8]) -> anyhow::Result<ModelView<'_>> {
    ModelView::parse(bytes).map_err(|e| anyhow::anyhow!("not a valid model file: {e}"))
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Refuses a recogniser that would judge words it was trained on or letters it cannot read.
fn check_judge(judge: &Recogniser, split: &[Sample], split_name: &str) -> anyhow::Result<()> {
    let seen: Vec<&str> = split
        .iter()
        .filter(|s| judge.trained_on(&s.id))
        .map(|s| s.id.as_str())
        .collect();
    ensure!(
        seen.is_empty(),
        "the recogniser {} was trained on {} of the {split_name} words (e.g. {:?}): it cannot \
         judge them (use a recogniser trained on this corpus's training split only)",
        judge.dir().display(),
        seen.len(),
        seen.first().copied().unwrap_or("")
    );
    for s in split {
        if let Some(g) = s.glosses.iter().find(|g| !judge.vocab().contains(g)) {
            bail!(
                "the recogniser {} does not read {g:?} of word {:?} (it reads {})",
                judge.dir().display(),
                s.id,
                judge.vocab().join(" ")
            );
        }
    }
    Ok(())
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
    let mut models = Vec::new();
    for dir in &args.checkpoints {
        models.push(Model::float(dir, fps)?);
    }
    for path in &args.models {
        models.push(Model::int8(path, fps)?);
    }
    for sub in groups.values_mut() {
        // A letter no training word has cannot be signed by any model trained on them; such
        // words are left out of every row alike, and named.
        args.split.of_mut(sub).retain(|s| {
            let Some(m) = models.iter().find(|m| !m.knows_all(&s.glosses)) else {
                return true;
            };
            eprintln!(
                "{}: left out {:?}: it has a gloss {} never saw in training",
                args.data.display(),
                s.id,
                m.path.display()
            );
            false
        });
    }
    let judge = if args.backtranslate {
        let dir = args
            .recogniser
            .clone()
            .unwrap_or_else(|| PathBuf::from(DEFAULT_RECOGNISER));
        let r = Recogniser::open(&dir).context("--backtranslate")?;
        for sub in groups.values() {
            check_judge(&r, args.split.of(sub), args.split.name())?;
        }
        Some(r)
    } else {
        None
    };
    let mut stitching = match clip_stitching(&args.data, fps, args.lexicon.as_deref())? {
        Ok(s) => Some(s),
        Err(note) => {
            eprintln!("{note}");
            None
        }
    };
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
        let samples = args.split.of(sub);
        let judge = judge.as_ref();
        let mut group = vec![ground_truth_row(samples, judge).with_context(context)?];
        if let Some(st) = &mut stitching {
            group.push(
                score_method(samples, judge, "clip stitching", &mut |g| st.predict(g))
                    .with_context(context)?,
            );
        }
        group.extend(baseline_rows(sub, args.split, judge).with_context(context)?);
        for m in &models {
            group.push(
                model_row(samples, judge, m, args.max_frames, args.stop_at)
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
        let results: Vec<_> = rows.iter().map(row_json).collect();
        let mut out = serde_json::json!({
            "data": args.data.display().to_string(),
            "split": split,
            "unit": "shoulder widths",
            "length_unit": "frames",
            "results": results,
        });
        if let Some(r) = &judge {
            out["recogniser"] = r.dir().display().to_string().into();
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!("{}", table(&rows, split, &args.data));
    }
    Ok(())
}

/// One row as JSON: `method`, `dtw_mje`, `length_error`, `n`, and with back-translation the keys
/// of `python -m stgt_train.recognise score --json` (`ler`, `bleu1`..`bleu4`, `rouge_l`, and
/// `hypotheses`: each word's id → the letters read, joined).
fn row_json(r: &Row) -> serde_json::Value {
    let mut v = serde_json::json!({
        "method": r.method,
        "dtw_mje": r.dtw_mje,
        "length_error": r.length_error,
        "n": r.n,
    });
    if !r.language.is_empty() {
        v["language"] = r.language.clone().into();
    }
    if let Some(b) = &r.backtranslation {
        let s = &b.scores;
        v["ler"] = s.ler.into();
        for (n, x) in s.bleu.iter().enumerate() {
            v[format!("bleu{}", n + 1)] = (*x).into();
        }
        v["rouge_l"] = s.rouge_l.into();
        v["hypotheses"] = b
            .hypotheses
            .iter()
            .map(|(id, h)| (id.clone(), serde_json::Value::from(h.concat())))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    v
}

/// The results as a text table.
fn table(rows: &[Row], split: &str, data: &Path) -> String {
    use std::fmt::Write;
    let multi = rows.iter().any(|r| !r.language.is_empty());
    let bt = rows.iter().any(|r| r.backtranslation.is_some());
    let w = rows
        .iter()
        .map(|r| r.method.chars().count())
        .max()
        .unwrap_or(6)
        .max(6)
        + 2;
    let mut s = String::new();
    let _ = writeln!(s, "split {split} of {}", data.display());
    if multi {
        let _ = write!(s, "{:<9}", "language");
    }
    let _ = write!(s, "{:<w$} {:>8} {:>8}", "method", "DTW-MJE", "len err");
    if bt {
        let _ = write!(
            s,
            " {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}",
            "LER", "BLEU-1", "BLEU-2", "BLEU-3", "BLEU-4", "ROUGE-L"
        );
    }
    let _ = writeln!(s, " {:>5}", "n");
    for r in rows {
        if multi {
            let _ = write!(s, "{:<9}", r.language);
        }
        let _ = write!(
            s,
            "{:<w$} {:>8.4} {:>8.2}",
            r.method, r.dtw_mje, r.length_error
        );
        if let Some(Reading { scores: b, .. }) = &r.backtranslation {
            let _ = write!(
                s,
                " {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>7.3}",
                b.ler, b.bleu[0], b.bleu[1], b.bleu[2], b.bleu[3], b.rouge_l
            );
        }
        let _ = writeln!(s, " {:>5}", r.n);
    }
    if bt {
        let _ = writeln!(
            s,
            "DTW-MJE in shoulder widths; len err: mean |predicted − true| frames; LER, BLEU, \
             ROUGE-L of the recogniser's reading"
        );
    }
    s
}

/// Scores a float checkpoint (honest decoding, [`crate::infer::decode`]) or an int8 model file
/// (the stgt-core decoder, [`crate::sign::decode_int8`], to its own counter stop).
fn model_row(
    samples: &[Sample],
    judge: Option<&Recogniser>,
    model: &Model<'_>,
    max_frames: usize,
    stop_at: f32,
) -> anyhow::Result<Row> {
    let path = model.path;
    match &model.kind {
        Kind::Float(m) => {
            let variant = m.config.variant.name();
            let name = format!("float checkpoint ({}, {variant})", file_name(path));
            score_method(samples, judge, &name, &mut |g| {
                let frames = crate::infer::decode(m, g, max_frames, stop_at)?.0;
                Ok(model.prediction(frames))
            })
            .with_context(|| format!("checkpoint {}", path.display()))
        }
        Kind::Int8(bytes) => {
            let v = view(bytes)?;
            let name = format!(
                "int8 model ({}, {})",
                file_name(path),
                v.config().variant.name()
            );
            score_method(samples, judge, &name, &mut |g| {
                Ok(model.prediction(crate::sign::decode_int8(&v, g)?.0))
            })
            .with_context(|| format!("model {}", path.display()))
        }
    }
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
            let rows = baseline_rows(sub, Split::Test, None).unwrap();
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
        let rows = baseline_rows(&data, Split::Test, None).unwrap();
        // Mean pose: x = 2 for 4 frames vs x = 1: |Δx| = 1 on one of 50 joints.
        assert_eq!(rows[0].method, "mean pose");
        assert!((rows[0].dtw_mje - 1.0 / 50.0).abs() < TOL, "{rows:?}");
        // Nearest word: "A B" and "C D" are both 1 edit away; the first ("AB", x = 1) is exact.
        assert_eq!(rows[1].dtw_mje, 0.0);
        assert_eq!(rows[1].n, 1);
        assert!(baseline_rows(&data, Split::Dev, None).is_err());
    }

    #[test]
    fn length_error_and_the_ground_truth_row() {
        let split = [
            sample("X", "A", vec![scalar(0.0), scalar(1.0)]),
            sample("Y", "B", vec![scalar(2.0); 5]),
        ];
        // Three frames for each word: |3 − 2| and |3 − 5|, mean 1.5.
        let row = score_method(&split, None, "three", &mut |_| {
            Ok(Prediction::known(vec![scalar(0.0); 3]))
        })
        .unwrap();
        assert_eq!((row.length_error, row.n), (1.5, 2));
        assert_eq!(row.method, "three");
        assert!(row.backtranslation.is_none());
        let truth = ground_truth_row(&split, None).unwrap();
        assert_eq!((truth.dtw_mje, truth.length_error), (0.0, 0.0));
        assert_eq!(truth.method, "ground truth");
        // The nearest training word brings its own confidence (unknown joints stay unknown).
        let mut a = sample("AB", "A B", vec![scalar(1.0); 2]);
        a.confidence[1][3] = 0.0;
        let train = [a.clone(), sample("CD", "C D", vec![scalar(3.0); 2])];
        assert_eq!(nearest_word(&train, &g("A X")), Some(&a));
        assert_eq!(nearest_word(&[], &g("A")), None);
    }

    #[test]
    fn json_rows_carry_the_backtranslation_keys_only_when_scored() {
        let mut row = Row {
            language: String::new(),
            method: "m".into(),
            dtw_mje: 0.5,
            length_error: 2.0,
            n: 3,
            backtranslation: None,
        };
        let v = row_json(&row);
        assert_eq!(v["length_error"], 2.0);
        assert!(v.get("ler").is_none() && v.get("language").is_none());
        assert!(!table(std::slice::from_ref(&row), "test", Path::new("d")).contains("BLEU-4"));
        row.backtranslation = Some(Reading {
            scores: Scores {
                ler: 0.25,
                bleu: [0.9, 0.8, 0.7, 0.6],
                rouge_l: 0.75,
            },
            hypotheses: vec![("Ulm".into(), g("U L M")), ("Au".into(), vec![])],
        });
        row.language = "ase".into();
        let v = row_json(&row);
        assert_eq!(
            (v["ler"].as_f64(), v["bleu1"].as_f64(), v["bleu4"].as_f64()),
            (Some(0.25), Some(0.9), Some(0.6))
        );
        assert_eq!(
            (v["rouge_l"].as_f64(), &v["language"]),
            (Some(0.75), &serde_json::json!("ase"))
        );
        assert_eq!(v["hypotheses"], serde_json::json!({"Ulm": "ULM", "Au": ""}));
        let t = table(&[row], "test", Path::new("d"));
        let line = t.lines().nth(2).unwrap();
        assert!(line.starts_with("ase      m"), "{t}");
        assert!(
            line.contains(" 0.250  0.900  0.800  0.700  0.600   0.750     3"),
            "{t}"
        );
    }
}
