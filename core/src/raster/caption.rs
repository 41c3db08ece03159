//! The caption: one line of text in a strip along the bottom of the image, the letter being signed
//! in another colour and underlined, drawn from a bitmap font in flash (`stgt_weights::font`).
//!
//! A line wider than the image scrolls so the highlighted letter stays in view; a narrower one is
//! centred. Arabic is shaped ([`crate::arabic`]) and a line whose first strong letter reads right
//! to left is laid out right to left, word by word (each word in its own direction). A character
//! the font lacks is drawn as an empty box and counted. The strip is filled with its own
//! background first, so glyph coverage blends against a known colour and nothing is read back
//! from the framebuffer; a band draws exactly the strip rows it holds. No heap: the text is walked
//! three times (width, highlight, pixels).

use core::ops::Range;

use stgt_weights::font::{COVERAGE_MAX, FontView, Glyph};

use super::target::{P565, P888, Pixels};
use super::{Color, Target};
use crate::Error;
use crate::arabic::{Shaped, Shaper, is_rtl};

/// Font pixels above and below the text inside the strip (the underline sits in the lower one).
const PAD: usize = 3;

/// Largest scale a caption is drawn at (each font pixel a `scale × scale` block).
pub const MAX_SCALE: usize = 8;

/// Colours and size of a caption.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaptionStyle {
    /// Letters not being signed.
    pub text: [u8; 3],
    /// The letter being signed, and its underline.
    pub highlight: [u8; 3],
    /// The strip behind the text.
    pub background: [u8; 3],
    /// Font pixels to image pixels, 1 to [`MAX_SCALE`].
    pub scale: usize,
}

impl CaptionStyle {
    /// Light grey text, the signed letter in signal yellow, on near-black: the contrast of station
    /// signage (text about 12:1, highlight about 13:1 against the strip).
    pub const SIGNAGE: CaptionStyle = CaptionStyle {
        text: [225, 225, 225],
        highlight: [255, 204, 0],
        background: [8, 9, 12],
        scale: 1,
    };

    /// [`CaptionStyle::SIGNAGE`] at the scale that keeps the text the same share of an image
    /// `height` pixels tall as of the 240-row panel the font is made for.
    pub fn for_height(height: usize) -> CaptionStyle {
        CaptionStyle {
            scale: (height / 240).clamp(1, MAX_SCALE),
            ..CaptionStyle::SIGNAGE
        }
    }
}

/// A line of text to draw, and which of its characters are being signed.
#[derive(Debug, Clone)]
pub struct Caption<'a> {
    /// The font.
    pub font: &'a FontView<'a>,
    /// The text, one line (a line break draws as a space).
    pub text: &'a str,
    /// The characters being signed, counted from 0 (empty: none).
    pub highlight: Range<usize>,
    /// Colours and size.
    pub style: CaptionStyle,
}

/// What [`Caption::draw`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CaptionStats {
    /// Glyphs placed on the line (spaces included).
    pub glyphs: usize,
    /// Characters the font has no glyph for, drawn as boxes.
    pub missing: usize,
    /// Width of the whole line, image pixels.
    pub line_width: usize,
    /// Pixel column of the line's left edge in the image (negative: scrolled left).
    pub offset: i64,
}

/// Where a line goes in the image, and which rows of it the buffers hold.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// Image width.
    width: usize,
    /// First image row held, and how many.
    top: usize,
    held: usize,
    /// First row of the strip.
    strip: usize,
    /// Image column of the line's left end.
    offset: i64,
    /// The line's width, font pixels.
    line: i64,
}

/// One glyph on the line: where its pen box starts (font pixels from the line's left end), what
/// to draw and which characters of the text it stands for.
#[derive(Debug, Clone)]
struct Placed<'f> {
    x: i64,
    advance: i64,
    glyph: Option<Glyph<'f>>,
    chars: Range<usize>,
}

impl<'a> Caption<'a> {
    fn scale(&self) -> usize {
        self.style.scale.clamp(1, MAX_SCALE)
    }

    /// Rows of the strip: the font's line and a margin above and below, scaled.
    pub fn rows(&self) -> usize {
        (self.font.line_height() + 2 * PAD) * self.scale()
    }

    /// The advance of a character the font lacks (the box drawn for it): half a line.
    fn box_advance(&self) -> i64 {
        (self.font.line_height() / 2).max(2) as i64
    }

    fn advance(&self, g: &Option<Glyph<'_>>) -> i64 {
        g.map_or(self.box_advance(), |g| i64::from(g.advance))
    }

    /// Calls `f` for every glyph of the line, left to right on screen or right to left (for a
    /// right-to-left line), with its position; returns the line's width in font pixels. Positions
    /// are `i64`: no text is long enough to overflow them.
    fn place(&self, width: Option<i64>, mut f: impl FnMut(Placed<'a>)) -> i64 {
        let rtl = self
            .text
            .chars()
            .find(|c| c.is_alphabetic())
            .is_some_and(is_rtl);
        let space = self.advance(&self.font.glyph(' '));
        // Left-to-right lines start at 0; right-to-left lines at their right end.
        let mut pen = if rtl { width.unwrap_or(0) } else { 0 };
        let mut at = 0;
        let mut first = true;
        let mut words = self.text.split(char::is_whitespace).peekable();
        while let Some(word) = words.next() {
            let n = word.chars().count();
            if !first {
                // The space before this word (one character of the text).
                let x = if rtl { pen - space } else { pen };
                f(Placed {
                    x,
                    advance: space,
                    glyph: self.font.glyph(' '),
                    chars: at - 1..at,
                });
                pen += if rtl { -space } else { space };
            }
            first = false;
            let shaped = || Shaper::new(word.chars(), at);
            let word_width: i64 = shaped()
                .map(|s| self.advance(&self.font.glyph(s.glyph)))
                .sum();
            let word_rtl = word.chars().find(|c| c.is_alphabetic()).map_or(rtl, is_rtl);
            // The word's left end on the line; glyphs run from it or back from its right end.
            let left = if rtl { pen - word_width } else { pen };
            let mut x = if word_rtl { left + word_width } else { left };
            for Shaped { glyph, at, chars } in shaped() {
                let g = self.font.glyph(glyph);
                let advance = self.advance(&g);
                if word_rtl {
                    x -= advance;
                }
                f(Placed {
                    x,
                    advance,
                    glyph: g,
                    chars: at..at + chars,
                });
                if !word_rtl {
                    x += advance;
                }
            }
            pen = if rtl { left } else { left + word_width };
            at += n + usize::from(words.peek().is_some());
        }
        if rtl { width.unwrap_or(0) - pen } else { pen }
    }

    /// Fills the strip along the bottom of `target` (the rows of it a band holds) and draws the
    /// line into it. Refused when the strip is taller than the image; a band above the strip is
    /// left as it is (and the stats are zero).
    pub fn draw(&self, target: &mut Target<'_>) -> Result<CaptionStats, Error> {
        let rows = self.rows();
        if rows > target.height {
            return Err(Error::CaptionTooTall {
                rows,
                height: target.height,
            });
        }
        let strip = target.height - rows;
        if target.top + target.rows <= strip {
            return Ok(CaptionStats::default());
        }
        let scale = self.scale();
        let line = self.place(None, |_| ());
        // Where the highlighted glyphs are, to keep them in view.
        let (mut lo, mut hi) = (i64::MAX, i64::MIN);
        self.place(Some(line), |p| {
            if overlaps(&p.chars, &self.highlight) {
                lo = lo.min(p.x);
                hi = hi.max(p.x + p.advance);
            }
        });
        let s = scale as i64;
        let width = target.width as i64;
        let line_px = line * s;
        let offset = if line_px <= width {
            (width - line_px) / 2
        } else if lo <= hi {
            (width / 2 - (lo + hi) * s / 2).clamp(width - line_px, 0)
        } else {
            0
        };
        let mut stats = CaptionStats {
            line_width: line_px.max(0) as usize,
            offset,
            ..CaptionStats::default()
        };
        let layout = Layout {
            width: target.width,
            top: target.top,
            held: target.rows,
            strip,
            offset,
            line,
        };
        match &mut target.color {
            Color::Rgb565(c) => self.paint(&mut P565(c), &layout, &mut stats),
            Color::Rgb888(c) => self.paint(&mut P888(c), &layout, &mut stats),
        }
        Ok(stats)
    }

    /// Fills the held rows of the strip and draws every glyph of the line into them.
    fn paint<P: Pixels>(&self, px: &mut P, layout: &Layout, stats: &mut CaptionStats) {
        let Layout {
            width,
            top,
            held,
            strip,
            offset,
            line,
        } = *layout;
        let st = &self.style;
        let blend = |fg: [u8; 3]| -> [u32; 4] {
            let level = |k: u32| {
                let mix = |b: u8, f: u8| {
                    let (b, f) = (u32::from(b), u32::from(f));
                    ((b * (3 - k) + f * k + 1) / 3) as u8
                };
                P::pack([
                    mix(st.background[0], fg[0]),
                    mix(st.background[1], fg[1]),
                    mix(st.background[2], fg[2]),
                ])
            };
            [level(0), level(1), level(2), level(3)]
        };
        let (plain, lit) = (blend(st.text), blend(st.highlight));
        let rows = top.max(strip)..top + held;
        for y in rows.clone() {
            for x in 0..width {
                px.put((y - top) * width + x, plain[0]);
            }
        }
        let s = self.scale() as i64;
        let pad = PAD as i64;
        let baseline = strip as i64 + (pad + self.font.ascent() as i64) * s;
        // The underline sits in the margin below the line, clear of descenders.
        let underline = strip as i64 + (pad + self.font.line_height() as i64) * s;
        let put = |px: &mut P, x: i64, y: i64, colour: u32| {
            if x >= 0 && (x as usize) < width && y >= 0 && rows.contains(&(y as usize)) {
                px.put((y as usize - top) * width + x as usize, colour);
            }
        };
        let box_top = self.font.ascent() as i64 * 2 / 3;
        self.place(Some(line), |p| {
            stats.glyphs += 1;
            let on = overlaps(&p.chars, &self.highlight);
            let colours = if on { &lit } else { &plain };
            let left = offset + p.x * s;
            match p.glyph {
                Some(g) => {
                    // The glyph's rectangle clipped to the held rows once, so the pixel loop
                    // needs no test of its own.
                    let gx = left + i64::from(g.left) * s;
                    let gy = baseline - i64::from(g.top) * s;
                    let x0 = gx.max(0);
                    let x1 = (gx + i64::from(g.width) * s).min(width as i64);
                    let y0 = gy.max(rows.start as i64);
                    let y1 = (gy + i64::from(g.height) * s).min(rows.end as i64);
                    let su = s as usize;
                    for y in y0..y1 {
                        let fy = (y - gy) as usize / su;
                        let row = (y as usize - top) * width;
                        for x in x0..x1 {
                            let c = g.coverage((x - gx) as usize / su, fy);
                            if c > 0 {
                                px.put(row + x as usize, level(colours, c));
                            }
                        }
                    }
                }
                None => {
                    stats.missing += 1;
                    // An empty box, a font pixel thick, where the glyph would be.
                    let (x0, x1) = (left + s, left + (p.advance - 1) * s);
                    let (y0, y1) = (baseline - box_top * s, baseline);
                    for x in x0..x1 {
                        for t in 0..s {
                            put(px, x, y0 + t, colours[3]);
                            put(px, x, y1 - 1 - t, colours[3]);
                        }
                    }
                    for y in y0..y1 {
                        for t in 0..s {
                            put(px, x0 + t, y, colours[3]);
                            put(px, x1 - 1 - t, y, colours[3]);
                        }
                    }
                }
            }
            if on {
                for y in underline..underline + 2 * s {
                    for x in left..left + p.advance * s {
                        put(px, x, y, lit[3]);
                    }
                }
            }
        });
    }
}

/// The colour of coverage `c` (levels above [`COVERAGE_MAX`] are full).
fn level(colours: &[u32; 4], c: u8) -> u32 {
    colours
        .get(usize::from(c.min(COVERAGE_MAX)))
        .copied()
        .unwrap_or(colours[3])
}

fn overlaps(a: &Range<usize>, b: &Range<usize>) -> bool {
    a.start < b.end && b.start < a.end
}

#[cfg(test)]
mod tests {
    use super::*;
    use stgt_weights::font::{FontRepr, GlyphEntry, bitmap_bytes, write};

    const WIDTH: usize = 64;
    const HEIGHT: usize = 40;

    /// A font of solid 3 × 5 blocks (advance 4) for `chars`, and a space (advance 3).
    fn block_font(chars: &str) -> Vec<u8> {
        let mut cps: Vec<u32> = chars.chars().map(|c| c as u32).collect();
        cps.push(' ' as u32);
        cps.sort();
        cps.dedup();
        let mut bitmaps = Vec::new();
        let glyphs: Vec<u8> = cps
            .iter()
            .flat_map(|&cp| {
                let (w, h) = if cp == ' ' as u32 { (0, 0) } else { (3, 5) };
                let offset = bitmaps.len() as u32;
                bitmaps.extend(std::iter::repeat_n(0xFF, bitmap_bytes(w, h)));
                GlyphEntry {
                    code_point: cp,
                    offset,
                    width: w as u8,
                    height: h as u8,
                    left: 0,
                    top: 5,
                    advance: if w == 0 { 3 } else { 4 },
                }
                .to_bytes()
            })
            .collect();
        write(&FontRepr {
            name: "blocks",
            line_height: 8,
            ascent: 6,
            glyphs: &glyphs,
            bitmaps: &bitmaps,
        })
        .unwrap()
    }

    fn draw(font: &FontView<'_>, text: &str, highlight: Range<usize>) -> (Vec<u8>, CaptionStats) {
        let mut c = vec![0u8; 3 * WIDTH * HEIGHT];
        let mut d = vec![0u16; WIDTH * HEIGHT];
        let mut t = Target::new(WIDTH, HEIGHT, Color::Rgb888(&mut c), &mut d).unwrap();
        let cap = Caption {
            font,
            text,
            highlight,
            style: CaptionStyle::SIGNAGE,
        };
        let stats = cap.draw(&mut t).unwrap();
        (c, stats)
    }

    /// Columns holding a pixel of colour `rgb`.
    fn columns(image: &[u8], rgb: [u8; 3]) -> Vec<usize> {
        let mut cols: Vec<usize> = image
            .chunks_exact(3)
            .enumerate()
            .filter(|(_, p)| *p == rgb)
            .map(|(i, _)| i % WIDTH)
            .collect();
        cols.sort();
        cols.dedup();
        cols
    }

    #[test]
    fn the_signed_letter_is_drawn_in_the_highlight_colour_and_underlined() {
        let bytes = block_font("ABC");
        let font = FontView::parse(&bytes).unwrap();
        let (img, stats) = draw(&font, "ABC", 1..2);
        // 3 glyphs of 4 px, centred in 64: the line starts at column 26.
        assert_eq!(
            (stats.glyphs, stats.missing, stats.line_width, stats.offset),
            (3, 0, 12, 26)
        );
        let lit = CaptionStyle::SIGNAGE.highlight;
        assert_eq!(
            columns(&img, lit),
            (30..34).collect::<Vec<_>>(),
            "B and its underline"
        );
        let plain = columns(&img, CaptionStyle::SIGNAGE.text);
        assert_eq!(
            plain,
            [26, 27, 28, 34, 35, 36],
            "A and C in the text colour"
        );
        // Above the strip nothing is drawn.
        let strip = HEIGHT - (8 + 6);
        assert!(img[..3 * WIDTH * strip].iter().all(|&b| b == 0));
        // The underline is below the glyph: rows of highlight colour reach past the glyph's.
        let lit_rows: Vec<usize> = img
            .chunks_exact(3)
            .enumerate()
            .filter(|(_, p)| *p == lit)
            .map(|(i, _)| i / WIDTH)
            .collect();
        assert_eq!(*lit_rows.iter().max().unwrap(), strip + 3 + 8 + 1);
    }

    #[test]
    fn a_long_line_scrolls_to_keep_the_signed_letter_in_view() {
        let bytes = block_font("AB");
        let font = FontView::parse(&bytes).unwrap();
        let text = "AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAB"; // 41 letters, 164 px
        let lit = CaptionStyle::SIGNAGE.highlight;
        for at in [0, 20, 40] {
            let (img, stats) = draw(&font, text, at..at + 1);
            let cols = columns(&img, lit);
            assert_eq!(cols.len(), 4, "letter {at}: the whole glyph is in view");
            assert!(stats.offset <= 0 && stats.offset >= WIDTH as i64 - 164);
            if at == 20 {
                assert_eq!(cols[0], 30, "a middle letter is centred");
            }
        }
    }

    #[test]
    fn a_right_to_left_line_starts_at_the_right() {
        // عمان as shaped: ain initial, meem medial, alef final, noon isolated.
        let bytes = block_font("\u{FECB}\u{FEE4}\u{FE8E}\u{FEE5}AB");
        let font = FontView::parse(&bytes).unwrap();
        let lit = CaptionStyle::SIGNAGE.highlight;
        let (img, stats) = draw(&font, "عمان", 0..1);
        assert_eq!((stats.glyphs, stats.missing, stats.offset), (4, 0, 24));
        assert_eq!(
            columns(&img, lit),
            (36..40).collect::<Vec<_>>(),
            "the first letter is rightmost"
        );
        // Words of a right-to-left line run right to left; a Latin word keeps its own order.
        let (img, _) = draw(&font, "عمان AB", 5..6);
        // Line: 16 + 3 + 8 = 27 px from column 18; "AB" is leftmost, A first.
        assert_eq!(columns(&img, lit), (18..22).collect::<Vec<_>>());
    }

    #[test]
    fn a_missing_glyph_is_a_box_and_counted() {
        let bytes = block_font("A");
        let font = FontView::parse(&bytes).unwrap();
        let (img, stats) = draw(&font, "AŽA", 1..2);
        assert_eq!((stats.glyphs, stats.missing), (3, 1));
        // The box's outline is in the highlight colour.
        assert!(!columns(&img, CaptionStyle::SIGNAGE.highlight).is_empty());
    }

    #[test]
    fn bands_draw_exactly_the_rows_of_the_whole_image() {
        let bytes = block_font("ABC");
        let font = FontView::parse(&bytes).unwrap();
        let cap = Caption {
            font: &font,
            text: "AB CA",
            highlight: 3..4,
            style: CaptionStyle::SIGNAGE,
        };
        let mut whole = vec![0u16; WIDTH * HEIGHT];
        let mut d = vec![0u16; WIDTH * HEIGHT];
        cap.draw(&mut Target::new(WIDTH, HEIGHT, Color::Rgb565(&mut whole), &mut d).unwrap())
            .unwrap();
        let rows = 7;
        let (mut c, mut bd) = (vec![0u16; WIDTH * rows], vec![0u16; WIDTH * rows]);
        let mut t = Target::band(WIDTH, HEIGHT, rows, Color::Rgb565(&mut c), &mut bd).unwrap();
        let mut banded = Vec::new();
        let mut top = 0;
        while top < HEIGHT {
            t.set_top(top);
            t.clear([0, 0, 0]);
            cap.draw(&mut t).unwrap();
            banded.extend_from_slice(t.rgb565().unwrap());
            top += t.rows();
        }
        assert_eq!(banded, whole);
    }

    #[test]
    fn a_strip_taller_than_the_image_is_refused() {
        let bytes = block_font("A");
        let font = FontView::parse(&bytes).unwrap();
        let (mut c, mut d) = ([0u16; 64 * 10], [0u16; 64 * 10]);
        let mut t = Target::new(64, 10, Color::Rgb565(&mut c), &mut d).unwrap();
        let cap = Caption {
            font: &font,
            text: "A",
            highlight: 0..0,
            style: CaptionStyle::SIGNAGE,
        };
        assert_eq!(
            cap.draw(&mut t),
            Err(Error::CaptionTooTall {
                rows: 14,
                height: 10
            })
        );
        assert_eq!(CaptionStyle::for_height(480).scale, 2);
        assert_eq!(CaptionStyle::for_height(100).scale, 1);
    }
}
