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

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use stgt_core::decode::{Decoder, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::ModelView;
use stgt_weights::avatar::AvatarView;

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
pub type Joints = [[f32; 3]; JOINTS];

/// The bundled int8 model, relative to the repository root ([`crate::input::bundled`]).
pub const DEFAULT_MODEL: &str = "models/default.stgt";
/// The bundled avatar, likewise.
pub const DEFAULT_AVATAR: &str = "assets/avatar.stga";

/// Arguments of `host-tools sign`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The text to sign, e.g. "Gleis drei, Berlin-Mitte" is signed and "Gleis 3" refused (3 is
    /// not a letter). Letters match the alphabet case-insensitively, longest first (Spanish LL,
    /// Swiss SCH are one letter each); a hyphen, dash or slash breaks a word, and , ; : . ! ?
    /// pause one more `--rest` before the next word. Any other character is refused by name.
    #[arg(long)]
    pub text: String,
    /// The animation to write, by its name: `x.gif` (256 colours a frame, plays everywhere) or
    /// `x.png` / `x.apng` (animated PNG, full colour). Optional with `--gltf`.
    #[arg(long, required_unless_present = "gltf", value_parser = crate::output::animation_path)]
    pub out: Option<PathBuf>,
    /// Also write the signing avatar as a binary glTF 2.0 (`.glb`) for browser and 3D players:
    /// mesh, skin, vertex colours and the same IK's bone rotations per frame.
    #[arg(long, value_parser = crate::output::glb_path)]
    pub gltf: Option<PathBuf>,
    /// Level of detail of the avatar mesh, in the GIF and the glTF (0 = full mesh).
    #[arg(long, default_value_t = 0)]
    pub lod: usize,
    /// Device model file (int8). The bundled default is found from any folder (beside the
    /// executable's checkout, or under $STGT_HOME).
    #[arg(long, default_value = DEFAULT_MODEL)]
    pub model: PathBuf,
    /// Avatar file; the bundled default is found as `--model`'s is.
    #[arg(long, default_value = DEFAULT_AVATAR)]
    pub avatar: PathBuf,
    /// The signed language, for a model of several (e.g. ase, gsg, ssp; the error lists the
    /// model's). Leave it out for a model of one language.
    #[arg(long)]
    pub language: Option<String>,
    /// Decode with this float checkpoint (candle) instead of the int8 device model, for
    /// comparison (needs host-tools built with `--features float`).
    #[arg(long, value_name = "CHECKPOINT")]
    pub float: Option<PathBuf>,
    /// Also write the 50-joint sequence as a `.pose` (pose-format v0.2).
    #[arg(long)]
    pub pose: Option<PathBuf>,
    /// Also write every frame as `DIR/frame_0000.png`, ….
    #[arg(long)]
    pub png_dir: Option<PathBuf>,
    /// Print a JSON summary (frames, seconds, each letter and where it starts) instead of the
    /// one-line report.
    #[arg(long)]
    pub json: bool,
    /// Playback speed: 0.5 is half speed (twice the frames), 2 double speed.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f32,
    /// Hold each letter's clearest frame this many seconds (0: no hold).
    #[arg(long, default_value_t = 0.0)]
    pub hold: f32,
    /// Rest between words, seconds: the hands wait at the rest pose.
    #[arg(long, default_value_t = 0.4)]
    pub rest: f32,
    /// Sign with the left hand. By default the right hand signs: an alphabet recorded with the
    /// left hand (ise) is mirrored, and this flag mirrors the others instead.
    #[arg(long)]
    pub left_handed: bool,
    /// Image size, `WxH`.
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    pub size: (usize, usize),
    /// Output frame rate (the model's frames are resampled to it).
    #[arg(long, default_value_t = 25.0)]
    pub fps: f32,
}

/// `WxH` → (W, H).
pub fn parse_size(s: &str) -> std::result::Result<(usize, usize), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected WxH, e.g. 320x240"))?;
    let n = |t: &str| {
        t.trim()
            .parse::<usize>()
            .map_err(|_| format!("`{s}`: expected WxH, e.g. 320x240"))
    };
    Ok((n(w)?, n(h)?))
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
}

/// The words of `text` as glosses, split at white space and [`WORD_BREAKS`], with a pause after
/// each [`PAUSES`] mark; or one error naming every other character the model cannot sign.
pub fn words(text: &str, vocab: &[&str], language: Option<&str>) -> Result<Vec<Word>> {
    let mut split: Vec<(String, bool)> = Vec::new();
    let (mut current, mut pause) = (String::new(), false);
    for c in text.chars() {
        let ends = c.is_whitespace() || WORD_BREAKS.contains(&c) || PAUSES.contains(&c);
        if ends && !current.is_empty() {
            split.push((std::mem::take(&mut current), pause));
            pause = false;
        }
        if PAUSES.contains(&c) {
            // A mark before the first word pauses nothing.
            pause = !split.is_empty();
        } else if !ends {
            current.push(c);
        }
    }
    if !current.is_empty() {
        split.push((current, pause));
    }
    if split.is_empty() {
        bail!(
            "--text {}: nothing to sign (no letters)",
            spell::excerpt(text)
        );
    }
    // The whole text first, so that one error names every character of every word.
    let all: Vec<&str> = split.iter().map(|(w, _)| w.as_str()).collect();
    spell::glosses_for(&all.join(" "), vocab, language)?;
    split
        .iter()
        .map(|(w, after_pause)| {
            Ok(Word {
                glosses: spell::glosses_for(w, vocab, language)?,
                after_pause: *after_pause,
            })
        })
        .collect()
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
pub fn sign(args: &Args, progress: &mut dyn FnMut(&str, u64, u64)) -> Result<Summary> {
    let chars = args.text.chars().count();
    anyhow::ensure!(
        chars <= MAX_TEXT_CHARS,
        "--text {}: {chars} characters, more than the {MAX_TEXT_CHARS} one call signs; split it",
        spell::excerpt(&args.text)
    );
    anyhow::ensure!(
        SPEED_RANGE.contains(&args.speed),
        "--speed {}: expected {} to {}",
        args.speed,
        SPEED_RANGE.start(),
        SPEED_RANGE.end()
    );
    anyhow::ensure!(
        args.hold.is_finite() && (0.0..=10.0).contains(&args.hold),
        "--hold {}: expected 0 to 10 seconds",
        args.hold
    );
    anyhow::ensure!(
        args.rest.is_finite() && (0.0..=10.0).contains(&args.rest),
        "--rest {}: expected 0 to 10 seconds",
        args.rest
    );
    anyhow::ensure!(
        args.fps.is_finite() && (1.0..=100.0).contains(&args.fps),
        "--fps {}: expected 1 to 100",
        args.fps
    );
    let (width, height) = args.size;
    let opts = pipeline::Options {
        width,
        height,
        lod: args.lod,
        overlay: false,
        lift: Lift::Auto,
        panels: pipeline::Panels::Avatar,
    };
    opts.check().context("--size")?;
    // A float checkpoint's folder is an input too: none of its files may be an output.
    let inputs: Vec<&Path> = [args.model.as_path(), args.avatar.as_path()]
        .into_iter()
        .chain(args.float.as_deref())
        .collect();
    let outputs: Vec<&Path> = [&args.pose, &args.out, &args.gltf]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    crate::output::check_outputs(&outputs, &inputs)?;
    let model_bytes = std::fs::read(&args.model)
        .with_context(|| format!("reading model {}", args.model.display()))?;
    let view = ModelView::parse(&model_bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a valid model file: {e}", args.model.display()))?;
    let avatar_bytes = std::fs::read(&args.avatar)
        .with_context(|| format!("reading avatar {}", args.avatar.display()))?;
    let avatar = AvatarView::parse(&avatar_bytes)
        .map_err(|e| anyhow::anyhow!("{}: not a valid avatar file: {e}", args.avatar.display()))?;

    let float = args.float.as_deref().map(Float::load).transpose()?;
    let (vocab, model_fps, model_rest, max_glosses): (Vec<String>, f32, Joints, usize) =
        match &float {
            Some(f) => {
                let (vocab, fps, rest) = f.header()?;
                (vocab, fps, rest, FLOAT_MAX_GLOSSES)
            }
            None => {
                let c = view.config();
                let rest = rest_frame(&view).with_context(|| args.model.display().to_string())?;
                (
                    view.vocab().iter().map(|s| s.to_string()).collect(),
                    c.fps,
                    rest,
                    usize::from(c.max_glosses),
                )
            }
        };
    let vocab_refs: Vec<&str> = vocab.iter().map(String::as_str).collect();
    let words = words(&args.text, &vocab_refs, args.language.as_deref())?;
    let model = match &float {
        Some(f) => Model::Float(f),
        None => Model::Int8(&view),
    };

    // Words longer than the decoder's gloss capacity are decoded in pieces, each led by the
    // language token where the model has one; a word after a phrase's end rests longer first.
    let rest_frames = (args.rest * model_fps).round() as usize;
    let pieces: Vec<(usize, usize, Vec<String>)> = words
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
            letters.chunks(room).enumerate().map(move |(i, c)| {
                (
                    w,
                    if i == 0 { lead_in } else { rest_frames },
                    [head, c].concat(),
                )
            })
        })
        .collect();
    // Every piece is decoded before any is shaped: which hand signs is decided over the whole
    // text (by its language where the model names one), so a sentence never changes hands.
    let mut decoded = Vec::with_capacity(pieces.len());
    for (done, (_, _, glosses)) in pieces.iter().enumerate() {
        let (frames, counters) = model
            .decode(glosses)
            .with_context(|| format!("decoding {}", glosses.concat()))?;
        let letters = glosses.len() - language_head(glosses);
        let starts = letter_starts(&counters, frames.len(), letters);
        decoded.push((frames, starts));
        progress("decode", done as u64 + 1, pieces.len() as u64);
    }
    let hands = rest::hands_of(
        args.language.as_deref(),
        &decoded
            .iter()
            .map(|(f, _)| f.as_slice())
            .collect::<Vec<_>>(),
    );
    let signing = if args.left_handed {
        Side::Left
    } else {
        Side::Right
    };
    let mirrored = hands.dominant != signing;
    let rest_pose = rest::rest_pose(&model_rest);
    let blend = |s: f32| ((s * model_fps).round() as usize).max(1);
    let (rise, fall) = (blend(rest::RISE_SECONDS), blend(rest::FALL_SECONDS));
    let mut line = Timeline::default();
    for ((w, rest_frames, glosses), (mut frames, starts)) in pieces.iter().zip(decoded) {
        if mirrored {
            frames = frames.iter().map(rest::mirror).collect();
        }
        if !hands.both {
            rest::settle_idle(&mut frames, signing.other(), &rest_pose);
        }
        let letters = &glosses[language_head(glosses)..];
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
            *w,
            &rest_pose,
            *rest_frames,
        );
    }
    // One more frame at rest, so a resampled clip's last frame is the rest pose exactly and a
    // looping GIF's last frame meets its first.
    line.frames.push(rest_pose);
    let decoded_frames = line.frames.len();
    anyhow::ensure!(decoded_frames > 0, "the model decoded no frames");
    let hold_frames = (args.hold * model_fps).round() as usize;
    let step = args.speed * model_fps / args.fps;
    let held_frames = decoded_frames + line.letters.len() * hold_frames;
    let output_frames = (held_frames as f64 / f64::from(step)).round();
    anyhow::ensure!(
        output_frames <= MAX_OUTPUT_FRAMES as f64,
        "{output_frames} frames at --speed {} --hold {} --fps {}: more than the {MAX_OUTPUT_FRAMES} \
         one call writes",
        args.speed,
        args.hold,
        args.fps
    );
    let held = hold(&line, hold_frames);
    let out = resample(&held, step);

    let pose = to_pose(&out.frames, args.fps);
    let clip = Clip::from_pose(&pose)?;
    if let Some(p) = &args.pose {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        pose.write(p)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(g) = &args.gltf {
        crate::render::glb::write(g, &avatar, &clip, args.lod, opts.lift)?;
    }
    let drawn = match &args.out {
        Some(out) => pipeline::write_clip(
            &clip,
            Some(&avatar),
            &opts,
            out,
            args.png_dir.as_deref(),
            &mut |done, total| progress("draw", done, total),
        )?,
        None => pipeline::Drawn {
            frames: clip.frames.len(),
            lifted: false,
        },
    };
    Ok(Summary {
        text: args.text.clone(),
        words: words
            .iter()
            .map(|Word { glosses: w, .. }| {
                w[language_head(w)..]
                    .iter()
                    .map(|g| spell::letter_name(g))
                    .collect()
            })
            .collect(),
        decoder: if float.is_some() { "float" } else { "int8" },
        frames: drawn.frames,
        fps: args.fps,
        seconds: drawn.frames as f32 / args.fps,
        decoded_frames,
        model_fps,
        letters: out
            .letters
            .iter()
            .map(|(g, w, f)| Letter {
                letter: spell::letter_name(g).to_string(),
                word: *w,
                frame: *f,
                seconds: *f as f32 / args.fps,
            })
            .collect(),
        hand: match signing {
            Side::Right => "right",
            Side::Left => "left",
        },
        mirrored,
        two_handed: hands.both,
        peak_rss_kib: peak_rss_kib(),
    })
}

/// `VmHWM` of `/proc/self/status`: the peak resident set, KiB.
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The command: a progress bar on the terminal, then one line (or the JSON summary).
pub fn run(mut args: Args) -> Result<()> {
    // The defaults name bundled files, found from any working directory.
    for (path, default, flag) in [
        (&mut args.model, DEFAULT_MODEL, "--model"),
        (&mut args.avatar, DEFAULT_AVATAR, "--avatar"),
    ] {
        if path.as_path() == Path::new(default) {
            *path = crate::input::bundled(path).context(flag)?;
        }
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>6} [{bar:40}] {pos}/{len}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let s = sign(&args, &mut |stage, done, total| {
        if bar.length() != Some(total) || bar.message() != stage {
            bar.set_message(stage.to_string());
            bar.set_length(total);
        }
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        println!(
            "{:?}: {} letters in {} words, {} frames ({:.1} s at {} fps, {} decoder) -> {}",
            s.text,
            s.letters.len(),
            s.words.len(),
            s.frames,
            s.seconds,
            s.fps,
            s.decoder,
            [&args.out, &args.gltf]
                .into_iter()
                .flatten()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    fn args(text: &str, dir: &Path) -> Args {
        Args {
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
            json: false,
            speed: 1.0,
            hold: 0.0,
            rest: 0.4,
            left_handed: false,
            size: (64, 48),
            fps: 25.0,
        }
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stgt-sign-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn gltf_alone_writes_the_glb_and_no_gif() {
        let dir = tmp("gltf");
        let mut a = args("Berlin", &dir);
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

    #[test]
    fn unknown_letters_are_one_error_and_nothing_is_written() {
        let dir = tmp("unknown");
        let a = args("Gleis 3 (Berlin)!", &dir);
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
        let mut a = args("AB AB", &dir);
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
            let a = args(text, &dir);
            let e = format!("{:#}", sign(&a, &mut |_, _, _| {}).unwrap_err());
            assert!(e.contains("nothing to sign"), "{e}");
        }
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    /// The frame counts of the module docs: `max(1, round((N + L·H) · F / (fps_m · X)))`.
    #[test]
    fn speed_and_hold_change_the_frame_count_as_stated() {
        let dir = tmp("timing");
        let base = sign(&args("Gleis Berlin", &dir), &mut |_, _, _| {}).unwrap();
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
            let mut a = args("Gleis Berlin", &dir);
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
        let mut slow = args("Gleis Berlin", &dir);
        slow.speed = 0.5;
        let slow = sign(&slow, &mut |_, _, _| {}).unwrap();
        assert!(slow.frames.abs_diff(2 * base.frames) <= 1);
    }

    /// `sign` draws the `.pose` it writes exactly as `render` draws that file: the GIFs are the
    /// same bytes. And the signing hand spans at least 40 pixels at 320×240.
    #[test]
    fn sign_and_render_of_the_same_pose_draw_the_same_frames() {
        let dir = tmp("same");
        let mut a = args("Berlin", &dir);
        a.size = (320, 240);
        a.png_dir = Some(dir.join("png"));
        let s = sign(&a, &mut |_, _, _| {}).unwrap();
        let again = dir.join("render.gif");
        crate::render::run(crate::render::Args {
            pose: dir.join("out.pose"),
            avatar: Some(a.avatar.clone()),
            out: Some(again.clone()),
            gltf: None,
            png_dir: None,
            width: 320,
            height: 240,
            lod: 0,
            overlay: false,
            lift_planar: Lift::Auto,
            panels: pipeline::Panels::Avatar,
            allow_static: false,
        })
        .unwrap();
        let (x, y) = (
            std::fs::read(dir.join("out.gif")).unwrap(),
            std::fs::read(&again).unwrap(),
        );
        assert!(x.len() > 10_000);
        assert!(x == y, "sign and render GIFs differ");
        assert_eq!(
            std::fs::read_dir(dir.join("png")).unwrap().count(),
            s.frames
        );

        // Hand span: the posed right-hand anchors (wrist to fingertips) projected with the clip's
        // camera, the largest distance between two of them, median over frames.
        let bytes = std::fs::read(&a.avatar).unwrap();
        let view = AvatarView::parse(&bytes).unwrap();
        let clip = Clip::read(&dir.join("out.pose")).unwrap();
        let (targets, _) = crate::render::lift_clip(&view, &clip.frames, Lift::Auto);
        let cam = pipeline::camera_for(&view, &targets, 320, 240).unwrap();
        let mut poser = crate::render::avatar::Poser::new(&view);
        let mut m = Vec::new();
        let mut spans: Vec<f32> = targets
            .iter()
            .map(|t| {
                poser.pose(t, &mut m).unwrap();
                let j = poser.joints().unwrap();
                let px: Vec<[f32; 2]> = j[stgt_core::graph::R_HAND..]
                    .iter()
                    .map(|p| cam.project(*p).0)
                    .collect();
                px.iter()
                    .flat_map(|a| px.iter().map(move |b| (a[0] - b[0]).hypot(a[1] - b[1])))
                    .fold(0.0, f32::max)
            })
            .collect();
        spans.sort_by(f32::total_cmp);
        let median = spans[spans.len() / 2];
        eprintln!(
            "right-hand span at 320x240: median {median:.1} px, min {:.1}",
            spans[0]
        );
        assert!(median >= 40.0, "{median}");
    }

    /// Hundreds of letters: every piece is decoded and every frame drawn and streamed (progress
    /// reaches both totals); frames are not kept, so memory stays that of one image.
    #[test]
    fn a_long_text_streams_with_progress() {
        let dir = tmp("long");
        let text = "Gleis drei Berlin Hauptbahnhof Abfahrt München Köln Düsseldorf ".repeat(6);
        let letters = text.chars().filter(|c| c.is_alphabetic()).count();
        assert!(letters >= 300, "{letters}");
        let mut a = args(&text, &dir);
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
