//! The caption font (`assets/caption.stgf`, `stgt_weights::font`): which characters it must draw,
//! and baking them from a TrueType font (`host-tools import-font`).
//!
//! The set is printable ASCII, the punctuation `sign` reads, and every letter of the given models'
//! vocabularies in upper and lower case, with every joined form of an Arabic letter: whatever text
//! `sign` accepts, its caption has a glyph for each character. Glyphs are rasterised by ab_glyph
//! at one pixel size and their coverage rounded to the file's four levels.

use std::collections::BTreeSet;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use anyhow::{Context, Result};
use stgt_weights::font::{self, COVERAGE_MAX, FontRepr, GlyphEntry, MAX_GLYPH_PX};

use crate::sign::{PAUSES, WORD_BREAKS};
use crate::spell::letter_name;

/// The bundled caption font, relative to the repository root ([`crate::input::bundled`]).
pub const DEFAULT_FONT: &str = "assets/caption.stgf";
/// Line height the bundled font is baked at: 18 px lines keep a caption strip at a tenth of the
/// 240-row panel (docs/BUDGETS.md).
pub const DEFAULT_PX: f32 = 18.0;

/// The characters a caption of text in these vocabularies (glosses, `lang:` prefixes allowed)
/// may hold.
pub fn caption_chars<'a>(glosses: impl IntoIterator<Item = &'a str>) -> BTreeSet<char> {
    let mut set: BTreeSet<char> = (' '..='~').collect();
    set.extend(PAUSES.iter().chain(&WORD_BREAKS));
    for g in glosses {
        if g.starts_with('<') {
            continue; // a language token or padding, not a letter
        }
        for c in letter_name(g).chars() {
            set.insert(c);
            for cased in [
                c.to_lowercase().collect::<Vec<_>>(),
                c.to_uppercase().collect(),
            ] {
                if let [one] = cased[..] {
                    set.insert(one);
                }
            }
        }
    }
    // Case pairs that single-character mapping misses: Turkish dotted/dotless i, Greek final sigma.
    if set.contains(&'I') {
        set.extend(['İ', 'ı']);
    }
    if set.contains(&'σ') {
        set.insert('ς');
    }
    let arabic: Vec<char> = set.iter().copied().collect();
    for c in arabic {
        set.extend(stgt_core::arabic::presentation_forms(c));
    }
    set
}

/// What [`bake`] made.
#[derive(Debug)]
pub struct Baked {
    /// The font file.
    pub bytes: Vec<u8>,
    /// Glyphs in it.
    pub glyphs: usize,
    /// Line height and ascent, pixels.
    pub line_height: u8,
    /// See [`Baked::line_height`].
    pub ascent: u8,
}

/// Rasterises `chars` from the TrueType/OpenType font `ttf` at `px` pixels a line into a caption
/// font file named `name`. Refused when the font lacks any of them (they are listed).
pub fn bake(ttf: &[u8], px: f32, chars: &BTreeSet<char>, name: &str) -> Result<Baked> {
    anyhow::ensure!(
        (6.0..=MAX_GLYPH_PX as f32 / 1.5).contains(&px),
        "--px {px}: expected 6 to {}",
        MAX_GLYPH_PX as f32 / 1.5
    );
    let face = FontRef::try_from_slice(ttf).context("reading the font")?;
    let scaled = face.as_scaled(PxScale::from(px));
    let missing: String = chars
        .iter()
        .filter(|&&c| c != ' ' && face.glyph_id(c).0 == 0)
        .collect();
    anyhow::ensure!(
        missing.is_empty(),
        "the font has no glyph for {} characters the captions need: {missing}",
        missing.chars().count()
    );
    let ascent = scaled.ascent().ceil();
    let line = (scaled.ascent() - scaled.descent()).ceil();
    let (mut table, mut bitmaps) = (Vec::new(), Vec::new());
    for &c in chars {
        let id = face.glyph_id(c);
        let advance = scaled.h_advance(id).round();
        let mut entry = GlyphEntry {
            code_point: u32::from(c),
            offset: u32::try_from(bitmaps.len()).context("font too large")?,
            width: 0,
            height: 0,
            left: 0,
            top: 0,
            advance: u8::try_from(advance as i64)
                .with_context(|| format!("glyph {c:?}: advance {advance}"))?,
        };
        if let Some(outline) = face.outline_glyph(id.with_scale_and_position(px, point(0.0, 0.0))) {
            let b = outline.px_bounds();
            let (w, h) = (b.width() as usize, b.height() as usize);
            anyhow::ensure!(
                w <= MAX_GLYPH_PX && h <= MAX_GLYPH_PX,
                "glyph {c:?} is {w}x{h} px, more than {MAX_GLYPH_PX}"
            );
            let mut cov = vec![0u8; w * h];
            outline.draw(|x, y, v| {
                if let Some(p) = cov.get_mut(y as usize * w + x as usize) {
                    *p = (v.clamp(0.0, 1.0) * f32::from(COVERAGE_MAX)).round() as u8;
                }
            });
            let mut packed = vec![0u8; font::bitmap_bytes(w, h)];
            for (i, &v) in cov.iter().enumerate() {
                packed[i / 4] |= v << (2 * (i % 4));
            }
            bitmaps.extend_from_slice(&packed);
            entry.width = w as u8;
            entry.height = h as u8;
            entry.left = i8::try_from(b.min.x as i64).context("glyph bearing")?;
            // ab_glyph's y grows downwards from the baseline.
            entry.top = i8::try_from(-(b.min.y as i64)).context("glyph bearing")?;
        }
        table.extend_from_slice(&entry.to_bytes());
    }
    let line_height = u8::try_from(line as i64).context("line height")?;
    let ascent = u8::try_from(ascent as i64).context("ascent")?;
    let bytes = font::write(&FontRepr {
        name,
        line_height,
        ascent,
        glyphs: &table,
        bitmaps: &bitmaps,
    })?;
    Ok(Baked {
        bytes,
        glyphs: chars.len(),
        line_height,
        ascent,
    })
}
