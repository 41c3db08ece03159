//! `host-tools sign`: text in, a signing avatar out — the product's main job, on the bundled
//! model and avatar, through the code a device runs.
//!
//! Each word is fingerspelled letter by letter and decoded on its own by the int8 decoder of
//! `stgt-core` (`Decoder`, over buffers sized by its `MemoryPlan`): the device model caps the
//! glosses and frames of one sequence, and a word is what a signer spells in one go. A word
//! longer than the model's gloss capacity is decoded in pieces of that many letters. Each piece
//! rises from the product's rest pose to its first letter and falls back after its last
//! (`rest::shape`), the idle hand of a one-handed alphabet waits at rest, and an alphabet recorded
//! with the other hand is mirrored (`crate::rest`); the words are joined by `--rest` seconds at
//! rest, and a clip starts and ends on the rest pose, so a loop meets itself. The clip is drawn
//! by `render::pipeline` — IK, skinning and the fixed-point raster of `stgt-core` — exactly as
//! `render` draws a `.pose`, so `--pose` + `render --panels avatar` give the same GIF.
//!
//! Letters the model does not know are one error naming them all and listing its alphabet,
//! before anything is decoded or written. Every output is written atomically.
//!
//! Timing options (applied to the decoded frames, in this order, before drawing):
//! - `--hold S`: each letter's clearest frame (the one where the hands move least within the
//!   letter) is held for `S` seconds. Deaf users asked for longer holds between fingerspelled
//!   letters (spoken-to-signed, fingerspelling pull request #42).
//! - `--speed X`: playback `X` times real speed, by resampling the joints (linear interpolation).
//! - `--fps F`: the output frame rate, resampled likewise from the model's.
//!
//! Frame count: with `N` decoded frames (rests included) at the model's `fps_m`, `L` letters
//! and `H = round(hold · fps_m)`, the output has `max(1, round((N + L·H) · F / (fps_m · X)))`
//! frames.

use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use stgt_core::decode::{Decoder, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;
use stgt_weights::avatar::AvatarView;
use stgt_weights::font::FontView;

use crate::pose::{Pose, layout};
use crate::render::{Clip, Lift, pipeline};
use crate::rest::{self, Side};
use crate::spell;

/// Letters per decoded piece with `--float` (the float model has no fixed capacity).
pub const FLOAT_MAX_GLOSSES: usize = 24;
/// Frames per piece at most with `--float`, as `infer`'s default.
pub const FLOAT_MAX_FRAMES: usize = 400;

/// Longest `--text` (characters): a station announcement is a few hundred; a 100 KB text took
/// minutes and hundreds of megabytes before it was refused.
pub const MAX_TEXT_CHARS: usize = 2000;
/// Most frames `sign` writes: 20 minutes at 25 fps, checked before any is made (`--speed` and
/// `--hold` multiply the decoded frames).
pub const MAX_OUTPUT_FRAMES: usize = 30_000;
/// The range of `--speed`: a tenth of the recorded speed to ten times it.
pub const SPEED_RANGE: std::ops::RangeInclusive<f32> = 0.1..=10.0;

/// One frame of 50 joints (image axes, shoulder widths: what the model and `.pose` files hold).
pub use stgt_core::graph::Frame as Joints;

/// The bundled int8 model, relative to the repository root ([`crate::input::bundled`]).
pub const DEFAULT_MODEL: &str = "models/default.stgt";
/// The bundled avatar, likewise.
pub const DEFAULT_AVATAR: &str = "assets/avatar.stga";

/// What `sign` makes and how (the command's flags, whose names the errors use).
#[derive(Debug, Clone)]
pub struct Options {
    /// The text to sign.
    pub text: String,
    /// The animation to write (GIF or animated PNG, by its name).
    pub out: Option<PathBuf>,
    /// Also write the signing avatar as a binary glTF.
    pub gltf: Option<PathBuf>,
    /// Level of detail of the avatar mesh (0 = full mesh).
    pub lod: usize,
    /// The int8 device model file.
    pub model: PathBuf,
    /// The avatar file.
    pub avatar: PathBuf,
    /// The signed language, for a model of several.
    pub language: Option<String>,
    /// Decode with this float checkpoint instead of the int8 model.
    pub float: Option<PathBuf>,
    /// Also write the 50-joint sequence as a `.pose`.
    pub pose: Option<PathBuf>,
    /// Also write every frame as `DIR/frame_0000.png`, ….
    pub png_dir: Option<PathBuf>,
    /// Playback speed ([`SPEED_RANGE`]).
    pub speed: f32,
    /// Seconds each letter's clearest frame is held.
    pub hold: f32,
    /// Seconds at rest between words.
    pub rest: f32,
    /// Sign with the left hand.
    pub left_handed: bool,
    /// Image size, (width, height).
    pub size: (usize, usize),
    /// Output frame rate.
    pub fps: f32,
    /// Draw the text under the avatar with this caption font (the letter being signed
    /// highlighted); `None`: no caption.
    pub caption: Option<PathBuf>,
}

/// A letter of the signed text and where it starts in the output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Letter {
    /// The gloss (an upper-case letter).
    pub letter: String,
    /// Index of its word in the text.
    pub word: usize,
    /// First output frame of the letter.
    pub frame: usize,
    /// Its start, seconds.
    pub seconds: f32,
}

/// What `sign` produced.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The text as given.
    pub text: String,
    /// The words signed, as glosses.
    pub words: Vec<String>,
    /// `int8` (the device decoder) or `float` (the candle checkpoint).
    pub decoder: &'static str,
    /// Output frames.
    pub frames: usize,
    /// Output frame rate.
    pub fps: f32,
    /// Duration, seconds.
    pub seconds: f32,
    /// Frames decoded by the model (rests included), at its own rate.
    pub decoded_frames: usize,
    /// The model's frame rate.
    pub model_fps: f32,
    /// Each letter and where it starts.
    pub letters: Vec<Letter>,
    /// The hand that signs: `right`, or `left` with `--left-handed`.
    pub hand: &'static str,
    /// Whether the decoded motion was mirrored to put it on that hand (the model signs the
    /// language with the other).
    pub mirrored: bool,
    /// Whether both hands sign (a two-handed alphabet); otherwise the other hand rests.
    pub two_handed: bool,
    /// Peak resident memory of this process so far, KiB (Linux; absent elsewhere).
    pub peak_rss_kib: Option<u64>,
}

/// A decoded sequence on the model's timeline: frames, and the frame each letter starts at.
#[derive(Debug, Clone, Default)]
pub struct Timeline {
    /// Frames at the model's rate.
    pub frames: Vec<Joints>,
    /// `(gloss, word index, first frame)` per letter.
    pub letters: Vec<(String, usize, usize)>,
}

/// Characters that break a word in two without a pause: hyphens, dashes and the slash
/// ("Berlin-Mitte" is spelled as two words).
pub const WORD_BREAKS: [char; 6] = ['-', '\u{2010}', '\u{2011}', '\u{2013}', '\u{2014}', '/'];
/// Punctuation that ends a phrase: the next word follows after [`PAUSE_RESTS`] rests instead of
/// one ("Gleis drei, Berlin").
pub const PAUSES: [char; 6] = [',', ';', ':', '.', '!', '?'];
/// Rests (each `--rest` long) between two words a [`PAUSES`] mark separates.
pub const PAUSE_RESTS: usize = 2;

/// A word of the text as glosses.
#[derive(Debug, Clone, PartialEq)]
pub struct Word {
    /// Its glosses ([`spell::glosses_for`]: for a model of several languages the language token
    /// leads).
    pub glosses: Vec<String>,
    /// A phrase ended before it (a [`PAUSES`] mark): a longer rest leads in.
    pub after_pause: bool,
    /// The characters of the text each letter is written with (counted from 0), in order.
    pub chars: Vec<Range<usize>>,
}

/// The words of `text` as glosses, split at white space and [`WORD_BREAKS`], with a pause after
/// each [`PAUSES`] mark; or one error naming every other character the model cannot sign.
pub fn words(text: &str, vocab: &[&str], language: Option<&str>) -> Result<Vec<Word>> {
    // Each word with whether a pause leads in and where it starts in the text (characters).
    let mut split: Vec<(String, bool, usize)> = Vec::new();
    let (mut current, mut pause, mut start) = (String::new(), false, 0);
    for (i, c) in text.chars().enumerate() {
        let ends = c.is_whitespace() || WORD_BREAKS.contains(&c) || PAUSES.contains(&c);
        if ends && !current.is_empty() {
            split.push((std::mem::take(&mut current), pause, start));
            pause = false;
        }
        if PAUSES.contains(&c) {
            // A mark before the first word pauses nothing.
            pause = !split.is_empty();
        } else if !ends {
            if current.is_empty() {
                start = i;
            }
            current.push(c);
        }
    }
    if !current.is_empty() {
        split.push((current, pause, start));
    }
    if split.is_empty() {
        bail!(
            "--text {}: nothing to sign (no letters)",
            spell::excerpt(text)
        );
    }
    // The whole text first, so that one error names every character of every word.
    let all: Vec<&str> = split.iter().map(|(w, _, _)| w.as_str()).collect();
    spell::glosses_for(&all.join(" "), vocab, language)?;
    split
        .iter()
        .map(|(w, after_pause, start)| {
            let (glosses, at) = spell::glosses_at(w, vocab, language)?;
            let end = start + w.chars().count();
            let chars = at
                .iter()
                .enumerate()
                .map(|(k, &a)| start + a..at.get(k + 1).map_or(end, |&b| start + b))
                .collect();
            Ok(Word {
                glosses,
                after_pause: *after_pause,
                chars,
            })
        })
        .collect()
}

/// For every frame of `line` (at the output's rate), the characters of the text its letter is
/// written with: a letter from its first frame to the next letter's (a word's last letter stays
/// lit while the hands rest before the next word).
pub fn highlights(line: &Timeline, words: &[Word]) -> Vec<Range<usize>> {
    let mut lit = vec![0..0; line.frames.len()];
    let mut letter_of_word = vec![0usize; words.len()];
    for (k, (_, w, start)) in line.letters.iter().enumerate() {
        let n = letter_of_word.get_mut(*w).map(|n| {
            *n += 1;
            *n - 1
        });
        let Some(chars) = n.and_then(|n| words.get(*w)?.chars.get(n)) else {
            continue;
        };
        let end = line.letters.get(k + 1).map_or(lit.len(), |l| l.2);
        for r in lit.iter_mut().take(end).skip(*start) {
            *r = chars.clone();
        }
    }
    lit
}

/// 1 where `glosses` starts with a language token, else 0.
fn language_head(glosses: &[String]) -> usize {
    usize::from(
        glosses
            .first()
            .and_then(|g| spell::token_language(g))
            .is_some(),
    )
}

/// Decodes glosses with the device's int8 decoder; returns the frames and each frame's counter.
pub fn decode_int8(view: &ModelView<'_>, glosses: &[String]) -> Result<(Vec<Joints>, Vec<f32>)> {
    let ids: Vec<u16> = glosses
        .iter()
        .map(|g| {
            view.gloss_id(g)
                .with_context(|| format!("unknown gloss {g:?}"))
        })
        .collect::<Result<_>>()?;
    let plan = MemoryPlan::for_model(view, ids.len())
        .map_err(|e| anyhow::anyhow!("memory plan for {} glosses: {e}", ids.len()))?;
    let mut f32s = vec![0f32; plan.f32_words];
    let mut i8s = vec![0i8; plan.i8_bytes];
    let dec = Decoder::start(view, &ids, &mut f32s, &mut i8s)
        .map_err(|e| anyhow::anyhow!("starting the decoder: {e}"))?;
    let (frames, counters, _) = crate::device::decode_to_end(dec)?;
    Ok((frames, counters))
}

/// The rest frame the int8 decoder starts from, read from a decoder started on one letter.
pub fn rest_frame(view: &ModelView<'_>) -> Result<Joints> {
    let first = view
        .vocab()
        .iter()
        .position(|g| !g.starts_with('<'))
        .and_then(|i| u16::try_from(i).ok())
        .context("the model has no letters")?;
    let plan = MemoryPlan::for_model(view, 1).map_err(|e| anyhow::anyhow!("{e}"))?;
    let (mut f, mut i) = (vec![0f32; plan.f32_words], vec![0i8; plan.i8_bytes]);
    Ok(*Decoder::start(view, &[first], &mut f, &mut i)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .rest_frame())
}

/// First frame of each of `letters` letters: letter k starts where the counter (progress 0→1)
/// first reaches k / letters; evenly spaced when there are no counters.
pub fn letter_starts(counters: &[f32], frames: usize, letters: usize) -> Vec<usize> {
    (0..letters)
        .map(|k| {
            let at = k as f32 / letters as f32;
            if counters.is_empty() {
                k * frames / letters.max(1)
            } else {
                counters.iter().position(|&c| c >= at).unwrap_or(frames)
            }
        })
        .collect()
}

/// `a + t·(b − a)` per joint.
fn lerp(a: &Joints, b: &Joints, t: f32) -> Joints {
    std::array::from_fn(|j| std::array::from_fn(|k| a[j][k] + t * (b[j][k] - a[j][k])))
}

/// Appends a decoded piece to `line`, after `rest_frames` frames held at `rest` (none before the
/// first piece). Pieces start and end at rest (`rest::shape`), so the hold is all a join needs.
pub fn append(
    line: &mut Timeline,
    piece: &[Joints],
    starts: &[usize],
    glosses: &[String],
    word: usize,
    rest: &Joints,
    rest_frames: usize,
) {
    if !line.frames.is_empty() {
        line.frames.extend(std::iter::repeat_n(*rest, rest_frames));
    }
    let base = line.frames.len();
    for (g, s) in glosses.iter().zip(starts) {
        line.letters.push((g.clone(), word, base + s));
    }
    line.frames.extend_from_slice(piece);
}

/// The frame of each letter where the hands move least (the clearest handshape), within the
/// letter's span.
pub fn clearest(line: &Timeline) -> Vec<usize> {
    let starts: Vec<usize> = line.letters.iter().map(|l| l.2).collect();
    clearest_in(&line.frames, &starts)
}

/// [`clearest`] over `frames` for letters starting at `starts`.
pub fn clearest_in(frames: &[Joints], starts: &[usize]) -> Vec<usize> {
    let n = frames.len();
    if n == 0 {
        return starts.to_vec();
    }
    let motion = |f: usize| -> f32 {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
        (stgt_core::graph::L_HAND..JOINTS)
            .map(|j| {
                let d = stgt_core::math::sub(frames[b][j], frames[a][j]);
                stgt_core::math::norm(d)
            })
            .filter(|d| d.is_finite())
            .sum()
    };
    starts
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let end = starts.get(k + 1).copied().unwrap_or(n).clamp(s.min(n), n);
            (s.min(n - 1)..end.max(s.min(n - 1) + 1))
                .min_by(|&a, &b| motion(a).total_cmp(&motion(b)))
                .unwrap_or(s)
        })
        .collect()
}

/// Holds each letter's clearest frame for `hold_frames` extra frames; letter starts move with
/// the frames inserted before them.
pub fn hold(line: &Timeline, hold_frames: usize) -> Timeline {
    if hold_frames == 0 || line.frames.is_empty() {
        return line.clone();
    }
    let at = clearest(line);
    let mut out = Timeline::default();
    let mut k = 0;
    for (f, frame) in line.frames.iter().enumerate() {
        while k < line.letters.len() && line.letters[k].2 <= f {
            let (g, w, _) = &line.letters[k];
            // Letters that start before the previous letter's held frame keep their place.
            out.letters.push((g.clone(), *w, out.frames.len()));
            k += 1;
        }
        out.frames.push(*frame);
        let holds = at.iter().filter(|&&c| c == f).count();
        for _ in 0..holds * hold_frames {
            out.frames.push(*frame);
        }
    }
    for (g, w, _) in &line.letters[k..] {
        out.letters.push((g.clone(), *w, out.frames.len()));
    }
    out
}

/// Resamples `line` by `step` input frames per output frame (linear interpolation; NaN joints
/// stay NaN); letter starts are mapped to the nearest output frame.
pub fn resample(line: &Timeline, step: f32) -> Timeline {
    let n = line.frames.len();
    if n == 0 {
        return line.clone();
    }
    let out_n = ((n as f32 / step).round() as usize).max(1);
    let frames = (0..out_n)
        .map(|i| {
            let t = (i as f32 * step).min((n - 1) as f32);
            let (a, frac) = (t.floor() as usize, t.fract());
            let b = (a + 1).min(n - 1);
            lerp(&line.frames[a], &line.frames[b], frac)
        })
        .collect();
    let letters = line
        .letters
        .iter()
        .map(|(g, w, s)| {
            let f = ((*s as f32 / step).round() as usize).min(out_n - 1);
            (g.clone(), *w, f)
        })
        .collect();
    Timeline { frames, letters }
}

/// A 50-joint pose of `frames` at `fps`, every joint observed.
pub fn to_pose(frames: &[Joints], fps: f32) -> Pose {
    Pose {
        header: layout::header_50(0, 0, 0),
        fps,
        frames: frames.len(),
        people: 1,
        data: frames.iter().flatten().flatten().copied().collect(),
        confidence: vec![1.0; frames.len() * JOINTS],
    }
}

/// What decodes one word piece: the int8 device model or the float checkpoint.
enum Model<'a> {
    Int8(&'a ModelView<'a>),
    Float(&'a Float),
}

impl Model<'_> {
    fn decode(&self, glosses: &[String]) -> Result<(Vec<Joints>, Vec<f32>)> {
        match self {
            Model::Int8(v) => decode_int8(v, glosses),
            Model::Float(f) => f.decode(glosses),
        }
    }
}

/// The float checkpoint of `--float`: candle's model, in builds with the `float` feature.
#[cfg(feature = "float")]
struct Float {
    model: crate::model::Stgt,
    fps: f32,
}

/// Builds without the `float` feature (the lean `sign` and `render`) have no float model, so no
/// value of this type exists and every use of one is unreachable.
#[cfg(not(feature = "float"))]
enum Float {}

#[cfg(feature = "float")]
impl Float {
    fn load(dir: &Path) -> Result<Float> {
        let (model, _, meta) =
            crate::model::checkpoint::load(dir, "model.safetensors", &candle_core::Device::Cpu)
                .with_context(|| format!("loading checkpoint {}", dir.display()))?;
        Ok(Float {
            model,
            fps: meta.fps,
        })
    }

    /// Vocabulary, frame rate and rest frame, as `ModelView` gives them for the int8 model.
    fn header(&self) -> Result<(Vec<String>, f32, Joints)> {
        let r: Vec<f32> = self.model.buffers.rest_frame.flatten_all()?.to_vec1()?;
        let rest = std::array::from_fn(|j| std::array::from_fn(|k| r[3 * j + k]));
        Ok((self.model.vocab.clone(), self.fps, rest))
    }

    fn decode(&self, glosses: &[String]) -> Result<(Vec<Joints>, Vec<f32>)> {
        let (frames, _) = crate::infer::decode(&self.model, glosses, FLOAT_MAX_FRAMES, 0.97)?;
        Ok((frames, Vec::new()))
    }
}

#[cfg(not(feature = "float"))]
impl Float {
    fn load(dir: &Path) -> Result<Float> {
        bail!(
            "--float {}: this host-tools is built without the float model (candle); \
             build it with `cargo build --release -p host-tools --features float`",
            dir.display()
        )
    }

    fn header(&self) -> Result<(Vec<String>, f32, Joints)> {
        match *self {}
    }

    fn decode(&self, _: &[String]) -> Result<(Vec<Joints>, Vec<f32>)> {
        match *self {}
    }
}

/// Runs the command; `progress(stage, done, total)` reports decoding (per word piece) and
/// drawing (per frame).
pub fn sign(opts: &Options, progress: &mut dyn FnMut(&str, u64, u64)) -> Result<Summary> {
    let draw = check(opts)?;
    let model_bytes = read_input(&opts.model, "model")?;
    let view = ModelView::parse(&model_bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a valid model file: {e}", opts.model.display()))?;
    let avatar_bytes = read_input(&opts.avatar, "avatar")?;
    let avatar = AvatarView::parse(&avatar_bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a valid avatar file: {e}", opts.avatar.display()))?;
    let float = opts.float.as_deref().map(Float::load).transpose()?;
    let decoder = Loaded::new(&view, float.as_ref(), &opts.model)?;

    let vocab: Vec<&str> = decoder.vocab.iter().map(String::as_str).collect();
    let words = words(&opts.text, &vocab, opts.language.as_deref())?;
    let rest_frames = (opts.rest * decoder.fps).round() as usize;
    let pieces = pieces(&words, decoder.max_glosses, rest_frames);
    let decoded = decode_pieces(&decoder.model, &pieces, progress)?;
    let hand = hand(opts, &decoded);
    let line = timeline(&pieces, decoded, &hand, &decoder);
    anyhow::ensure!(!line.frames.is_empty(), "the model decoded no frames");
    let out = retime(opts, &line, decoder.fps)?;
    let font_bytes = match &opts.caption {
        Some(p) => Some((p, read_input(p, "caption font")?)),
        None => None,
    };
    let font = font_bytes
        .as_ref()
        .map(|(p, b)| {
            FontView::parse(b)
                .map_err(|e| anyhow::anyhow!("{}: not a valid caption font: {e}", p.display()))
        })
        .transpose()?;
    let caption = font.as_ref().map(|font| pipeline::CaptionTrack {
        font,
        text: &opts.text,
        highlights: highlights(&out, &words),
    });
    let drawn = write_outputs(
        opts,
        &avatar,
        &draw,
        caption.as_ref(),
        &out.frames,
        progress,
    )?;
    Ok(summary(opts, &words, &decoder, &line, &out, &drawn, &hand))
}

/// Refuses options out of range and outputs that would overwrite an input, before anything is
/// read or written; returns the drawing options.
fn check(opts: &Options) -> Result<pipeline::Options> {
    let chars = opts.text.chars().count();
    anyhow::ensure!(
        chars <= MAX_TEXT_CHARS,
        "--text {}: {chars} characters, more than the {MAX_TEXT_CHARS} one call signs; split it",
        spell::excerpt(&opts.text)
    );
    anyhow::ensure!(
        SPEED_RANGE.contains(&opts.speed),
        "--speed {}: expected {} to {}",
        opts.speed,
        SPEED_RANGE.start(),
        SPEED_RANGE.end()
    );
    anyhow::ensure!(
        opts.hold.is_finite() && (0.0..=10.0).contains(&opts.hold),
        "--hold {}: expected 0 to 10 seconds",
        opts.hold
    );
    anyhow::ensure!(
        opts.rest.is_finite() && (0.0..=10.0).contains(&opts.rest),
        "--rest {}: expected 0 to 10 seconds",
        opts.rest
    );
    anyhow::ensure!(
        opts.fps.is_finite() && (1.0..=100.0).contains(&opts.fps),
        "--fps {}: expected 1 to 100",
        opts.fps
    );
    let (width, height) = opts.size;
    let draw = pipeline::Options {
        width,
        height,
        lod: opts.lod,
        overlay: false,
        lift: Lift::Auto,
        panels: pipeline::Panels::Avatar,
    };
    draw.check().context("--size")?;
    // A float checkpoint's folder is an input too: none of its files may be an output.
    let inputs: Vec<&Path> = [opts.model.as_path(), opts.avatar.as_path()]
        .into_iter()
        .chain(opts.float.as_deref())
        .chain(opts.caption.as_deref())
        .collect();
    let outputs: Vec<&Path> = [&opts.pose, &opts.out, &opts.gltf]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    crate::output::check_outputs(&outputs, &inputs)?;
    Ok(draw)
}

/// The bytes of the input file at `path` (`what` it is names it in the error).
fn read_input(path: &Path, what: &str) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("reading {what} {}", path.display()))
}

/// The decoder of `sign` and what the timeline needs of it: the same for both models.
struct Loaded<'a> {
    model: Model<'a>,
    vocab: Vec<String>,
    /// The model's frame rate.
    fps: f32,
    /// The rest frame it decodes from.
    rest: Joints,
    /// Letters per decoded piece.
    max_glosses: usize,
}

impl<'a> Loaded<'a> {
    /// The float checkpoint where there is one, else the int8 model of `view` (read from `path`).
    fn new(view: &'a ModelView<'a>, float: Option<&'a Float>, path: &Path) -> Result<Loaded<'a>> {
        Ok(match float {
            Some(f) => {
                let (vocab, fps, rest) = f.header()?;
                Loaded {
                    model: Model::Float(f),
                    vocab,
                    fps,
                    rest,
                    max_glosses: FLOAT_MAX_GLOSSES,
                }
            }
            None => {
                let c = view.config();
                let rest = rest_frame(view).with_context(|| path.display().to_string())?;
                Loaded {
                    model: Model::Int8(view),
                    vocab: view.vocab().iter().map(|s| s.to_string()).collect(),
                    fps: c.fps,
                    rest,
                    max_glosses: usize::from(c.max_glosses),
                }
            }
        })
    }
}

/// One decoder input: a word, or a piece of a word longer than the decoder's gloss capacity.
struct Piece {
    /// Index of its word in the text.
    word: usize,
    /// Frames at rest before it.
    lead_in: usize,
    /// Its glosses, led by the language token where the model has one.
    glosses: Vec<String>,
}

/// The words as decoder inputs of at most `max_glosses` glosses: a word longer than that is
/// decoded in pieces, each led by the language token, and a word after a phrase's end rests
/// longer first.
fn pieces(words: &[Word], max_glosses: usize, rest_frames: usize) -> Vec<Piece> {
    words
        .iter()
        .enumerate()
        .flat_map(|(w, word)| {
            let g = &word.glosses;
            let (head, letters) = g.split_at(language_head(g));
            let room = max_glosses.saturating_sub(head.len()).max(1);
            let lead_in = if word.after_pause {
                PAUSE_RESTS * rest_frames
            } else {
                rest_frames
            };
            letters.chunks(room).enumerate().map(move |(i, c)| Piece {
                word: w,
                lead_in: if i == 0 { lead_in } else { rest_frames },
                glosses: [head, c].concat(),
            })
        })
        .collect()
}

/// Decodes every piece, with each letter's first frame, before any is shaped: which hand signs
/// is decided over the whole text (by its language where the model names one), so a sentence
/// never changes hands.
fn decode_pieces(
    model: &Model<'_>,
    pieces: &[Piece],
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<Vec<(Vec<Joints>, Vec<usize>)>> {
    let mut decoded = Vec::with_capacity(pieces.len());
    for (done, Piece { glosses, .. }) in pieces.iter().enumerate() {
        let (frames, counters) = model
            .decode(glosses)
            .with_context(|| format!("decoding {}", glosses.concat()))?;
        let letters = glosses.len() - language_head(glosses);
        let starts = letter_starts(&counters, frames.len(), letters);
        decoded.push((frames, starts));
        progress("decode", done as u64 + 1, pieces.len() as u64);
    }
    Ok(decoded)
}

/// Which hand signs, decided once for the whole text so that a sentence never changes hands.
struct Hand {
    /// The right, or the left with `--left-handed`.
    signing: Side,
    /// The model signs the language with the other hand: its motion is mirrored.
    mirrored: bool,
    /// Both hands sign (a two-handed alphabet); otherwise the other hand rests.
    both: bool,
}

/// The [`Hand`] of `opts` for the decoded pieces (the language's where the model names one), so
/// every piece is put on the same hand.
fn hand(opts: &Options, decoded: &[(Vec<Joints>, Vec<usize>)]) -> Hand {
    let hands = rest::hands_of(
        opts.language.as_deref(),
        &decoded
            .iter()
            .map(|(f, _)| f.as_slice())
            .collect::<Vec<_>>(),
    );
    let signing = if opts.left_handed {
        Side::Left
    } else {
        Side::Right
    };
    Hand {
        signing,
        mirrored: hands.dominant != signing,
        both: hands.both,
    }
}

/// The decoded pieces on one timeline at the model's rate, on the signing hand, the idle hand of
/// a one-handed alphabet at rest, each piece rising from the rest pose and falling back, joined
/// by rests; it ends on the rest pose, so a loop meets itself.
fn timeline(
    pieces: &[Piece],
    decoded: Vec<(Vec<Joints>, Vec<usize>)>,
    hand: &Hand,
    decoder: &Loaded<'_>,
) -> Timeline {
    let rest_pose = rest::rest_pose(&decoder.rest);
    let blend = |s: f32| ((s * decoder.fps).round() as usize).max(1);
    let (rise, fall) = (blend(rest::RISE_SECONDS), blend(rest::FALL_SECONDS));
    let mut line = Timeline::default();
    for (piece, (mut frames, starts)) in pieces.iter().zip(decoded) {
        if hand.mirrored {
            frames = frames.iter().map(rest::mirror).collect();
        }
        if !hand.both {
            rest::settle_idle(&mut frames, hand.signing.other(), &rest_pose);
        }
        let letters = &piece.glosses[language_head(&piece.glosses)..];
        let clear = clearest_in(&frames, &starts);
        let (first, last) = (
            clear.first().copied().unwrap_or(0),
            clear.last().copied().unwrap_or(0),
        );
        let (shaped, starts) = rest::shape(&frames, &starts, first, last, &rest_pose, rise, fall);
        append(
            &mut line,
            &shaped,
            &starts,
            letters,
            piece.word,
            &rest_pose,
            piece.lead_in,
        );
    }
    // One more frame at rest, so a resampled clip's last frame is the rest pose exactly and a
    // looping GIF's last frame meets its first.
    line.frames.push(rest_pose);
    line
}

/// The timeline at the output's rate with `--hold`, `--speed` and `--fps` applied (the module
/// docs' frame count), refused before any frame is made when it is longer than
/// [`MAX_OUTPUT_FRAMES`].
fn retime(opts: &Options, line: &Timeline, model_fps: f32) -> Result<Timeline> {
    let hold_frames = (opts.hold * model_fps).round() as usize;
    let step = opts.speed * model_fps / opts.fps;
    let held_frames = line.frames.len() + line.letters.len() * hold_frames;
    let output_frames = (held_frames as f64 / f64::from(step)).round();
    anyhow::ensure!(
        output_frames <= MAX_OUTPUT_FRAMES as f64,
        "{output_frames} frames at --speed {} --hold {} --fps {}: more than the {MAX_OUTPUT_FRAMES} \
         one call writes",
        opts.speed,
        opts.hold,
        opts.fps
    );
    Ok(resample(&hold(line, hold_frames), step))
}

/// Writes the `.pose`, the glTF and the animation (and its PNGs) that `opts` asks for, each
/// atomically; the animation is drawn as `render` draws the `.pose`.
fn write_outputs(
    opts: &Options,
    avatar: &AvatarView<'_>,
    draw: &pipeline::Options,
    caption: Option<&pipeline::CaptionTrack<'_>>,
    frames: &[Joints],
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<pipeline::Drawn> {
    let pose = to_pose(frames, opts.fps);
    let clip = Clip::from_pose(&pose)?;
    if let Some(p) = &opts.pose {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        pose.write(p)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(g) = &opts.gltf {
        crate::render::glb::write(g, avatar, &clip, opts.lod, draw.lift)?;
    }
    Ok(match &opts.out {
        Some(out) => pipeline::write_clip(
            &clip,
            Some(avatar),
            draw,
            caption,
            out,
            opts.png_dir.as_deref(),
            &mut |done, total| progress("draw", done, total),
        )?,
        None => pipeline::Drawn {
            frames: clip.frames.len(),
            lifted: false,
        },
    })
}

/// What `sign` reports of the text: its words and letters as signed, where each letter starts in
/// the output `out`, the frames decoded (`line`) and drawn, and the hand.
fn summary(
    opts: &Options,
    words: &[Word],
    decoder: &Loaded<'_>,
    line: &Timeline,
    out: &Timeline,
    drawn: &pipeline::Drawn,
    hand: &Hand,
) -> Summary {
    Summary {
        text: opts.text.clone(),
        words: words
            .iter()
            .map(|Word { glosses: w, .. }| {
                w[language_head(w)..]
                    .iter()
                    .map(|g| spell::letter_name(g))
                    .collect()
            })
            .collect(),
        decoder: match decoder.model {
            Model::Float(_) => "float",
            Model::Int8(_) => "int8",
        },
        frames: drawn.frames,
        fps: opts.fps,
        seconds: drawn.frames as f32 / opts.fps,
        decoded_frames: line.frames.len(),
        model_fps: decoder.fps,
        letters: out
            .letters
            .iter()
            .map(|(g, w, f)| Letter {
                letter: spell::letter_name(g).to_string(),
                word: *w,
                frame: *f,
                seconds: *f as f32 / opts.fps,
            })
            .collect(),
        hand: match hand.signing {
            Side::Right => "right",
            Side::Left => "left",
        },
        mirrored: hand.mirrored,
        two_handed: hand.both,
        peak_rss_kib: peak_rss_kib(),
    }
}

/// `VmHWM` of `/proc/self/status`: the peak resident set, KiB.
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::path::Path;

    pub(crate) fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// The bundled model and avatar signing `text` small, writing into `dir`.
    pub(crate) fn options(text: &str, dir: &Path) -> Options {
        Options {
            text: text.to_string(),
            out: Some(dir.join("out.gif")),
            gltf: None,
            lod: 0,
            model: root().join("models/default.stgt"),
            avatar: root().join("assets/avatar.stga"),
            language: None,
            float: None,
            pose: Some(dir.join("out.pose")),
            png_dir: None,
            speed: 1.0,
            hold: 0.0,
            rest: 0.4,
            left_handed: false,
            size: (64, 48),
            fps: 25.0,
            caption: None,
        }
    }

    /// A fresh, empty scratch folder.
    pub(crate) fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stgt-sign-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn gltf_alone_writes_the_glb_and_no_gif() {
        let dir = tmp("gltf");
        let mut a = options("Berlin", &dir);
        a.out = None;
        // Beside the render tests' exports, which CI runs the glTF-Validator over.
        let glb = root().join("target/gltf-test/sign_berlin_lod2.glb");
        a.gltf = Some(glb.clone());
        a.lod = 2;
        let s = sign(&a, &mut |_, _, _| {}).unwrap();
        let g = gltf::Gltf::open(&glb).unwrap();
        let anim = g.animations().next().unwrap();
        let keys = anim.channels().next().unwrap().sampler().input().count();
        assert_eq!(keys, s.frames);
        assert!(!dir.join("out.gif").exists());
    }

    /// Each letter's characters in the text, as the caption highlights them.
    #[test]
    fn every_letter_knows_the_characters_it_is_written_with() {
        let vocab = ["<pad>", "A", "B", "E", "L", "LL", "N", "R", "I"];
        let w = words("Berlin, Alla-Bell", &vocab, None).unwrap();
        let chars: Vec<Vec<Range<usize>>> = w.iter().map(|w| w.chars.clone()).collect();
        assert_eq!(
            chars,
            [
                vec![0..1, 1..2, 2..3, 3..4, 4..5, 5..6],
                // "LL" is one letter of two characters.
                vec![8..9, 9..11, 11..12],
                vec![13..14, 14..15, 15..17],
            ]
        );
        let line = Timeline {
            frames: vec![[[0.0; 3]; JOINTS]; 6],
            letters: vec![("A".into(), 1, 1), ("LL".into(), 1, 3), ("A".into(), 1, 4)],
        };
        // Letters of word 1 light the second word's characters, from their first frames on.
        assert_eq!(
            highlights(&line, &w),
            [0..0, 8..9, 8..9, 9..11, 11..12, 11..12]
        );
    }

    /// `--caption`: a strip of the text under the avatar, the letter being signed in the
    /// highlight colour, moving along the word as it is signed (right to left in Arabic).
    #[test]
    fn the_caption_highlights_each_letter_as_it_is_signed() {
        use stgt_core::raster::CaptionStyle;
        let lit = CaptionStyle::SIGNAGE.highlight;
        // Mean column of the highlight colour per frame (None: none lit).
        let centres = |text: &str, language: Option<&str>, model: &str| {
            let dir = tmp(&format!("caption-{}", language.unwrap_or("default")));
            let mut a = options(text, &dir);
            (a.size, a.pose, a.png_dir) = ((320, 240), None, Some(dir.join("png")));
            a.model = root().join(model);
            a.language = language.map(String::from);
            a.caption = Some(root().join(crate::font::DEFAULT_FONT));
            let s = sign(&a, &mut |_, _, _| {}).unwrap();
            let mut out = Vec::new();
            for f in 0..s.frames {
                let file = std::fs::File::open(dir.join(format!("png/frame_{f:04}.png"))).unwrap();
                let mut png = png::Decoder::new(std::io::BufReader::new(file))
                    .read_info()
                    .unwrap();
                let mut rgb = vec![0; png.output_buffer_size().unwrap()];
                png.next_frame(&mut rgb).unwrap();
                let cols: Vec<usize> = rgb
                    .chunks_exact(3)
                    .enumerate()
                    .filter(|(_, p)| **p == lit)
                    .map(|(i, _)| i % 320)
                    .collect();
                let mut above = rgb.chunks_exact(3).take(320 * (240 - 24));
                assert!(
                    above.all(|p| p != lit),
                    "frame {f}: highlight above the strip"
                );
                out.push((!cols.is_empty()).then(|| cols.iter().sum::<usize>() / cols.len()));
            }
            (s, out)
        };
        let (s, latin) = centres("BERLIN", None, "models/default.stgt");
        // Every letter lights up at its start frame, left to right.
        let at_starts: Vec<usize> = s.letters.iter().map(|l| latin[l.frame].unwrap()).collect();
        assert!(at_starts.windows(2).all(|w| w[0] < w[1]), "{at_starts:?}");
        let (s, arabic) = centres("عمان", Some("jos"), "models/multi.stgt");
        let at_starts: Vec<usize> = s.letters.iter().map(|l| arabic[l.frame].unwrap()).collect();
        assert!(
            at_starts.windows(2).all(|w| w[0] > w[1]),
            "right to left: {at_starts:?}"
        );
    }

    #[test]
    fn unknown_letters_are_one_error_and_nothing_is_written() {
        let dir = tmp("unknown");
        let a = options("Gleis 3 (Berlin)!", &dir);
        let e = format!("{:#}", sign(&a, &mut |_, _, _| {}).unwrap_err());
        assert!(e.contains(r#"cannot sign "3", "(", ")""#), "{e}");
        assert!(e.ends_with("; spell numbers as words"), "{e}");
        assert!(e.contains("A B C D") && e.contains("Ü ß"), "{e}");
        assert!(!dir.join("out.gif").exists() && !dir.join("out.pose").exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    /// "Gleis drei, Berlin-Mitte" was refused ("spell numbers as words"): a hyphen or slash breaks
    /// a word, a comma or full stop pauses before the next one by one more rest.
    #[test]
    fn punctuation_breaks_words_and_pauses_between_phrases() {
        let vocab = [
            "<pad>", "A", "B", "D", "E", "G", "I", "L", "M", "N", "R", "S", "T",
        ];
        let w = words("Gleis drei, Berlin-Mitte.", &vocab, None).unwrap();
        let spelled: Vec<(String, bool)> = w
            .iter()
            .map(|w| (w.glosses.concat(), w.after_pause))
            .collect();
        let want = [
            ("GLEIS", false),
            ("DREI", false),
            ("BERLIN", true),
            ("MITTE", false),
        ];
        assert_eq!(spelled, want.map(|(g, p)| (g.to_string(), p)));
        let w = words("A/B — A; B", &vocab, None).unwrap();
        let pauses: Vec<bool> = w.iter().map(|w| w.after_pause).collect();
        assert_eq!(pauses, [false, false, false, true]);
        // On the bundled model: the pause is exactly one more rest of decoded frames.
        let dir = tmp("pause");
        let mut a = options("AB AB", &dir);
        (a.out, a.pose) = (None, Some(dir.join("a.pose")));
        let plain = sign(&a, &mut |_, _, _| {}).unwrap();
        a.text = "AB, AB".into();
        let paused = sign(&a, &mut |_, _, _| {}).unwrap();
        let rest_frames = (a.rest * plain.model_fps).round() as usize;
        assert!(rest_frames > 0);
        assert_eq!(paused.decoded_frames, plain.decoded_frames + rest_frames);
        assert_eq!(paused.words, plain.words);
    }

    #[test]
    fn empty_text_is_an_error_and_nothing_is_written() {
        let dir = tmp("empty");
        for text in ["", "  \t ", ", - ."] {
            let a = options(text, &dir);
            let e = format!("{:#}", sign(&a, &mut |_, _, _| {}).unwrap_err());
            assert!(e.contains("nothing to sign"), "{e}");
        }
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    /// The frame counts of the module docs: `max(1, round((N + L·H) · F / (fps_m · X)))`.
    #[test]
    fn speed_and_hold_change_the_frame_count_as_stated() {
        let dir = tmp("timing");
        let base = sign(&options("Gleis Berlin", &dir), &mut |_, _, _| {}).unwrap();
        let (n, l, fm) = (base.decoded_frames, base.letters.len(), base.model_fps);
        assert_eq!(l, 11);
        let expect = |hold: f32, speed: f32, fps: f32| {
            let h = (hold * fm).round() as usize;
            let step = speed * fm / fps;
            (((n + l * h) as f32 / step).round() as usize).max(1)
        };
        assert_eq!(base.frames, expect(0.0, 1.0, 25.0));
        for (hold, speed, fps) in [
            (0.0, 0.5, 25.0),
            (0.0, 2.0, 25.0),
            (0.5, 1.0, 25.0),
            (1.0, 0.5, 12.0),
        ] {
            let mut a = options("Gleis Berlin", &dir);
            (a.hold, a.speed, a.fps) = (hold, speed, fps);
            let s = sign(&a, &mut |_, _, _| {}).unwrap();
            assert_eq!(s.decoded_frames, n);
            assert_eq!(
                s.frames,
                expect(hold, speed, fps),
                "hold {hold} speed {speed} fps {fps}"
            );
            // Letters start in order, the first word's before the second's.
            assert!(s.letters.windows(2).all(|w| w[0].frame <= w[1].frame));
            assert_eq!(s.letters[5].word, 1);
        }
        // Half speed is twice the frames (within rounding), a hold adds its frames per letter.
        let mut slow = options("Gleis Berlin", &dir);
        slow.speed = 0.5;
        let slow = sign(&slow, &mut |_, _, _| {}).unwrap();
        assert!(slow.frames.abs_diff(2 * base.frames) <= 1);
    }

    /// Hundreds of letters: every piece is decoded and every frame drawn and streamed (progress
    /// reaches both totals); frames are not kept, so memory stays that of one image.
    #[test]
    fn a_long_text_streams_with_progress() {
        let dir = tmp("long");
        let text = "Gleis drei Berlin Hauptbahnhof Abfahrt München Köln Düsseldorf ".repeat(6);
        let letters = text.chars().filter(|c| c.is_alphabetic()).count();
        assert!(letters >= 300, "{letters}");
        let mut a = options(&text, &dir);
        (a.size, a.fps) = ((32, 24), 5.0);
        let mut seen: Vec<(String, u64, u64)> = Vec::new();
        let s = sign(&a, &mut |stage, done, total| {
            seen.push((stage.into(), done, total))
        })
        .unwrap();
        assert_eq!(s.letters.len(), letters);
        let last = |stage: &str| seen.iter().rev().find(|p| p.0 == stage).cloned().unwrap();
        assert_eq!(last("decode").1, last("decode").2);
        assert_eq!(
            last("draw"),
            ("draw".into(), s.frames as u64, s.frames as u64)
        );
        assert_eq!(seen.iter().filter(|p| p.0 == "draw").count(), s.frames);
        assert!(Pose::read(&dir.join("out.pose")).unwrap().frames == s.frames);
    }
}
