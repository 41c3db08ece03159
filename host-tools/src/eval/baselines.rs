//! The baselines every model row is read against: the mean pose and the nearest training word
//! (the floors), and clip stitching (the real clips, what a system without a model shows).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail, ensure};
use stgt_core::graph::JOINTS;

use super::{Frame, Prediction, Row, Split, score_method};
use crate::backtranslate::{Recogniser, metrics::edit_distance};
use crate::data::build::{self, Letter};
use crate::data::lexicon::Lexicon;
use crate::dataset::{Dataset, Sample};
use crate::spell;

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
pub(crate) fn clip_stitching(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::tests::{TOL, g, sample, scalar};
    use crate::eval::{by_language, language_of};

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
}
