//! `host-tools sign`: text in, a signing avatar out ([`crate::sign`]), with a progress bar and a
//! one-line report or the JSON summary.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::font::DEFAULT_FONT;
use crate::output;
use crate::sign::{self, DEFAULT_AVATAR, DEFAULT_MODEL};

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
    #[arg(long, required_unless_present = "gltf", value_parser = output::animation_path)]
    pub out: Option<PathBuf>,
    /// Also write the signing avatar as a binary glTF 2.0 (`.glb`) for browser and 3D players:
    /// mesh, skin, vertex colours and the same IK's bone rotations per frame.
    #[arg(long, value_parser = output::glb_path)]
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
    /// Draw the text under the avatar, the letter being signed in yellow and underlined (in the
    /// animation and the PNGs; a text wider than the image scrolls with the signing).
    #[arg(long)]
    pub caption: bool,
    /// The caption font (`host-tools import-font` makes one); the bundled one covers the 19
    /// alphabets and is found as `--model`'s is.
    #[arg(long, default_value = DEFAULT_FONT, requires = "caption")]
    pub font: PathBuf,
}

/// `WxH` → (W, H).
fn parse_size(s: &str) -> std::result::Result<(usize, usize), String> {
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

impl From<Args> for sign::Options {
    fn from(a: Args) -> sign::Options {
        sign::Options {
            text: a.text,
            out: a.out,
            gltf: a.gltf,
            lod: a.lod,
            model: a.model,
            avatar: a.avatar,
            language: a.language,
            float: a.float,
            pose: a.pose,
            png_dir: a.png_dir,
            speed: a.speed,
            hold: a.hold,
            rest: a.rest,
            left_handed: a.left_handed,
            size: a.size,
            fps: a.fps,
            caption: a.caption.then_some(a.font),
        }
    }
}

/// The command: a progress bar on the terminal, then one line (or the JSON summary).
pub fn run(args: Args) -> Result<()> {
    let json = args.json;
    let mut opts = sign::Options::from(args);
    // The defaults name bundled files, found from any working directory.
    for (path, default, flag) in [
        (&mut opts.model, DEFAULT_MODEL, "--model"),
        (&mut opts.avatar, DEFAULT_AVATAR, "--avatar"),
    ]
    .into_iter()
    .chain(opts.caption.as_mut().map(|f| (f, DEFAULT_FONT, "--font")))
    {
        if path.as_path() == Path::new(default) {
            *path = crate::input::bundled(path).context(flag)?;
        }
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>6} [{bar:40}] {pos}/{len}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let s = sign::sign(&opts, &mut |stage, done, total| {
        if bar.length() != Some(total) || bar.message() != stage {
            bar.set_message(stage.to_string());
            bar.set_length(total);
        }
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    if json {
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
            [&opts.out, &opts.gltf]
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
    use crate::render::{Clip, Lift, pipeline};
    use crate::sign::tests::{options, tmp};
    use stgt_weights::avatar::AvatarView;

    /// `sign` draws the `.pose` it writes exactly as `render` draws that file: the GIFs are the
    /// same bytes. And the signing hand spans at least 40 pixels at 320×240.
    #[test]
    fn sign_and_render_of_the_same_pose_draw_the_same_frames() {
        let dir = tmp("same");
        let mut a = options("Berlin", &dir);
        a.size = (320, 240);
        a.png_dir = Some(dir.join("png"));
        let s = sign::sign(&a, &mut |_, _, _| {}).unwrap();
        let again = dir.join("render.gif");
        crate::cmd::render::run(crate::cmd::render::Args {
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
}
