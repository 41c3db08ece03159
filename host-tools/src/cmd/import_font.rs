//! `host-tools import-font`: a TrueType font → the caption font file ([`crate::font`]) with a glyph
//! for every character the given models' captions can hold.

use std::path::PathBuf;

use anyhow::{Context, Result};
use stgt_weights::ModelView;

use crate::font::{self, DEFAULT_FONT, DEFAULT_PX};

/// Arguments of `import-font`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The bundled font is DejaVu Sans Bold (Debian's fonts-dejavu-core, \
    /usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf) baked for the bundled models:\n  \
    host-tools import-font --ttf /usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf \
    --model models/multi.stgt --model models/default.stgt --model models/stgt.stgt --force"
)]
pub struct Args {
    /// The TrueType or OpenType font to rasterise (it must have every character the captions need).
    #[arg(long)]
    pub ttf: PathBuf,
    /// A model whose letters the captions must draw (repeat for several).
    #[arg(long = "model", required = true)]
    pub models: Vec<PathBuf>,
    /// Line height in pixels (glyphs are drawn at this size, scaled up by whole pixels on taller
    /// screens).
    #[arg(long, default_value_t = DEFAULT_PX)]
    pub px: f32,
    /// Where to write the font file. An existing file is replaced only with `--force`: the default
    /// is the bundled font.
    #[arg(long, default_value = DEFAULT_FONT)]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.force || !args.out.exists(),
        "{} exists: pass --force to replace it, or --out another path",
        args.out.display()
    );
    let ttf =
        std::fs::read(&args.ttf).with_context(|| format!("reading {}", args.ttf.display()))?;
    let mut files = Vec::new();
    for m in &args.models {
        files.push(std::fs::read(m).with_context(|| format!("reading model {}", m.display()))?);
    }
    let mut glosses = Vec::new();
    for (bytes, path) in files.iter().zip(&args.models) {
        let view = ModelView::parse(bytes)
            .map_err(|e| anyhow::anyhow!("model {}: {e}", path.display()))?;
        glosses.extend(view.vocab().iter().copied());
    }
    let chars = font::caption_chars(glosses);
    let source = args
        .ttf
        .file_stem()
        .map_or_else(|| "font".into(), |s| s.to_string_lossy().into_owned());
    let name = format!("caption font: {source} rasterised at {} px", args.px);
    let baked = font::bake(&ttf, args.px, &chars, &name)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::output::write_atomic(&args.out, &baked.bytes)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "{}: {} glyphs, {} px lines (ascent {}), {} bytes",
        args.out.display(),
        baked.glyphs,
        baked.line_height,
        baked.ascent,
        baked.bytes.len()
    );
    Ok(())
}
