//! In-memory training data, shared by `data` (which builds and loads it) and `train`/`eval` (which use it).
//!
//! On disk a data set is a directory: `manifest.json` plus `{train,dev,test}/<id>.pose`, each `.pose` in
//! the 50-joint layout of `stgt_core::graph`, already normalised (neck at origin, unit shoulder width).
//!
//! [`Dataset::save_with`] writes the whole directory into a hidden sibling (`.NAME.XXXXXX.partial`)
//! and swaps it into place in one step (Linux: `renameat2` with `RENAME_EXCHANGE`), so a reader sees
//! the old data set or the new one, never a mix, and a failed write leaves the old one untouched. It
//! replaces only a missing or empty folder or a data set of ours holding nothing but what it writes
//! ([`check_replaceable`]); [`DirLock`] keeps two writers of one directory apart.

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
use std::ffi::OsString;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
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
    /// The directory is written whole into a hidden sibling and swapped into place (module doc); on
    /// any error the sibling is removed and `dir` is as it was. `dir` must pass
    /// [`check_replaceable`]; a caller that may race another writer holds a [`DirLock`].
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
        check_replaceable(dir)?;
        let place = Place::of(dir)?;
        std::fs::create_dir_all(&place.parent)
            .with_context(|| format!("creating {}", place.parent.display()))?;
        // Same parent, so the swap is a rename within one file system.
        let staging = tempfile::Builder::new()
            .prefix(&place.prefix())
            .suffix(PARTIAL)
            .tempdir_in(&place.parent)
            .with_context(|| format!("creating a staging folder for {}", dir.display()))?;
        // A caught signal removes it (output's list); an error drops it, which removes it too.
        let staged = staging.path().to_path_buf();
        crate::output::track(&staged);
        let written = self.write_into(&staged, recipe, meta).and_then(|()| {
            for name in SPLITS {
                sync_dir(&staged.join(name));
            }
            sync_dir(&staged);
            // Again: something may have appeared in `dir` while this one was written.
            check_replaceable(dir)
        });
        let swapped = written.and_then(|()| swap_in(staging, &place, dir));
        crate::output::untrack(&staged);
        swapped?;
        sync_dir(&place.parent);
        Ok(())
    }

    /// Writes the files of the data set into the (new, empty) folder `dir`, the manifest last.
    fn write_into(
        &self,
        dir: &Path,
        recipe: &serde_json::Value,
        meta: &HashMap<String, serde_json::Value>,
    ) -> Result<()> {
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

/// Suffix of the staging folders beside a data-set directory, as of `output`'s temporaries.
const PARTIAL: &str = ".partial";

/// Where a data-set directory really lives: a link to a folder is followed, so the staging folder
/// and the lock sit beside the real folder, on its file system, and the link itself stays.
#[derive(Debug)]
struct Place {
    dir: PathBuf,
    parent: PathBuf,
    name: OsString,
}

impl Place {
    fn of(dir: &Path) -> Result<Place> {
        let real = match std::fs::symlink_metadata(dir) {
            Ok(_) => std::fs::canonicalize(dir)
                .with_context(|| format!("resolving {}", dir.display()))?,
            Err(e) if e.kind() == ErrorKind::NotFound => dir.to_path_buf(),
            Err(e) => return Err(e).with_context(|| format!("reading {}", dir.display())),
        };
        let name = real
            .file_name()
            .with_context(|| format!("{} names no folder to write", dir.display()))?
            .to_os_string();
        let parent = match real.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Place {
            dir: real,
            parent,
            name,
        })
    }

    /// `.NAME.`: the start of this directory's staging folders.
    fn prefix(&self) -> String {
        format!(".{}.", self.name.to_string_lossy())
    }

    /// A staging folder of this directory that a killed writer left behind (or an old data set
    /// a failed clean-up left after the swap).
    fn is_staging(&self, name: &std::ffi::OsStr) -> bool {
        name.to_str().is_some_and(|n| {
            n.len() > self.prefix().len() + PARTIAL.len()
                && n.starts_with(&self.prefix())
                && n.ends_with(PARTIAL)
        })
    }
}

/// The entries of a folder, with their types (links not followed).
fn entries(dir: &Path) -> Result<Vec<(OsString, std::fs::FileType)>> {
    let read = || -> std::io::Result<Vec<_>> {
        std::fs::read_dir(dir)?
            .map(|e| e.and_then(|e| Ok((e.file_name(), e.file_type()?))))
            .collect()
    };
    let mut v = read().with_context(|| format!("reading {}", dir.display()))?;
    v.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(v)
}

/// A hidden temporary that an interrupted [`crate::output`] write of `file` leaves (`.file.XXXXXX.partial`).
fn is_partial_of(name: &std::ffi::OsStr, file: Option<&str>) -> bool {
    name.to_str().is_some_and(|n| {
        n.starts_with('.') && n.ends_with(PARTIAL) && file.is_none_or(|f| n[1..].starts_with(f))
    })
}

/// Refuses a `dir` that [`Dataset::save_with`] must not replace: replacing deletes everything in
/// it, so it must be missing, empty, or a data set of ours (its manifest reads with
/// [`Dataset::manifest`]) holding only what a save writes: `manifest.json`, the split folders of
/// `.pose` files, and the hidden temporaries an interrupted write leaves.
pub fn check_replaceable(dir: &Path) -> Result<()> {
    let place = Place::of(dir)?;
    let shown = dir.display();
    let meta = match std::fs::symlink_metadata(&place.dir) {
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(()),
        r => r.with_context(|| format!("reading {shown}"))?,
    };
    ensure!(
        meta.is_dir(),
        "refusing to write the data set {shown}: it is a file, not a folder"
    );
    let top = entries(&place.dir)?;
    let Some((first, _)) = top.first() else {
        return Ok(());
    };
    // A regular file only: a link to `/dev/zero` must not be read.
    if !top.iter().any(|(n, ty)| n == MANIFEST && ty.is_file()) {
        bail!(
            "refusing to replace {shown}: it is not empty ({} is there) and has no {MANIFEST} file of a data set",
            first.to_string_lossy()
        );
    }
    if let Err(e) = Dataset::manifest(&place.dir) {
        bail!("refusing to replace {shown}: it is not a data set of ours ({e:#})");
    }
    let stranger = |what: &str| {
        anyhow::anyhow!(
            "refusing to replace {shown}: {what} is not part of a data set, and replacing the folder would delete it"
        )
    };
    for (name, ty) in &top {
        let n = name.to_string_lossy();
        if (name == MANIFEST || is_partial_of(name, Some(MANIFEST))) && ty.is_file() {
            continue;
        }
        if !(SPLITS.iter().any(|s| name == *s) && ty.is_dir()) {
            return Err(stranger(&n));
        }
        for (inner, ty) in entries(&place.dir.join(name))? {
            let pose = Path::new(&inner).extension().is_some_and(|e| e == "pose");
            if !(ty.is_file() && (pose || is_partial_of(&inner, None))) {
                return Err(stranger(&format!("{n}/{}", inner.to_string_lossy())));
            }
        }
    }
    Ok(())
}

/// The right to write one data-set directory: an advisory lock on `.NAME.lock` beside it, held
/// until dropped, so two writers never interleave. The lock file stays: removing it would let a
/// third writer lock a fresh file while the second still holds the old one.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
}

impl DirLock {
    /// Takes the lock of `dir` (creating its parent folder), refusing at once when another
    /// process holds it. Holding it, removes the staging folders of `dir` that an interrupted
    /// writer left (SIGKILL, or a signal before they could be removed).
    pub fn take(dir: &Path) -> Result<DirLock> {
        let place = Place::of(dir)?;
        std::fs::create_dir_all(&place.parent)
            .with_context(|| format!("creating {}", place.parent.display()))?;
        let path = place
            .parent
            .join(format!(".{}.lock", place.name.to_string_lossy()));
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("creating the lock file {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                bail!("another data build is writing {}", dir.display())
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("locking {}", path.display()));
            }
        }
        for (name, ty) in entries(&place.parent)? {
            if ty.is_dir() && place.is_staging(&name) {
                let p = place.parent.join(&name);
                std::fs::remove_dir_all(&p).with_context(|| {
                    format!("removing {}, left by an interrupted write", p.display())
                })?;
            }
        }
        Ok(DirLock { _file: file })
    }
}

/// Puts the finished `staging` folder at `place.dir` in one step; the old folder, if any, is
/// removed after.
fn swap_in(staging: tempfile::TempDir, place: &Place, shown: &Path) -> Result<()> {
    if std::fs::symlink_metadata(&place.dir).is_err() {
        std::fs::rename(staging.path(), &place.dir).with_context(|| {
            format!(
                "renaming {} to {}",
                staging.path().display(),
                shown.display()
            )
        })?;
        let _ = staging.keep();
        return Ok(());
    }
    exchange(staging.path(), &place.dir).with_context(|| {
        format!(
            "swapping {} into {}",
            staging.path().display(),
            shown.display()
        )
    })?;
    // The staging name now holds the old data set; the new one is in place whatever follows.
    let old = staging.path().to_path_buf();
    if let Err(e) = staging.close() {
        eprintln!(
            "warning: {} is written, but its old contents at {} could not be removed: {e}",
            shown.display(),
            old.display()
        );
    }
    Ok(())
}

/// Swaps the folders `a` and `b` atomically.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    match rename_exchange(a, b) {
        // A file system or kernel without RENAME_EXCHANGE.
        Err(e)
            if matches!(
                e.raw_os_error(),
                Some(libc::EINVAL | libc::ENOSYS | libc::EOPNOTSUPP)
            ) =>
        {
            exchange_by_renames(a, b)
        }
        r => r,
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    exchange_by_renames(a, b)
}

#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn rename_exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let a = std::ffi::CString::new(a.as_os_str().as_bytes())?;
    let b = std::ffi::CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: both pointers are NUL-terminated strings that outlive the call, which only reads
    // them; AT_FDCWD resolves relative paths as std's own calls do.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// [`exchange`] where the file system cannot: `b` moves aside, `a` takes its name and the old
/// folder takes `a`'s. Between the first two renames `b` is absent, never a mix of both.
fn exchange_by_renames(a: &Path, b: &Path) -> std::io::Result<()> {
    let mut aside = a.as_os_str().to_os_string();
    aside.push("-old.partial");
    let aside = PathBuf::from(aside);
    std::fs::rename(b, &aside)?;
    if let Err(e) = std::fs::rename(a, b) {
        let _ = std::fs::rename(&aside, b);
        return Err(e);
    }
    if std::fs::rename(&aside, a).is_err() {
        let _ = std::fs::remove_dir_all(&aside);
    }
    Ok(())
}

/// Flushes a folder's entries to disk, so a power cut after the swap cannot undo its renames.
/// Best effort: some file systems refuse to sync a folder, and correctness does not rest on it.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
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

    fn sample(id: &str, frames: usize) -> Sample {
        Sample {
            id: id.into(),
            glosses: vec!["A".into()],
            frames: vec![[[0.5; 3]; JOINTS]; frames],
            confidence: vec![[1.0; JOINTS]; frames],
        }
    }

    fn set(ids: &[&str]) -> Dataset {
        Dataset {
            fps: 25.0,
            train: ids.iter().map(|id| sample(id, 3)).collect(),
            dev: vec![sample("dev", 2)],
            test: vec![sample("test", 2)],
        }
    }

    /// Every file and folder under `dir`, relative, with the bytes of each file.
    fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
        let mut out = BTreeMap::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                let ty = std::fs::symlink_metadata(&p).unwrap().file_type();
                if ty.is_symlink() {
                    let to = std::fs::read_link(&p).unwrap();
                    out.insert(rel, Some(to.into_os_string().into_encoded_bytes()));
                } else if ty.is_dir() {
                    todo.push(p);
                    out.insert(rel, None);
                } else {
                    out.insert(rel, Some(std::fs::read(&p).unwrap()));
                }
            }
        }
        out
    }

    fn names(dir: &Path) -> Vec<String> {
        entries(dir)
            .unwrap()
            .into_iter()
            .map(|(n, _)| n.to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn a_save_that_fails_midway_leaves_the_old_set_byte_identical() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("set");
        set(&["a", "b"]).save(&dir).unwrap();
        let before = snapshot(&dir);
        // Train is written, then a broken test sample stops the save.
        let mut broken = set(&["a", "c"]);
        broken.train[0].frames.push([[9.0; 3]; JOINTS]);
        broken.train[0].confidence.push([1.0; JOINTS]);
        broken.test[0].confidence.pop();
        let e = format!("{:#}", broken.save(&dir).unwrap_err());
        assert!(e.contains("confidence rows"), "{e}");
        assert_eq!(snapshot(&dir), before);
        assert_eq!(names(tmp.path()), ["set"], "no staging folder stays");
        assert_eq!(Dataset::load(&dir).unwrap(), set(&["a", "b"]));
    }

    #[test]
    fn a_save_replaces_the_old_set_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("set");
        set(&["a", "b"]).save(&dir).unwrap();
        set(&["c"]).save(&dir).unwrap();
        assert_eq!(Dataset::load(&dir).unwrap(), set(&["c"]));
        assert_eq!(
            names(&dir.join("train")),
            ["c.pose"],
            "a's and b's files are gone"
        );
        assert_eq!(names(tmp.path()), ["set"]);
        // An empty folder is as good as a missing one.
        let empty = tmp.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        set(&["d"]).save(&empty).unwrap();
        assert_eq!(Dataset::load(&empty).unwrap(), set(&["d"]));
    }

    #[cfg(unix)]
    #[test]
    fn a_link_to_a_set_stays_a_link() {
        let tmp = tempfile::tempdir().unwrap();
        let real = tmp.path().join("real");
        set(&["a"]).save(&real).unwrap();
        let link = tmp.path().join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        set(&["b"]).save(&link).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        assert_eq!(Dataset::load(&real).unwrap(), set(&["b"]));
        assert_eq!(names(tmp.path()), ["link", "real"]);
    }

    #[test]
    fn only_a_set_of_ours_holding_only_its_own_files_is_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let refused = |dir: &Path, what: &str| {
            let before = snapshot(dir);
            let e = format!("{:#}", set(&["x"]).save(dir).unwrap_err());
            assert!(
                e.contains(&dir.display().to_string()) && e.contains(what),
                "{e}"
            );
            assert!(!e.contains('\n'), "one line: {e}");
            assert_eq!(snapshot(dir), before, "{e}");
        };
        // A web extension: its manifest.json is not ours, and its folders are its own.
        let ext = tmp.path().join("extension");
        std::fs::create_dir_all(ext.join("train")).unwrap();
        std::fs::write(
            ext.join("manifest.json"),
            r#"{"manifest_version": 3, "name": "x"}"#,
        )
        .unwrap();
        std::fs::write(ext.join("train/popup.js"), "alert(1)").unwrap();
        refused(&ext, "not a data set of ours");
        // Files but no manifest.
        let docs = tmp.path().join("docs");
        std::fs::create_dir_all(&docs).unwrap();
        std::fs::write(docs.join("notes.txt"), "mine").unwrap();
        refused(&docs, "notes.txt is there");
        // Our set, with something of the user's in it or in a split folder.
        let ours = tmp.path().join("ours");
        set(&["a"]).save(&ours).unwrap();
        std::fs::write(ours.join("notes.txt"), "mine").unwrap();
        refused(&ours, "notes.txt is not part of a data set");
        std::fs::remove_file(ours.join("notes.txt")).unwrap();
        std::fs::create_dir(ours.join("dev/keep")).unwrap();
        refused(&ours, "dev/keep is not part of a data set");
        std::fs::remove_dir(ours.join("dev/keep")).unwrap();
        // Leftovers of an interrupted write are a set's own.
        std::fs::write(ours.join(".manifest.json.Ab12Cd.partial"), "{").unwrap();
        std::fs::write(ours.join("train/.a.pose.Ab12Cd.partial"), "").unwrap();
        check_replaceable(&ours).unwrap();
        // A file is not a folder.
        let file = tmp.path().join("file");
        std::fs::write(&file, "x").unwrap();
        let e = format!("{:#}", set(&["x"]).save(&file).unwrap_err());
        assert!(e.contains("is a file, not a folder"), "{e}");
        #[cfg(unix)]
        {
            // A split folder that is a link would take its target's files along.
            let linked = tmp.path().join("linked");
            set(&["a"]).save(&linked).unwrap();
            std::fs::remove_dir_all(linked.join("test")).unwrap();
            std::os::unix::fs::symlink(&docs, linked.join("test")).unwrap();
            refused(&linked, "test is not part of a data set");
            // Nor is a manifest that is a link: it is never read.
            let zero = tmp.path().join("zero");
            std::fs::create_dir(&zero).unwrap();
            std::os::unix::fs::symlink("/dev/zero", zero.join(MANIFEST)).unwrap();
            refused(&zero, "no manifest.json file");
        }
    }

    #[test]
    fn a_held_lock_refuses_a_second_writer_and_a_stale_staging_folder_is_swept() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("set");
        let stale = tmp.path().join(".set.Xy12Zw.partial");
        std::fs::create_dir_all(stale.join("train")).unwrap();
        // Another folder's staging, and a file of the same shape, are not this one's.
        let other = tmp.path().join(".other.Xy12Zw.partial");
        std::fs::create_dir(&other).unwrap();
        std::fs::write(tmp.path().join(".set.Ab12Cd.partial"), "").unwrap();
        let lock = DirLock::take(&dir).unwrap();
        assert!(!stale.exists());
        assert!(other.exists() && tmp.path().join(".set.Ab12Cd.partial").exists());
        let e = format!("{:#}", DirLock::take(&dir).unwrap_err());
        assert_eq!(
            e,
            format!("another data build is writing {}", dir.display())
        );
        drop(lock);
        DirLock::take(&dir).unwrap();
    }

    #[test]
    fn the_rename_fallback_swaps_like_the_exchange() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        for (d, f) in [(&a, "new"), (&b, "old")] {
            std::fs::create_dir(d).unwrap();
            std::fs::write(d.join(f), f).unwrap();
        }
        exchange_by_renames(&a, &b).unwrap();
        assert_eq!(names(&a), ["old"]);
        assert_eq!(names(&b), ["new"]);
        exchange(&a, &b).unwrap();
        assert_eq!(names(&a), ["new"]);
        assert_eq!(names(tmp.path()), ["a", "b"]);
    }
}
