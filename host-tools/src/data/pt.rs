//! Progressive Transformers (Saunders et al. 2020) data: PHOENIX-2014T as PT preprocessed it.
//!
//! A split is three line-aligned text files sharing a prefix (`train.skels`, `train.gloss`,
//! `train.files`): line i of each describes sequence i.
//! - `.skels`: all frames of a sequence on one line, space-separated; each frame is 151 values, the
//!   50 joints × (x, y, z) in our joint order (docs/DESIGN.md §3 took the layout from PT) followed
//!   by PT's counter (progress through the sequence, 0 → 1).
//! - `.gloss`: the gloss tokens, space-separated. `.files`: the sequence's name.
//!
//! The 1e-8 padding trick: PT's loader adds 1e-8 to every value it reads (`float(joint) + 1e-8`)
//! because it pads batches with 0.0 and masks its loss with `target != 0`; the shift keeps genuine
//! zeros (the neck sits exactly at the origin in these files) from being taken for padding. The files
//! themselves hold the unshifted values. We keep explicit lengths and confidence instead, so we read
//! the values unchanged, add nothing, and treat every joint as observed (confidence 1), zeros included.
//! Like PT's loader we skip a line whose `.skels` entry has at most one token (an empty sequence).
//! The counter is dropped: training derives it from the length. PHOENIX-2014T is 25 fps.

use crate::dataset::{Dataset, Sample};
use anyhow::{Context, Result, bail, ensure};
use std::path::{Path, PathBuf};
use stgt_core::graph::{FRAME_VALUES, JOINTS};

/// Values per PT frame: 150 joint coordinates, then the counter.
pub const PT_FRAME: usize = FRAME_VALUES + 1;
/// PHOENIX-2014T's frame rate.
pub const PT_FPS: f32 = 25.0;

fn with_ext(prefix: &Path, ext: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn read_lines(path: &Path) -> Result<Vec<String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text.lines().map(str::to_string).collect())
}

/// One split from `prefix.skels`, `prefix.gloss`, `prefix.files`.
pub fn load_split(prefix: &Path) -> Result<Vec<Sample>> {
    let skels_path = with_ext(prefix, "skels");
    let skels = read_lines(&skels_path)?;
    let gloss = read_lines(&with_ext(prefix, "gloss"))?;
    let files = read_lines(&with_ext(prefix, "files"))?;
    ensure!(
        skels.len() == gloss.len() && gloss.len() == files.len(),
        "{}.{{skels,gloss,files}} have {}, {} and {} lines; they must be line-aligned",
        prefix.display(),
        skels.len(),
        gloss.len(),
        files.len()
    );
    let mut out = Vec::with_capacity(skels.len());
    for (i, ((line, g), name)) in skels.iter().zip(&gloss).zip(&files).enumerate() {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        if tokens.len() <= 1 {
            continue;
        }
        if !tokens.len().is_multiple_of(PT_FRAME) {
            bail!(
                "{} line {}: {} values, not a multiple of {PT_FRAME} (150 joint values + counter per frame)",
                skels_path.display(),
                i + 1,
                tokens.len()
            );
        }
        let mut values = Vec::with_capacity(tokens.len());
        for t in &tokens {
            let v: f32 = t.parse().with_context(|| {
                format!(
                    "{} line {}: {t:?} is not a number",
                    skels_path.display(),
                    i + 1
                )
            })?;
            ensure!(
                v.is_finite(),
                "{} line {}: non-finite value {t}",
                skels_path.display(),
                i + 1
            );
            values.push(v);
        }
        let frames = values
            .chunks_exact(PT_FRAME)
            .map(|f| {
                let mut fr = [[0.0; 3]; JOINTS];
                for (j, p) in fr.iter_mut().enumerate() {
                    p.copy_from_slice(&f[3 * j..3 * j + 3]);
                }
                fr
            })
            .collect::<Vec<_>>();
        out.push(Sample {
            id: name.trim().to_string(),
            glosses: g.split_whitespace().map(str::to_string).collect(),
            confidence: vec![[1.0; JOINTS]; frames.len()],
            frames,
        });
    }
    Ok(out)
}

/// `dir/train.*` (required), `dir/dev.*` and `dir/test.*` (each optional as a whole).
pub fn load(dir: &Path) -> Result<Dataset> {
    let split = |name: &str| -> Result<Vec<Sample>> {
        let prefix = dir.join(name);
        if name != "train" && !with_ext(&prefix, "skels").exists() {
            return Ok(Vec::new());
        }
        load_split(&prefix)
    };
    Ok(Dataset {
        fps: PT_FPS,
        train: split("train")?,
        dev: split("dev")?,
        test: split("test")?,
    })
}
