//! The bundled caption font (`assets/caption.stgf`) against what captions can hold: a glyph for
//! every letter of every bundled model in both cases and every joined Arabic form, and the file is
//! what `import-font` bakes from DejaVu Sans Bold.

use std::path::{Path, PathBuf};

use host_tools::font::{DEFAULT_PX, bake, caption_chars};
use stgt_core::arabic::Shaper;
use stgt_weights::ModelView;
use stgt_weights::font::FontView;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

const MODELS: [&str; 3] = [
    "models/multi.stgt",
    "models/default.stgt",
    "models/stgt.stgt",
];

fn vocabularies() -> Vec<String> {
    MODELS
        .iter()
        .flat_map(|m| {
            let bytes = std::fs::read(root().join(m)).unwrap();
            let view = ModelView::parse(&bytes).unwrap();
            view.vocab()
                .iter()
                .map(|g| g.to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn every_letter_of_every_bundled_model_has_a_glyph_in_every_form() {
    let bytes = std::fs::read(root().join("assets/caption.stgf")).unwrap();
    let font = FontView::parse(&bytes).unwrap();
    let glosses = vocabularies();
    let letters: Vec<&str> = glosses
        .iter()
        .filter(|g| !g.starts_with('<'))
        .map(|g| g.split_once(':').map_or(g.as_str(), |(_, l)| l))
        .collect();
    assert!(letters.len() > 600, "{} letters", letters.len());
    let mut missing = Vec::new();
    for l in &letters {
        // The letter as the alphabet writes it, in lower case, and between two of itself (an
        // Arabic letter's initial, medial and final forms).
        let tripled = format!("{l}{l}{l}");
        // Lower case one character at a time, as the speller folds it (Turkish İ is i, not i
        // with a combining dot).
        let lower: String = l
            .chars()
            .map(|c| {
                let mut one = c.to_lowercase();
                match (one.next(), one.next()) {
                    (Some(lc), None) => lc,
                    _ => c,
                }
            })
            .collect();
        for text in [*l, lower.as_str(), tripled.as_str()] {
            for s in Shaper::new(text.chars(), 0) {
                if font.glyph(s.glyph).is_none() {
                    missing.push(format!("{l}: {:?} (U+{:04X})", s.glyph, s.glyph as u32));
                }
            }
        }
    }
    missing.sort();
    missing.dedup();
    assert!(missing.is_empty(), "no glyph for {missing:?}");
    // And the punctuation `sign` reads, and the Latin digits and signs of printable ASCII.
    for c in ",;:.!?-/ 0123456789".chars() {
        assert!(font.glyph(c).is_some(), "{c:?}");
    }
    // The set is exactly what the importer derives from the models.
    let set = caption_chars(glosses.iter().map(String::as_str));
    assert_eq!(
        font.code_points().collect::<Vec<_>>(),
        set.into_iter().collect::<Vec<_>>()
    );
}

/// DejaVu Sans Bold as Debian's fonts-dejavu-core installs it (what `.ci/run`'s machine has).
const DEJAVU: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf";

#[test]
fn the_bundled_font_is_what_import_font_bakes() {
    let Ok(ttf) = std::fs::read(DEJAVU) else {
        eprintln!("SKIPPED: {DEJAVU} is not installed (apt-get install fonts-dejavu-core)");
        return;
    };
    let glosses = vocabularies();
    let chars = caption_chars(glosses.iter().map(String::as_str));
    let baked = bake(
        &ttf,
        DEFAULT_PX,
        &chars,
        &format!("caption font: DejaVuSans-Bold rasterised at {DEFAULT_PX} px"),
    )
    .unwrap();
    let bundled = std::fs::read(root().join("assets/caption.stgf")).unwrap();
    assert!(
        baked.bytes == bundled,
        "assets/caption.stgf differs from a fresh bake: re-run import-font"
    );
    // A character the font lacks is refused by name.
    let mut more = chars.clone();
    more.insert('\u{10FFFD}');
    let e = bake(&ttf, DEFAULT_PX, &more, "x").unwrap_err().to_string();
    assert!(
        e.contains("no glyph for 1 characters") && e.contains('\u{10FFFD}'),
        "{e}"
    );
}
