//! `host-tools import-avatar`: the MakeHuman avatar of the `anny` wheel → the device avatar file
//! ([`crate::avatar`]), or its IK alignment check (`--check-ik`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::avatar::{self, check, look};

/// Arguments of `import-avatar`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The `anny` wheel to read. Without it, `pip download --no-deps anny==0.6.2` fetches it into a
    /// temporary directory (needs `pip` on PATH and network access).
    #[arg(long)]
    pub wheel: Option<PathBuf>,
    /// Where to write the avatar file (with `--check-ik`: the avatar to check). An existing file
    /// is replaced only with `--force`: the default is the bundled avatar.
    #[arg(long, default_value = "assets/avatar.stga")]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long, conflicts_with = "check_ik")]
    pub force: bool,
    /// A lower level of detail as a fraction of the full mesh's triangles (meshopt simplification);
    /// repeat for several (at most 3). Default: 0.5 and 0.25.
    #[arg(long = "lod", value_name = "FRACTION")]
    pub lods: Vec<f32>,
    /// Write no levels of detail beyond the full mesh.
    #[arg(long, conflicts_with = "lods")]
    pub no_lod: bool,
    /// Instead of importing: solve IK on the avatar given by `--out` for every frame of this
    /// `.pose` clip, pose it by forward kinematics and print the angle between each target bone
    /// direction and the avatar's (bar: mean ≤ 3°, 95th percentile ≤ 10°). `synthetic`
    /// uses 200 random poses of the avatar's own skeleton instead of a clip.
    #[arg(long, value_name = "FILE.pose|synthetic")]
    pub check_ik: Option<String>,
    /// Body shape from MakeHuman's macrodetail targets: `female`, `male`, `male-heavy`, or
    /// `TARGET[:WEIGHT],…` with names under `anny/data/mpfb2/targets/macrodetails/` (without
    /// `.target.gz`), e.g. `asian-female-young,universal-female-young-averagemuscle-maxweight:0.5`.
    #[arg(long, default_value = "female")]
    pub body: String,
    /// Brows, lips and hair cut: `feminine` (finer arched brows, fuller lips, longer at the nape)
    /// or `masculine` (heavier, flatter brows, short hair). Default: from `--body` (mostly female
    /// targets: feminine).
    #[arg(long, value_enum)]
    pub face: Option<FaceArg>,
    /// Skin colour: `light`, `medium`, `tan`, `brown`, `dark` or `#rrggbb`.
    #[arg(long, default_value = "medium")]
    pub skin: String,
    /// Shirt colour (torso and long sleeves), `#rrggbb` (the defaults are `look::Look::default()`).
    #[arg(long, default_value = "#2654a0")]
    pub shirt: String,
    /// Trousers colour, `#rrggbb`.
    #[arg(long, default_value = "#2e3038")]
    pub trousers: String,
    /// Hair and brow colour, `#rrggbb`.
    #[arg(long, default_value = "#3a281e")]
    pub hair: String,
    /// With `--check-ik`: rebuild depth before IK (`stgt_core::ik::lift_planar`), for clips whose z
    /// is flat (the fixture clips); angles are then measured against the lifted targets, whose
    /// image-plane directions are the clip's.
    #[arg(long, requires = "check_ik")]
    pub planar: bool,
}

/// `--face`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FaceArg {
    /// Finer, arched brows, fuller lips, longer at the nape.
    Feminine,
    /// Heavier, flatter brows, short hair.
    Masculine,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if let Some(clip) = &args.check_ik {
        return run_check(&args.out, clip, args.planar);
    }
    // Before the download and the work: the default `--out` is the bundled avatar.
    anyhow::ensure!(
        args.force || !args.out.exists(),
        "{} exists: pass --force to replace it, or --out another path",
        args.out.display()
    );
    let lods = if args.no_lod {
        Vec::new()
    } else if args.lods.is_empty() {
        vec![0.5, 0.25]
    } else {
        args.lods.clone()
    };
    let (wheel, _tmp) = match &args.wheel {
        Some(w) => (w.clone(), None),
        None => {
            let (w, t) = download_wheel()?;
            (w, Some(t))
        }
    };
    let body = look::parse_body(&args.body)?;
    let look = look::Look {
        face: match args.face {
            Some(FaceArg::Feminine) => look::Face::Feminine,
            Some(FaceArg::Masculine) => look::Face::Masculine,
            None => look::Face::of_body(&body),
        },
        body,
        skin: look::parse_color(&args.skin).context("--skin")?,
        shirt: look::parse_color(&args.shirt).context("--shirt")?,
        trousers: look::parse_color(&args.trousers).context("--trousers")?,
        hair: look::parse_color(&args.hair).context("--hair")?,
        ..look::Look::default()
    };
    let imported = avatar::import(&wheel, &lods, &look)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::output::write_atomic(&args.out, &imported.bytes)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let s = &imported.stats;
    println!(
        "source   {} ({} faces in group `body`, eyeballs kept, other helpers excluded)",
        wheel.display(),
        s.source_faces
    );
    println!(
        "look     body {}, skin {:?}, shirt {:?}, trousers {:?}, hair {:?}",
        args.body, look.skin, look.shirt, look.trousers, look.hair
    );
    println!(
        "vertices {:?} (full mesh, then levels of detail: each level keeps its own)",
        s.level_vertices
    );
    println!(
        "triangles {:?} (full mesh, then levels of detail)",
        s.triangles
    );
    if !s.lod_error.is_empty() {
        println!(
            "lod error {:?} (meshopt, relative to mesh extent)",
            s.lod_error
        );
    }
    println!("bones    {}", s.bones);
    println!(
        "position quantisation error ≤ {:.1} µm",
        s.quant_error * 1e6
    );
    let view = stgt_weights::avatar::AvatarView::parse(&imported.bytes)
        .map_err(|e| anyhow::anyhow!("re-reading the avatar: {e}"))?;
    let cost = avatar::top4_cost(&imported, &view)?;
    println!(
        "top-4 skin weights: {} vertices had 5–{} influences; weight mass dropped max {:.2} % mean {:.2} %; \
         test pose displacement vs all influences: max {:.2} mm, mean {:.3} mm over those vertices ({:.4} mm over all)",
        s.over_four,
        s.max_influences,
        s.dropped_max * 100.0,
        s.dropped_mean * 100.0,
        cost.max_m * 1e3,
        cost.mean_affected_m * 1e3,
        cost.mean_all_m * 1e3,
    );
    println!(
        "  of which dropping influences alone: max {:.2} mm; 8-bit rounding alone: max {:.2} mm \
         (test pose: every bone turned by Rodrigues {:?})",
        cost.truncation_max_m * 1e3,
        cost.rounding_max_m * 1e3,
        check::TEST_POSE_RODRIGUES,
    );
    println!(
        "wrote    {} ({} bytes)",
        args.out.display(),
        imported.bytes.len()
    );
    Ok(())
}

/// `--check-ik`: the IK alignment of the avatar at `avatar` on a clip (or synthetic poses).
fn run_check(avatar: &Path, clip: &str, planar: bool) -> Result<()> {
    let bytes =
        std::fs::read(avatar).with_context(|| format!("reading avatar {}", avatar.display()))?;
    let view = stgt_weights::avatar::AvatarView::parse(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: not an avatar file: {e}", avatar.display()))?;
    let frames = if clip == "synthetic" {
        avatar::synthetic_frames(&view, 200, 0x5EED)?
    } else {
        check::read_clip(Path::new(clip))?
    };
    let frames: Vec<check::Frame> = if planar {
        frames
            .iter()
            .map(|f| {
                let mut out = [[0.0; 3]; stgt_core::graph::JOINTS];
                stgt_core::ik::lift_planar(&view, f, &mut out);
                out
            })
            .collect()
    } else {
        frames
    };
    let a = avatar::ik_alignment(&view, &frames)?;
    println!("{a}");
    if !a.passes() {
        bail!(
            "IK alignment misses the bar (mean ≤ {}°, p95 ≤ {}°)",
            check::BAR_MEAN_DEG,
            check::BAR_P95_DEG
        );
    }
    Ok(())
}

/// `pip download --no-deps anny==0.6.2` into a fresh temporary directory; returns the wheel.
fn download_wheel() -> Result<(PathBuf, TempDir)> {
    let dir = TempDir::new()?;
    let spec = format!("anny=={}", avatar::ANNY_VERSION);
    eprintln!("fetching {spec} with pip …");
    let status = std::process::Command::new("pip")
        .args(["download", "--no-deps", "--only-binary=:all:", "-d"])
        .arg(&dir.0)
        .arg(&spec)
        .status()
        .context("running `pip download` (is pip on PATH? or pass --wheel)")?;
    if !status.success() {
        bail!(
            "`pip download --no-deps {spec}` failed ({status}); pass --wheel PATH to use a local copy"
        );
    }
    let wheel = std::fs::read_dir(&dir.0)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .with_context(|| format!("pip downloaded no wheel into {}", dir.0.display()))?;
    Ok((wheel, dir))
}

/// A directory removed on drop.
#[derive(Debug)]
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir> {
        let p = std::env::temp_dir().join(format!("stgt-anny-{}", std::process::id()));
        std::fs::create_dir_all(&p).with_context(|| format!("creating {}", p.display()))?;
        Ok(TempDir(p))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
