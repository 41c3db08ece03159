//! In-memory training data, shared by `data` (which builds and loads it) and `train`/`eval` (which use it).
//!
//! On disk a data set is a directory: `manifest.json` plus `{train,dev,test}/<id>.pose`, each `.pose` in
//! the 50-joint layout of `stgt_core::graph`, already normalised (neck at origin, unit shoulder width).

use stgt_core::graph::JOINTS;

/// One sign sequence in the 50-joint layout, normalised.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Stable identifier: the word, or the PT file name.
    pub id: String,
    /// Gloss tokens (for fingerspelling: one letter each, e.g. `["B", "E", "R", "L", "I", "N"]`).
    pub glosses: Vec<String>,
    /// Joint positions per frame, in shoulder widths with the neck at the origin.
    pub frames: Vec<[[f32; 3]; JOINTS]>,
    /// Per frame and joint, 1.0 where the position is observed or interpolated, 0.0 where it is
    /// unknown and must be masked out of any loss or metric.
    pub confidence: Vec<[f32; JOINTS]>,
}

/// A data set split by item: test ids never occur in train.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    /// Frames per second of every sample.
    pub fps: f32,
    /// Training samples.
    pub train: Vec<Sample>,
    /// Development samples (model selection).
    pub dev: Vec<Sample>,
    /// Held-out test samples.
    pub test: Vec<Sample>,
}

use crate::pose::{Pose, layout};
use anyhow::{Context, Result, bail, ensure};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;
use stgt_core::graph::JOINT_NAMES;

/// File name of the manifest inside a data-set directory.
pub const MANIFEST: &str = "manifest.json";
/// Split names, in manifest order.
pub const SPLITS: [&str; 3] = ["train", "dev", "test"];
/// Manifest schema version; [`Dataset::load`] rejects others.
pub const MANIFEST_VERSION: u32 = 1;

/// `manifest.json`: what the directory holds, the recipe that built it and one entry per sample.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Always `stgt-dataset`.
    pub format: String,
    /// [`MANIFEST_VERSION`].
    pub version: u32,
    /// Frames per second of every sample.
    pub fps: f32,
    /// Joints per frame (50).
    pub joints: usize,
    /// How to read the coordinates.
    pub coordinates: String,
    /// The settings that built the set (command, seed, jitter, sources); `null` when unknown.
    #[serde(default)]
    pub recipe: serde_json::Value,
    /// `train`, `dev`, `test` → samples.
    pub splits: BTreeMap<String, Vec<Entry>>,
}

/// One sample in the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Entry {
    /// Sample id (the word, or the PT file name).
    pub id: String,
    /// The `.pose` file, relative to the data-set directory.
    pub file: String,
    /// Gloss tokens.
    pub glosses: Vec<String>,
    /// Frames in the file.
    pub frames: usize,
    /// Builder-specific provenance: source clips, their normalisation transforms, jitter.
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub meta: serde_json::Value,
}

/// The coordinate convention written into every manifest.
pub const COORDINATES: &str = "lexicon builds: source image axes (x right, y down, z away from the \
camera), each letter clip's mean neck at the origin and unit mean shoulder width, the transforms back to \
pixels in each entry's meta; Progressive Transformers imports: PT's values unchanged";

impl Sample {
    /// The sample as a one-person 50-joint `.pose` (canvas 0 × 0 × 0: coordinates are normalised).
    pub fn to_pose(&self, fps: f32) -> Pose {
        Pose {
            header: layout::header_50(0, 0, 0),
            fps,
            frames: self.frames.len(),
            people: 1,
            data: self.frames.iter().flatten().flatten().copied().collect(),
            confidence: self.confidence.iter().flatten().copied().collect(),
        }
    }

    /// A sample from a 50-joint `.pose` (first person), checking the layout by point names.
    pub fn from_pose(id: &str, glosses: Vec<String>, pose: &Pose) -> Result<Sample> {
        let c = pose.header.components.first().context("no components")?;
        ensure!(
            pose.header.components.len() == 1
                && c.points
                    .iter()
                    .map(String::as_str)
                    .eq(JOINT_NAMES.iter().copied())
                && pose.dims() == 3,
            "not in the 50-joint layout (expected one component with the points of \
             stgt_core::graph::JOINT_NAMES and XYZC; convert it with `host-tools pose convert`)"
        );
        ensure!(
            pose.people >= 1 || pose.frames == 0,
            "no people in the file"
        );
        let mut frames = Vec::with_capacity(pose.frames);
        let mut confidence = Vec::with_capacity(pose.frames);
        for f in 0..pose.frames {
            let mut fr = [[0.0; 3]; JOINTS];
            let mut cf = [0.0; JOINTS];
            for j in 0..JOINTS {
                fr[j].copy_from_slice(pose.point(f, 0, j));
                cf[j] = pose.conf(f, 0, j);
            }
            frames.push(fr);
            confidence.push(cf);
        }
        Ok(Sample {
            id: id.to_string(),
            glosses,
            frames,
            confidence,
        })
    }
}

/// A file name for an id: path separators and leading dots replaced, so an id never escapes its
/// split directory.
fn file_stem(id: &str) -> String {
    let mut s: String = id
        .chars()
        .map(|c| {
            if matches!(c, '/' | '\\' | ':' | '\0') {
                '_'
            } else {
                c
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        s.insert(0, '_');
    }
    s
}

impl Dataset {
    /// The samples of a split by name (`train`, `dev`, `test`).
    pub fn split(&self, name: &str) -> Option<&[Sample]> {
        match name {
            "train" => Some(&self.train),
            "dev" => Some(&self.dev),
            "test" => Some(&self.test),
            _ => None,
        }
    }

    /// Total frames over all splits.
    pub fn frames(&self) -> usize {
        SPLITS
            .iter()
            .filter_map(|s| self.split(s))
            .flatten()
            .map(|s| s.frames.len())
            .sum()
    }

    /// Write `dir/manifest.json` and `dir/{train,dev,test}/<id>.pose`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        self.save_with(dir, &serde_json::Value::Null, &HashMap::new())
    }

    /// [`Dataset::save`] with a recipe and per-sample provenance (keyed by sample id) in the manifest.
    /// Every file is written atomically and the manifest last, so a reader never sees a manifest
    /// naming files that are not complete.
    pub fn save_with(
        &self,
        dir: &Path,
        recipe: &serde_json::Value,
        meta: &HashMap<String, serde_json::Value>,
    ) -> Result<()> {
        ensure!(
            self.fps > 0.0 && self.fps.is_finite(),
            "fps {} is not positive",
            self.fps
        );
        let mut splits = BTreeMap::new();
        for name in SPLITS {
            let sub = dir.join(name);
            std::fs::create_dir_all(&sub).with_context(|| format!("creating {}", sub.display()))?;
            let mut used = HashSet::new();
            let mut entries = Vec::new();
            for s in self.split(name).unwrap_or_default() {
                ensure!(
                    s.frames.len() == s.confidence.len(),
                    "sample {}: {} frames but {} confidence rows",
                    s.id,
                    s.frames.len(),
                    s.confidence.len()
                );
                let stem = file_stem(&s.id);
                let mut file = format!("{name}/{stem}.pose");
                let mut n = 1;
                while !used.insert(file.clone()) {
                    n += 1;
                    file = format!("{name}/{stem}-{n}.pose");
                }
                s.to_pose(self.fps).write(&dir.join(&file))?;
                entries.push(Entry {
                    id: s.id.clone(),
                    file,
                    glosses: s.glosses.clone(),
                    frames: s.frames.len(),
                    meta: meta.get(&s.id).cloned().unwrap_or_default(),
                });
            }
            splits.insert(name.to_string(), entries);
        }
        let manifest = Manifest {
            format: "stgt-dataset".into(),
            version: MANIFEST_VERSION,
            fps: self.fps,
            joints: JOINTS,
            coordinates: COORDINATES.into(),
            recipe: recipe.clone(),
            splits,
        };
        let json = serde_json::to_string_pretty(&manifest)?;
        crate::output::write_atomic(&dir.join(MANIFEST), json.as_bytes())
    }

    /// Read the manifest of a data-set directory.
    pub fn manifest(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "reading {} (build one with `host-tools data build`)",
                path.display()
            )
        })?;
        let m: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a data-set manifest", path.display()))?;
        if m.format != "stgt-dataset" || m.version != MANIFEST_VERSION {
            bail!(
                "{}: format {:?} version {}, expected stgt-dataset version {MANIFEST_VERSION}",
                path.display(),
                m.format,
                m.version
            );
        }
        ensure!(
            m.joints == JOINTS,
            "{}: {} joints, expected {JOINTS}",
            path.display(),
            m.joints
        );
        Ok(m)
    }

    /// Read a directory written by [`Dataset::save`].
    pub fn load(dir: &Path) -> Result<Dataset> {
        let m = Dataset::manifest(dir)?;
        let mut ds = Dataset {
            fps: m.fps,
            ..Dataset::default()
        };
        for (name, entries) in &m.splits {
            let target = match name.as_str() {
                "train" => &mut ds.train,
                "dev" => &mut ds.dev,
                "test" => &mut ds.test,
                other => bail!("{}: unknown split {other:?}", dir.join(MANIFEST).display()),
            };
            for e in entries {
                // A manifest names files inside its own directory: an absolute path or `..` could
                // make a hostile manifest read any file (`/dev/zero` never ends).
                ensure!(
                    Path::new(&e.file)
                        .components()
                        .all(|c| matches!(c, std::path::Component::Normal(_))),
                    "{}: entry {:?} names {:?}, not a file inside the data-set directory",
                    dir.join(MANIFEST).display(),
                    e.id,
                    e.file
                );
                let path = dir.join(&e.file);
                let pose = Pose::read(&path)?;
                let s = Sample::from_pose(&e.id, e.glosses.clone(), &pose)
                    .with_context(|| format!("{}", path.display()))?;
                ensure!(
                    s.frames.len() == e.frames && pose.fps == m.fps,
                    "{}: {} frames at {} fps, manifest says {} at {}",
                    path.display(),
                    s.frames.len(),
                    pose.fps,
                    e.frames,
                    m.fps
                );
                target.push(s);
            }
        }
        Ok(ds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manifest_entry_outside_the_directory_is_refused_before_it_is_read() {
        let dir = std::env::temp_dir().join(format!("stgt-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for file in ["/dev/zero", "../outside.pose", "a/../../b.pose"] {
            let m = serde_json::json!({
                "format": "stgt-dataset", "version": MANIFEST_VERSION, "fps": 25.0, "joints": 50,
                "coordinates": "", "splits": {"train": [
                    {"id": "W", "file": file, "glosses": ["A"], "frames": 1}
                ]}
            });
            std::fs::write(dir.join(MANIFEST), m.to_string()).unwrap();
            let e = format!("{:#}", Dataset::load(&dir).unwrap_err());
            assert!(
                e.contains("not a file inside the data-set directory"),
                "{file}: {e}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
