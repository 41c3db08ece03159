//! Every file host-tools writes goes through here, so that no command leaves a half-written file
//! under its real name, nor replaces a good file with a broken one.
//!
//! A file is written into a hidden sibling with a unique name (`.NAME.XXXXXX.partial`, same
//! directory so the final rename is atomic) and renamed onto its path only when whole. An error
//! drops the temporary, which removes it; every terminating signal a process can catch
//! ([`TERMINATING`]) removes every live temporary before the process exits (once
//! [`remove_partials_on_signal`] is installed, as `main` does). SIGKILL and SIGSTOP cannot be
//! caught: they leave at most a hidden `.partial`, never a truncated file under the real name. Unique names mean two runs writing one path never mix their bytes: the last
//! rename wins, whole.
//!
//! Only a regular file (or a new path) is replaced that way. A symbolic link is followed and its
//! target written, so the link stays; a FIFO or a character device (`/dev/null`, a terminal) is
//! written through in place, since renaming over it would replace the node itself; a block device
//! or a socket is refused.

mod palette;
pub mod rgb;

use anyhow::{Context, Result};
pub use rgb::{Rgb, RgbImage};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// Temporaries (files and staging folders) not yet renamed into place or removed.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the list leaves it usable: it is only paths.
    LIVE.lock().unwrap_or_else(PoisonError::into_inner)
}

fn forget(path: &Path) {
    live().retain(|p| p != path);
}

/// Adds a temporary made elsewhere (a staging folder) to those a caught signal removes; call
/// [`untrack`] once it is renamed into place or removed.
pub fn track(path: &Path) {
    live().push(path.to_path_buf());
}

/// Takes a temporary added by [`track`] off the list.
pub fn untrack(path: &Path) {
    forget(path);
}

/// The signals whose default action ends the process and which a process can catch: each
/// removes the live temporaries first. SIGPIPE is not among them: see [`remove_partials_on_signal`].
#[cfg(unix)]
pub const TERMINATING: [i32; 11] = {
    use signal_hook::consts::signal::*;
    [
        SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2, SIGALRM, SIGXFSZ, SIGXCPU, SIGVTALRM,
        SIGPROF,
    ]
};

/// Installs the handling of [`TERMINATING`]: a thread that, on the first of them, removes every
/// live temporary and exits with 128 + the signal's number (130 for SIGINT), as a shell reports a
/// command the signal ended. SIGPIPE gets its default action back (Rust starts a program with it
/// ignored): a closed stdout (`| head`) then ends the command quietly with status 141 instead of a
/// panic in the next `println!`. Only stdout, stderr or a FIFO output can raise it, none of which
/// has a temporary.
#[cfg(unix)]
pub fn remove_partials_on_signal() -> Result<()> {
    let mut signals = signal_hook::iterator::Signals::new(TERMINATING)
        .context("installing the signal handlers")?;
    std::thread::Builder::new()
        .name("signals".to_string())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until exit, so no rename can slip in between the sweep and the exit.
                let live = live();
                for p in live.iter() {
                    let _ = std::fs::remove_file(p).or_else(|_| std::fs::remove_dir_all(p));
                }
                let name = signal_hook::low_level::signal_name(signal).unwrap_or("a signal");
                eprintln!("host-tools: stopped by {name}; partial outputs removed");
                std::process::exit(128 + signal);
            }
        })
        .context("starting the signal thread")?;
    #[allow(unsafe_code)]
    // SAFETY: setting SIGPIPE's disposition to its default touches no Rust state; it runs at
    // start-up before any output is written.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    Ok(())
}

/// Elsewhere: Ctrl-C alone is not routed here, so nothing to install.
#[cfg(not(unix))]
pub fn remove_partials_on_signal() -> Result<()> {
    Ok(())
}

/// The folder `path` will live in (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.to_path_buf(),
        None => PathBuf::from("."),
    }
}

/// Creates the folder `path` will live in, for outputs whose folder is theirs to make (drawn
/// frames, exports); a data file into a missing folder is an error instead.
pub fn create_parent(path: &Path) -> Result<()> {
    let dir = parent_dir(path);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))
}

/// A builder for the temporaries of `path` (`.NAME.XXXXXX.partial`) with the permissions a plain
/// `File::create` or `create_dir` gives (`mode` less the umask), not tempfile's owner-only
/// default: outputs are meant to be read by others, as they were before the rename.
fn temporary<'a>(prefix: &'a str, mode: u32) -> tempfile::Builder<'a, 'static> {
    let mut b = tempfile::Builder::new();
    b.prefix(prefix).suffix(".partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(mode));
    }
    #[cfg(not(unix))]
    let _ = mode;
    b
}

/// `.NAME.` for the temporaries of `path`.
fn hidden_prefix(path: &Path) -> Result<String> {
    let name = path
        .file_name()
        .with_context(|| format!("{} has no file name", path.display()))?;
    Ok(format!(".{}.", name.to_string_lossy()))
}

/// A file being written: bytes go to a unique hidden temporary beside `path`, which
/// [`AtomicFile::commit`] renames onto `path`. Dropped uncommitted, it removes the temporary.
/// A FIFO or character device at `path` is written through instead (see the module doc).
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    /// `None` only inside [`AtomicFile::commit`].
    sink: Option<Sink>,
}

#[derive(Debug)]
enum Sink {
    /// A regular file: written whole, then renamed into place.
    Temporary(tempfile::NamedTempFile),
    /// A FIFO or character device: written in place.
    Through(File),
}

impl Sink {
    fn file(&self) -> &File {
        match self {
            Sink::Temporary(t) => t.as_file(),
            Sink::Through(f) => f,
        }
    }
}

/// What is at an output path, for [`AtomicFile::create`].
enum Existing {
    /// Nothing, or a regular file: replace it atomically.
    Replace(PathBuf),
    /// A FIFO or character device: write through.
    Through,
}

/// Where the bytes for `path` go, following symbolic links (a dangling one to the path it names).
fn resolve(path: &Path) -> Result<Existing> {
    let mut at = path.to_path_buf();
    // A chain longer than the kernel's own limit (40) is a loop.
    for _ in 0..40 {
        let Ok(meta) = std::fs::symlink_metadata(&at) else {
            return Ok(Existing::Replace(at));
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let target = std::fs::read_link(&at)
                .with_context(|| format!("reading the symbolic link {}", at.display()))?;
            at = parent_dir(&at).join(target);
            continue;
        }
        if kind.is_dir() {
            anyhow::bail!("{} is a directory, not a file", path.display());
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if kind.is_fifo() || kind.is_char_device() {
                return Ok(Existing::Through);
            }
            if kind.is_block_device() || kind.is_socket() {
                anyhow::bail!(
                    "{} is a {}: refusing to write an output into it",
                    path.display(),
                    if kind.is_socket() {
                        "socket"
                    } else {
                        "block device"
                    }
                );
            }
        }
        return Ok(Existing::Replace(at));
    }
    anyhow::bail!("{}: too many levels of symbolic links", path.display())
}

impl AtomicFile {
    /// Starts writing `path`; its folder must exist.
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let target = match resolve(path)? {
            Existing::Through => {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("opening {} for writing", path.display()))?;
                return Ok(AtomicFile {
                    path: path.to_path_buf(),
                    sink: Some(Sink::Through(f)),
                });
            }
            Existing::Replace(target) => target,
        };
        let dir = parent_dir(&target);
        // Registered while the lock is held, so a signal cannot land between create and register.
        let prefix = hidden_prefix(&target)?;
        let mut live = live();
        let tmp = temporary(&prefix, 0o666)
            .tempfile_in(&dir)
            .with_context(|| format!("creating a temporary file for {}", path.display()))?;
        live.push(tmp.path().to_path_buf());
        Ok(AtomicFile {
            path: target,
            sink: Some(Sink::Temporary(tmp)),
        })
    }

    fn open_file(&self) -> std::io::Result<&File> {
        self.sink
            .as_ref()
            .map(Sink::file)
            .ok_or_else(|| std::io::Error::other("the file was already committed"))
    }

    /// A second handle to the temporary, for writers that must own theirs.
    fn handle(&self) -> Result<File> {
        self.sink
            .as_ref()
            .context("the file was already committed")?
            .file()
            .try_clone()
            .with_context(|| format!("writing {}", self.path.display()))
    }

    /// The path this file will have once committed (a symbolic link's target).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes to disk and renames the temporary onto the path.
    pub fn commit(mut self) -> Result<()> {
        let path = std::mem::take(&mut self.path);
        let tmp = match self.sink.take().context("the temporary file is gone")? {
            Sink::Temporary(tmp) => tmp,
            // A FIFO or device has nothing to sync or rename.
            Sink::Through(f) => {
                return (&f)
                    .flush()
                    .with_context(|| format!("writing {}", path.display()));
            }
        };
        let synced = tmp.as_file().sync_all();
        // Held through the rename, so a signal sees the temporary either listed or renamed.
        let mut live = live();
        let tmp_path = tmp.path().to_path_buf();
        live.retain(|p| *p != tmp_path);
        // On either failure dropping the temporary (or the error that owns it) removes the file.
        synced.with_context(|| format!("writing {}", path.display()))?;
        tmp.persist(&path)
            .map(drop)
            .map_err(|e| e.error)
            .with_context(|| format!("renaming {} to {}", tmp_path.display(), path.display()))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // The error path (a commit has taken the temporary): dropping it removes the file.
        if let Some(Sink::Temporary(tmp)) = &self.sink {
            forget(tmp.path());
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.open_file()?.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.open_file()?.flush()
    }
}

/// `--out` of an animation, chosen by its name: `.gif` (256 colours a frame) or `.png`/`.apng` (an
/// animated PNG in full colour); any other name is refused rather than given a false one. A clap
/// value parser.
pub fn animation_path(s: &str) -> std::result::Result<PathBuf, String> {
    named_for(
        s,
        &["gif", "png", "apng"],
        "an animated GIF (*.gif) or an animated PNG (*.png, *.apng)",
    )
}

/// `--gltf`: the export is binary glTF, so the name must end `.glb` (a `.gltf` is the JSON form).
pub fn glb_path(s: &str) -> std::result::Result<PathBuf, String> {
    named_for(s, &["glb"], "a binary glTF (*.glb)")
}

/// `s` as a path whose extension is one of `exts` (any case), or a FIFO or device already there: a
/// stream (`/dev/null`, a pipe) has no name to check and is written through (as a GIF).
fn named_for(s: &str, exts: &[&str], what: &str) -> std::result::Result<PathBuf, String> {
    let path = PathBuf::from(s);
    let named = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)));
    let stream = std::fs::metadata(&path).is_ok_and(|m| !m.is_file() && !m.is_dir());
    if named || stream {
        Ok(path)
    } else {
        Err(format!("this writes {what}: name the file so"))
    }
}

/// Refuses an output path that is a directory or the same file as one of `inputs` (through any
/// spelling, symbolic or hard link), before anything is read or written: writing it would destroy
/// the input. An input that is a folder (a checkpoint, a corpus) protects every file inside it.
/// An output that does not exist yet cannot be an input.
pub fn check_output<P: AsRef<Path>>(out: &Path, inputs: &[P]) -> Result<()> {
    let Ok(o) = std::fs::metadata(out) else {
        return Ok(());
    };
    anyhow::ensure!(
        !o.is_dir(),
        "{} is a directory, not an output file",
        out.display()
    );
    let real_out = std::fs::canonicalize(out).ok();
    for input in inputs {
        let input = input.as_ref();
        let inside = std::fs::metadata(input).is_ok_and(|i| i.is_dir())
            && matches!((&real_out, std::fs::canonicalize(input)), (Some(o), Ok(d)) if o.starts_with(&d));
        if inside {
            anyhow::bail!(
                "refusing to write {}: it is inside the input folder {}",
                out.display(),
                input.display()
            );
        }
        if std::fs::metadata(input).is_ok_and(|i| same_file(&o, &i, out, input)) {
            anyhow::bail!(
                "refusing to write {}: it is the input {}",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata, _: &Path, _: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    (a.dev(), a.ino()) == (b.dev(), b.ino())
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata, a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

/// [`check_output`] for each of `outputs`, and refuses two outputs that are one path (the second
/// write would replace the first).
pub fn check_outputs<P: AsRef<Path>, Q: AsRef<Path>>(outputs: &[Q], inputs: &[P]) -> Result<()> {
    for (k, out) in outputs.iter().enumerate() {
        let out = out.as_ref();
        check_output(out, inputs)?;
        for other in &outputs[..k] {
            let other = other.as_ref();
            let same = other == out
                || matches!(
                    (std::fs::metadata(other), std::fs::metadata(out)),
                    (Ok(a), Ok(b)) if same_file(&a, &b, other, out)
                );
            // A character device (`/dev/null`) takes any number of writers.
            #[cfg(unix)]
            let same = same
                && !std::fs::metadata(out)
                    .is_ok_and(|m| std::os::unix::fs::FileTypeExt::is_char_device(&m.file_type()));
            anyhow::ensure!(
                !same,
                "refusing to write {} twice: it is given for two outputs",
                out.display()
            );
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically; its folder must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    f.commit()
}

/// An endlessly looping GIF encoded frame by frame into an [`AtomicFile`], so memory stays one
/// frame whatever the clip's length. Each frame has its own palette (`palette::quantize`, which
/// keeps the lips). GIF delays are whole centiseconds: 12.5 and 25 fps are exact, 30 fps plays at
/// 1/0.03.
pub struct GifSink {
    file: AtomicFile,
    /// Started at the first frame, which gives the size.
    enc: Option<gif::Encoder<BufWriter<File>>>,
    delay: u16,
}

impl std::fmt::Debug for GifSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GifSink({})", self.file.path().display())
    }
}

/// `fps` checked for a sink writing `path`.
fn frame_rate(path: &Path, fps: f32) -> Result<()> {
    anyhow::ensure!(
        fps.is_finite() && fps > 0.0,
        "{}: frame rate {fps} is not positive",
        path.display()
    );
    Ok(())
}

impl GifSink {
    /// Starts `path` at `fps` (creating its folder).
    pub fn create(path: &Path, fps: f32) -> Result<GifSink> {
        frame_rate(path, fps)?;
        create_parent(path)?;
        Ok(GifSink {
            file: AtomicFile::create(path)?,
            enc: None,
            delay: (100.0 / fps).round().clamp(1.0, f32::from(u16::MAX)) as u16,
        })
    }

    /// Appends one frame.
    pub fn push(&mut self, frame: &RgbImage) -> Result<()> {
        let what = || format!("writing {}", self.file.path().display());
        let (w, h) = (
            u16::try_from(frame.width()).with_context(what)?,
            u16::try_from(frame.height()).with_context(what)?,
        );
        if self.enc.is_none() {
            let out = BufWriter::new(self.file.handle()?);
            let mut enc = gif::Encoder::new(out, w, h, &[]).with_context(what)?;
            enc.set_repeat(gif::Repeat::Infinite).with_context(what)?;
            self.enc = Some(enc);
        }
        let (colours, pixels) = palette::quantize(frame);
        let mut f = gif::Frame::from_palette_pixels(w, h, pixels, colours, None);
        f.delay = self.delay;
        self.enc
            .as_mut()
            .context("the GIF encoder is gone")?
            .write_frame(&f)
            .with_context(what)
    }

    /// Writes the trailer and renames the GIF into place.
    pub fn finish(self) -> Result<()> {
        let GifSink { file, enc, .. } = self;
        let what = || format!("writing {}", file.path().display());
        let enc = enc.with_context(|| format!("{}: no frame to write", file.path().display()))?;
        enc.into_inner()
            .with_context(what)?
            .flush()
            .with_context(what)?;
        file.commit()
    }
}

/// An endlessly looping animated PNG (APNG): every frame in full colour, for players that read
/// it (browsers do; a viewer without APNG shows the first frame, the rest pose). The frame count
/// is written first, so it is given at the start.
pub struct ApngSink {
    file: AtomicFile,
    png: Option<png::Writer<BufWriter<File>>>,
    /// Frames still due, and their size and rate, until the first frame starts the writer.
    frames: u32,
    fps: f32,
}

impl std::fmt::Debug for ApngSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApngSink({})", self.file.path().display())
    }
}

impl ApngSink {
    /// Starts `path` for `frames` frames at `fps` (creating its folder).
    pub fn create(path: &Path, fps: f32, frames: usize) -> Result<ApngSink> {
        frame_rate(path, fps)?;
        let frames = u32::try_from(frames)
            .ok()
            .filter(|&n| n > 0)
            .with_context(|| format!("{}: {frames} frames", path.display()))?;
        create_parent(path)?;
        Ok(ApngSink {
            file: AtomicFile::create(path)?,
            png: None,
            frames,
            fps,
        })
    }

    /// Appends one frame.
    pub fn push(&mut self, frame: &RgbImage) -> Result<()> {
        let what = || format!("writing {}", self.file.path().display());
        if self.png.is_none() {
            let out = BufWriter::new(self.file.handle()?);
            let mut enc = png::Encoder::new(out, frame.width(), frame.height());
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_animated(self.frames, 0).with_context(what)?;
            // The delay as a fraction of a second: 100 / (100 · fps).
            let den = (self.fps * 100.0).round().clamp(1.0, f32::from(u16::MAX)) as u16;
            enc.set_frame_delay(100, den).with_context(what)?;
            self.png = Some(enc.write_header().with_context(what)?);
        }
        self.png
            .as_mut()
            .context("the PNG writer is gone")?
            .write_image_data(frame.as_raw())
            .with_context(what)
    }

    /// Ends the file (every announced frame must have been pushed) and renames it into place.
    pub fn finish(self) -> Result<()> {
        let ApngSink { file, png, .. } = self;
        let what = || format!("writing {}", file.path().display());
        let png = png.with_context(|| format!("{}: no frame to write", file.path().display()))?;
        png.finish().with_context(what)?;
        file.commit()
    }
}

/// The animation a `--out` path asks for, by its extension.
#[derive(Debug)]
pub enum AnimationSink {
    /// `.gif`.
    Gif(GifSink),
    /// `.png` or `.apng`.
    Apng(ApngSink),
}

impl AnimationSink {
    /// Starts `path` ([`animation_path`] has checked its name) for `frames` frames at `fps`.
    pub fn create(path: &Path, fps: f32, frames: usize) -> Result<AnimationSink> {
        Ok(if is_apng(path) {
            AnimationSink::Apng(ApngSink::create(path, fps, frames)?)
        } else {
            AnimationSink::Gif(GifSink::create(path, fps)?)
        })
    }

    /// Appends one frame.
    pub fn push(&mut self, frame: &RgbImage) -> Result<()> {
        match self {
            AnimationSink::Gif(g) => g.push(frame),
            AnimationSink::Apng(a) => a.push(frame),
        }
    }

    /// Finishes the file and renames it into place.
    pub fn finish(self) -> Result<()> {
        match self {
            AnimationSink::Gif(g) => g.finish(),
            AnimationSink::Apng(a) => a.finish(),
        }
    }
}

fn is_apng(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("apng"))
}

/// `DIR/frame_0000.png`, … staged in a hidden sibling folder and moved into `DIR` by
/// [`PngSink::finish`], so an interrupted run leaves no frame behind (nor a 0-byte one), and
/// frames of an earlier, longer clip beyond this one's end are removed.
#[derive(Debug)]
pub struct PngSink {
    dir: PathBuf,
    staging: Option<tempfile::TempDir>,
    next: usize,
}

impl PngSink {
    /// Creates `dir` if missing (so an unusable folder fails before any drawing).
    pub fn create(dir: &Path) -> Result<PngSink> {
        let parent = parent_dir(dir);
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let prefix = hidden_prefix(dir)?;
        let mut live = live();
        let staging = temporary(&prefix, 0o777)
            .tempdir_in(&parent)
            .with_context(|| format!("creating a staging folder for {}", dir.display()))?;
        live.push(staging.path().to_path_buf());
        Ok(PngSink {
            dir: dir.to_path_buf(),
            staging: Some(staging),
            next: 0,
        })
    }

    fn staging(&self) -> Result<&Path> {
        Ok(self
            .staging
            .as_ref()
            .context("the PNG staging folder is gone")?
            .path())
    }

    /// Writes the next frame into the staging folder.
    pub fn push(&mut self, frame: &RgbImage) -> Result<()> {
        let p = self.staging()?.join(frame_name(self.next));
        frame.save_png(&p).with_context(|| {
            format!("writing {}", self.dir.join(frame_name(self.next)).display())
        })?;
        self.next += 1;
        Ok(())
    }

    /// Moves the frames into the folder (each rename atomic) and removes stale later frames.
    pub fn finish(mut self) -> Result<()> {
        let staging = self.staging()?.to_path_buf();
        for i in 0..self.next {
            let to = self.dir.join(frame_name(i));
            std::fs::rename(staging.join(frame_name(i)), &to)
                .with_context(|| format!("writing {}", to.display()))?;
        }
        for i in self.next.. {
            let stale = self.dir.join(frame_name(i));
            if std::fs::remove_file(&stale).is_err() {
                break;
            }
        }
        if let Some(s) = self.staging.take() {
            forget(s.path());
            s.close()
                .with_context(|| format!("removing {}", staging.display()))?;
        }
        Ok(())
    }
}

impl Drop for PngSink {
    fn drop(&mut self) {
        if let Some(s) = &self.staging {
            forget(s.path());
        }
    }
}

fn frame_name(i: usize) -> String {
    format!("frame_{i:04}.png")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("stgt-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// `x.png` or `x.mp4` once got a GIF under a false name, `--gltf x.gif` a GLB.
    #[test]
    fn an_output_is_named_for_what_it_holds_unless_it_is_a_stream() {
        for good in ["out/a.GIF", "a.png", "a.APNG"] {
            assert_eq!(animation_path(good), Ok(PathBuf::from(good)));
        }
        assert!(is_apng(Path::new("a.png")) && !is_apng(Path::new("a.gif")));
        assert_eq!(glb_path("a.glb"), Ok(PathBuf::from("a.glb")));
        for bad in ["a.mp4", "a.webp", "a", "a.gif.tmp", "gif"] {
            let e = animation_path(bad).unwrap_err();
            assert_eq!(
                e,
                "this writes an animated GIF (*.gif) or an animated PNG (*.png, *.apng): name the \
                 file so"
            );
        }
        assert!(glb_path("a.gif").unwrap_err().contains("*.glb"));
        assert!(glb_path("a.gltf").is_err(), "a .gltf is the JSON form");
        // A FIFO (as /dev/null or a pipe) has no name to check; a folder is not a stream.
        let d = scratch("named");
        let fifo = d.join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.unwrap().success());
        assert_eq!(animation_path(fifo.to_str().unwrap()), Ok(fifo.clone()));
        assert!(animation_path(d.to_str().unwrap()).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_uncommitted_file_leaves_nothing_and_keeps_the_old_one() {
        let d = scratch("drop");
        let p = d.join("a.bin");
        std::fs::write(&p, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"new but unfinished").unwrap();
            assert_eq!(entries(&d).len(), 2, "the temporary sits beside the file");
        }
        assert_eq!(entries(&d), ["a.bin"]);
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert!(live().iter().all(|t| !t.starts_with(&d)));
    }

    #[test]
    fn two_writers_of_one_path_never_mix_their_bytes() {
        let d = scratch("race");
        let p = d.join("a.gif");
        let mut a = AtomicFile::create(&p).unwrap();
        let mut b = AtomicFile::create(&p).unwrap();
        a.write_all(&[b'a'; 1000]).unwrap();
        b.write_all(&[b'b'; 10]).unwrap();
        b.commit().unwrap();
        a.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), vec![b'a'; 1000]);
        assert_eq!(entries(&d), ["a.gif"]);
    }

    #[test]
    fn a_failed_rename_removes_the_temporary() {
        let d = scratch("rename");
        let p = d.join("target");
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"x").unwrap();
        // A non-empty folder appears where the file should go: the rename must fail.
        std::fs::create_dir_all(p.join("inside")).unwrap();
        let e = f.commit().unwrap_err();
        assert!(format!("{e:#}").contains("renaming"), "{e:#}");
        assert_eq!(entries(&d), ["target"]);
    }

    #[cfg(unix)]
    #[test]
    fn outputs_get_the_permissions_of_a_plain_create() {
        use std::os::unix::fs::PermissionsExt;
        let d = scratch("mode");
        let plain = d.join("plain");
        std::fs::write(&plain, b"x").unwrap();
        write_atomic(&d.join("atomic"), b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&d.join("atomic")), mode(&plain));
    }

    #[test]
    fn a_directory_is_not_a_file() {
        let d = scratch("isdir");
        let e = write_atomic(&d, b"x").unwrap_err();
        assert!(format!("{e:#}").contains("is a directory"), "{e:#}");
    }

    #[test]
    fn gif_and_pngs_appear_whole_at_finish_only() {
        let d = scratch("sinks");
        let gif = d.join("clip.gif");
        let pngs = d.join("frames");
        // Frames of an earlier, longer clip.
        std::fs::create_dir_all(&pngs).unwrap();
        for i in 0..5 {
            std::fs::write(pngs.join(frame_name(i)), b"old").unwrap();
        }
        let mut g = GifSink::create(&gif, 12.5).unwrap();
        let mut p = PngSink::create(&pngs).unwrap();
        for i in 0..3u8 {
            let img = RgbImage::from_pixel(8, 6, Rgb([i * 80, 0, 0]));
            g.push(&img).unwrap();
            p.push(&img).unwrap();
        }
        assert!(!gif.exists());
        assert_eq!(std::fs::read(pngs.join(frame_name(0))).unwrap(), b"old");
        p.finish().unwrap();
        g.finish().unwrap();
        assert_eq!(entries(&d), ["clip.gif", "frames"]);
        assert_eq!(
            entries(&pngs),
            ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
        );
        let frames =
            image::codecs::gif::GifDecoder::new(std::io::BufReader::new(File::open(&gif).unwrap()))
                .unwrap();
        use image::AnimationDecoder;
        assert_eq!(frames.into_frames().count(), 3);
        let png = image::open(pngs.join(frame_name(2))).unwrap().to_rgb8();
        assert_eq!(png.get_pixel(0, 0).0, [160, 0, 0]);
    }

    #[test]
    fn abandoned_sinks_leave_nothing() {
        let d = scratch("abandon");
        {
            let mut g = GifSink::create(&d.join("x.gif"), 25.0).unwrap();
            let mut p = PngSink::create(&d.join("png")).unwrap();
            let img = RgbImage::new(4, 4);
            g.push(&img).unwrap();
            p.push(&img).unwrap();
        }
        assert_eq!(entries(&d), ["png"]);
        assert!(entries(&d.join("png")).is_empty());
    }
}
