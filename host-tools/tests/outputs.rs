//! Outputs under interruption and collision: a run stopped by SIGINT or SIGTERM while it encodes
//! leaves nothing behind (no GIF, no frame, no hidden temporary), and two runs writing one path
//! at once leave one whole GIF.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{BIN, listing, root};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stgt-outputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `sign` of a long text at a large size: encoding takes seconds, long enough to interrupt.
fn slow_sign(dir: &Path) -> Child {
    Command::new(BIN)
        .current_dir(root())
        .args([
            "sign",
            "--text",
            &"BERLIN HAMBURG MUENCHEN KOELN ".repeat(3),
        ])
        .args(["--size", "640x480", "--out"])
        .arg(dir.join("clip.gif"))
        .arg("--png-dir")
        .arg(dir.join("frames"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until a frame has been staged (the run is mid-encoding), or panics after a minute.
fn wait_for_staged_frames(dir: &Path) {
    let start = Instant::now();
    loop {
        let staged = listing(dir)
            .iter()
            .any(|p| p.components().count() == 2 && p.to_string_lossy().contains(".partial"));
        if staged {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no frame staged in a minute"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Sends `signal` (its name and number) mid-encoding: the run must remove its temporaries and exit
/// with 128 + the number.
fn interrupted_run_leaves_nothing(signal: &str, number: i32) {
    let dir = scratch(signal);
    let child = slow_sign(&dir);
    wait_for_staged_frames(&dir);
    let killed = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(128 + number), "{out:?}");
    // `--png-dir` is created up front (so a bad folder fails before any drawing); it stays empty.
    assert_eq!(listing(&dir), [PathBuf::from("frames")], "left behind");
}

#[test]
fn sigterm_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("TERM", 15);
}

#[test]
fn sigint_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("INT", 2);
}

// The signals the first round of fixes missed (they left hidden `.partial` files).
#[test]
fn sigquit_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("QUIT", 3);
}

#[test]
fn sigusr1_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("USR1", 10);
}

#[test]
fn sigalrm_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("ALRM", 14);
}

#[test]
fn sigxfsz_while_encoding_leaves_nothing() {
    interrupted_run_leaves_nothing("XFSZ", 25);
}

#[test]
fn two_renders_to_one_path_leave_one_whole_gif() {
    let dir = scratch("race");
    let clip =
        root().join("tests/fixtures/lexicon/gsg/fs-sts1f3a2eb6d75b93ce23466508bd83b573.pose");
    let out = dir.join("same.gif");
    let run = || {
        Command::new(BIN)
            .args(["render", "--pose"])
            .arg(&clip)
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (run(), run());
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{o:?}");
    }
    assert_eq!(listing(&dir), [PathBuf::from("same.gif")]);
    let gif = std::fs::read(&out).unwrap();
    // One GIF: the header once and the trailer as the last byte (concatenated runs would repeat
    // the header).
    assert!(gif.starts_with(b"GIF89a"));
    assert_eq!(gif.last(), Some(&0x3b));
    assert_eq!(gif.windows(6).filter(|w| *w == b"GIF89a").count(), 1);
}

/// Runs `sign --text BERLIN` into `out` with the true-colour frames in `dir/frames`.
fn sign_berlin(dir: &Path, out: &str) {
    let status = Command::new(BIN)
        .current_dir(root())
        .args(["sign", "--text", "BERLIN", "--out"])
        .arg(dir.join(out))
        .arg("--png-dir")
        .arg(dir.join("frames"))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
}

fn frame_png(dir: &Path, k: usize) -> image::RgbImage {
    image::open(dir.join(format!("frames/frame_{k:04}.png")))
        .unwrap()
        .to_rgb8()
}

/// A lip pixel as the avatar paints it: red well above green (the skin's ratio is about 0.3).
fn lip_red(p: [u8; 3]) -> bool {
    p[0] > 100 && f32::from(p[0] - p[1].min(p[0])) / f32::from(p[0]) >= 0.4
}

/// The GIF's per-frame palette keeps the lips (issue 28): NeuQuant over the raw pixels merged them
/// into the skin in every frame (0 of BERLIN's 704 lip pixels, every 10th frame, stayed lip-red);
/// now 95 % stay lip-red and the median lip pixel is 3 levels off its true colour.
#[test]
fn gif_frames_keep_the_lips() {
    use image::AnimationDecoder;
    let dir = scratch("lips");
    sign_berlin(&dir, "berlin.gif");
    let gif = std::io::BufReader::new(std::fs::File::open(dir.join("berlin.gif")).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(gif)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    let (mut lips, mut kept, mut errors) = (0, 0, Vec::new());
    for k in (0..frames.len()).step_by(10) {
        let truth = frame_png(&dir, k);
        let shown = image::DynamicImage::ImageRgba8(frames[k].buffer().clone()).to_rgb8();
        assert_eq!(truth.dimensions(), shown.dimensions());
        // The face is in the top half of the frame.
        for y in 0..truth.height() / 2 {
            for x in 0..truth.width() {
                let (t, s) = (truth.get_pixel(x, y).0, shown.get_pixel(x, y).0);
                if lip_red(t) {
                    lips += 1;
                    kept += usize::from(lip_red(s));
                    errors.push((0..3).map(|c| t[c].abs_diff(s[c])).max().unwrap_or(0));
                }
            }
        }
    }
    errors.sort_unstable();
    assert!(lips > 300, "{lips} lip pixels: the face is not in view");
    assert!(
        kept * 10 >= lips * 9,
        "{kept} of {lips} lip pixels stay lip-red"
    );
    assert!(
        errors[errors.len() / 2] <= 5,
        "median lip error {}",
        errors[errors.len() / 2]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--out x.png` writes an animated PNG: every frame, in full colour, looping.
#[test]
fn a_png_output_is_an_animated_png_of_every_frame() {
    let dir = scratch("apng");
    sign_berlin(&dir, "berlin.png");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("berlin.png")).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let control = reader.info().animation_control.expect("an APNG");
    let frames = std::fs::read_dir(dir.join("frames")).unwrap().count();
    assert_eq!(control.num_frames as usize, frames);
    assert_eq!(control.num_plays, 0, "loops forever");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    for k in [0, 1] {
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(
            &buf[..info.buffer_size()],
            frame_png(&dir, k).as_raw().as_slice()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
