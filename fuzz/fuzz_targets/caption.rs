//! The caption on arbitrary input: `FontView::parse` on arbitrary bytes (as they are and resealed
//! under a correct header, so mutations reach postcard and the glyph checks) must return, never
//! panic, and a font it accepts must re-encode to itself; then any text (the input as UTF-8, lossy,
//! with a highlight range and a scale taken from its first bytes) is shaped, laid out and drawn
//! with the bundled font and with the parsed one, whole and in bands (the same pixels).
#![no_main]

use libfuzzer_sys::fuzz_target;
use stgt_core::raster::{Caption, CaptionStyle, Color, Target};
use stgt_weights::envelope::{HEADER_LEN, seal};
use stgt_weights::font::{self, FontView};

static BUNDLED: &[u8] = include_bytes!("../../assets/caption.stgf");

fuzz_target!(|data: &[u8]| {
    let bundled = FontView::parse(BUNDLED).expect("the bundled font parses");
    draw(&bundled, data);
    for bytes in [
        data.to_vec(),
        seal(
            font::MAGIC,
            font::VERSION,
            data.get(HEADER_LEN..).unwrap_or(&[]),
        ),
    ] {
        if let Ok(f) = FontView::parse(&bytes) {
            assert_eq!(font::write(f.repr()).as_deref(), Ok(&bytes[..]));
            for c in f.code_points() {
                let g = f.glyph(c).expect("a listed code point has a glyph");
                let _ = g.coverage(usize::from(g.width), 0);
            }
            draw(&f, data);
        }
    }
});

const W: usize = 48;
const H: usize = 64;

fn draw(font: &FontView<'_>, data: &[u8]) {
    let (a, b, scale) = match data {
        [a, b, s, ..] => (usize::from(*a), usize::from(*b), usize::from(*s % 4)),
        _ => (0, 0, 1),
    };
    let text = String::from_utf8_lossy(data.get(3..).unwrap_or(&[]));
    let caption = Caption {
        font,
        text: &text,
        highlight: a.min(b)..a.max(b),
        style: CaptionStyle {
            scale,
            ..CaptionStyle::SIGNAGE
        },
    };
    let (mut whole, mut depth) = (vec![0u16; W * H], vec![0u16; W * H]);
    let r = caption.draw(&mut Target::new(W, H, Color::Rgb565(&mut whole), &mut depth).unwrap());
    let rows = 5;
    let (mut c, mut d) = (vec![0u16; W * rows], vec![0u16; W * rows]);
    let mut band = Target::band(W, H, rows, Color::Rgb565(&mut c), &mut d).unwrap();
    let mut banded = Vec::new();
    let mut top = 0;
    while top < H {
        band.set_top(top);
        band.clear([0, 0, 0]);
        assert_eq!(caption.draw(&mut band).is_ok(), r.is_ok());
        banded.extend_from_slice(band.rgb565().unwrap());
        top += band.rows();
    }
    if r.is_ok() {
        assert_eq!(banded, whole, "bands draw the whole image's pixels");
    }
}
