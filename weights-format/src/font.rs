//! The caption font file (`assets/caption.stgf`): anti-aliased bitmap glyphs a device draws text
//! with, straight from flash.
//!
//! A glyph is a `width × height` bitmap of 2-bit coverage (0 empty … 3 full), packed four pixels a
//! byte from the low bits, row after row with no padding, placed `left` pixels right of the pen and
//! its top row `top` pixels above the baseline; the pen then moves `advance` pixels. The glyph table
//! is sorted by code point, so a lookup is a binary search and needs no index in RAM. The layout is
//! in `SPEC.md`; `host-tools import-font` writes the file from a TrueType font.

use serde::{Deserialize, Serialize};

use crate::Error;

/// File kind tag.
pub const MAGIC: [u8; 4] = crate::envelope::MAGIC_FONT;
/// Format version this reader accepts.
pub const VERSION: u16 = 1;
/// The versions a reader accepts (no sealed form: a font carries no behaviour to protect).
pub const FORMAT: crate::envelope::Format = crate::envelope::Format {
    magic: MAGIC,
    version: VERSION,
    sealed_version: VERSION,
};
/// Bytes of one glyph table entry: code point u32, bitmap offset u32, width, height, left, top,
/// advance (u8, u8, i8, i8, u8), little-endian.
pub const GLYPH_BYTES: usize = 13;
/// Largest glyph side and line height, pixels.
pub const MAX_GLYPH_PX: usize = 64;
/// Most glyphs a file holds.
pub const MAX_GLYPHS: usize = 4096;
/// Coverage levels of a pixel: 0 (empty) to `COVERAGE_MAX` (full).
pub const COVERAGE_MAX: u8 = 3;

/// The postcard payload of a font file. The glyph table and bitmaps are raw bytes, read with
/// explicit conversions by [`FontView`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FontRepr<'a> {
    /// Free text naming the source font and size.
    pub name: &'a str,
    /// Pixels from one baseline to the next.
    pub line_height: u8,
    /// Pixels from the top of a line to its baseline.
    pub ascent: u8,
    /// [`GLYPH_BYTES`] per glyph, code points strictly ascending.
    pub glyphs: &'a [u8],
    /// Every glyph's packed coverage.
    pub bitmaps: &'a [u8],
}

/// One glyph: its metrics and coverage, borrowed from the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Glyph<'a> {
    /// Bitmap width, pixels.
    pub width: u8,
    /// Bitmap height, pixels.
    pub height: u8,
    /// Pixels from the pen to the bitmap's left column.
    pub left: i8,
    /// Pixels from the baseline up to the bitmap's top row.
    pub top: i8,
    /// Pixels the pen moves after the glyph.
    pub advance: u8,
    bitmap: &'a [u8],
}

impl Glyph<'_> {
    /// Coverage of pixel `(x, y)` of the bitmap, 0 to [`COVERAGE_MAX`]; 0 outside it.
    #[inline]
    pub fn coverage(&self, x: usize, y: usize) -> u8 {
        if x >= usize::from(self.width) || y >= usize::from(self.height) {
            return 0;
        }
        let i = y * usize::from(self.width) + x;
        self.bitmap
            .get(i / 4)
            .map_or(0, |b| (b >> (2 * (i % 4))) & COVERAGE_MAX)
    }
}

/// Bytes of a `width × height` bitmap at 2 bits a pixel.
pub const fn bitmap_bytes(width: usize, height: usize) -> usize {
    (width * height).div_ceil(4)
}

/// One glyph table entry, as [`FontRepr::glyphs`] holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GlyphEntry {
    /// The character.
    pub code_point: u32,
    /// Where its bitmap starts in [`FontRepr::bitmaps`].
    pub offset: u32,
    /// See [`Glyph`].
    pub width: u8,
    /// See [`Glyph`].
    pub height: u8,
    /// See [`Glyph`].
    pub left: i8,
    /// See [`Glyph`].
    pub top: i8,
    /// See [`Glyph`].
    pub advance: u8,
}

impl GlyphEntry {
    /// The entry's bytes.
    pub fn to_bytes(&self) -> [u8; GLYPH_BYTES] {
        let mut b = [0; GLYPH_BYTES];
        let (cp, rest) = b.split_at_mut(4);
        cp.copy_from_slice(&self.code_point.to_le_bytes());
        let (off, rest) = rest.split_at_mut(4);
        off.copy_from_slice(&self.offset.to_le_bytes());
        rest.copy_from_slice(&[
            self.width,
            self.height,
            self.left.to_le_bytes()[0],
            self.top.to_le_bytes()[0],
            self.advance,
        ]);
        b
    }

    fn from_bytes(b: &[u8]) -> Option<GlyphEntry> {
        let u32_at = |i: usize| -> Option<u32> {
            Some(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?))
        };
        Some(GlyphEntry {
            code_point: u32_at(0)?,
            offset: u32_at(4)?,
            width: *b.get(8)?,
            height: *b.get(9)?,
            left: i8::from_le_bytes([*b.get(10)?]),
            top: i8::from_le_bytes([*b.get(11)?]),
            advance: *b.get(12)?,
        })
    }
}

/// A validated font file. Every accessor is infallible.
#[derive(Debug, Clone)]
pub struct FontView<'a> {
    repr: FontRepr<'a>,
}

fn invalid(field: &'static str, index: usize) -> Error {
    Error::InvalidFont { field, index }
}

impl<'a> FontView<'a> {
    /// Checks the envelope and every glyph of a font file.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        let payload = crate::envelope::open_file(bytes, &FORMAT)?.payload;
        let repr: FontRepr<'a> = postcard::from_bytes(payload)?;
        if !crate::model::is_canonical(&repr, payload) {
            return Err(Error::Postcard(crate::Decode::NonCanonical));
        }
        Self::validate(&repr)?;
        Ok(FontView { repr })
    }

    fn validate(r: &FontRepr<'_>) -> Result<(), Error> {
        let line = usize::from(r.line_height);
        if line == 0 || line > MAX_GLYPH_PX {
            return Err(invalid("line_height", 0));
        }
        if r.ascent > r.line_height {
            return Err(invalid("ascent", 0));
        }
        if r.glyphs.is_empty() || !r.glyphs.len().is_multiple_of(GLYPH_BYTES) {
            return Err(invalid("glyph table length", 0));
        }
        let count = r.glyphs.len() / GLYPH_BYTES;
        if count > MAX_GLYPHS {
            return Err(Error::CapacityExceeded {
                needed: count,
                max: MAX_GLYPHS,
            });
        }
        let mut last = None;
        for (i, b) in r.glyphs.chunks_exact(GLYPH_BYTES).enumerate() {
            let g = GlyphEntry::from_bytes(b).ok_or_else(|| invalid("glyph entry", i))?;
            if char::from_u32(g.code_point).is_none() {
                return Err(invalid("glyph code point", i));
            }
            if last.is_some_and(|l| l >= g.code_point) {
                return Err(Error::Duplicate {
                    what: "glyph code point",
                    index: i,
                });
            }
            last = Some(g.code_point);
            let (w, h) = (usize::from(g.width), usize::from(g.height));
            if w > MAX_GLYPH_PX || h > MAX_GLYPH_PX || usize::from(g.advance) > MAX_GLYPH_PX {
                return Err(invalid("glyph size", i));
            }
            let end = (g.offset as usize).checked_add(bitmap_bytes(w, h));
            if end.is_none_or(|e| e > r.bitmaps.len()) {
                return Err(invalid("glyph bitmap range", i));
            }
        }
        Ok(())
    }

    /// The payload as written.
    pub fn repr(&self) -> &FontRepr<'a> {
        &self.repr
    }

    /// Pixels from one baseline to the next.
    pub fn line_height(&self) -> usize {
        usize::from(self.repr.line_height)
    }

    /// Pixels from the top of a line to its baseline.
    pub fn ascent(&self) -> usize {
        usize::from(self.repr.ascent)
    }

    /// Glyphs in the file.
    pub fn glyph_count(&self) -> usize {
        self.repr.glyphs.len() / GLYPH_BYTES
    }

    /// The code points the file has glyphs for, ascending.
    pub fn code_points(&self) -> impl Iterator<Item = char> + 'a {
        self.repr
            .glyphs
            .chunks_exact(GLYPH_BYTES)
            .filter_map(GlyphEntry::from_bytes)
            .filter_map(|g| char::from_u32(g.code_point))
    }

    /// The glyph of `c`, if the file has one.
    pub fn glyph(&self, c: char) -> Option<Glyph<'a>> {
        let table = self.repr.glyphs;
        let (mut lo, mut hi) = (0, table.len() / GLYPH_BYTES);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let g = GlyphEntry::from_bytes(table.get(mid * GLYPH_BYTES..)?)?;
            match g.code_point.cmp(&u32::from(c)) {
                core::cmp::Ordering::Less => lo = mid + 1,
                core::cmp::Ordering::Greater => hi = mid,
                core::cmp::Ordering::Equal => {
                    let start = g.offset as usize;
                    let len = bitmap_bytes(usize::from(g.width), usize::from(g.height));
                    return Some(Glyph {
                        width: g.width,
                        height: g.height,
                        left: g.left,
                        top: g.top,
                        advance: g.advance,
                        bitmap: self.repr.bitmaps.get(start..start + len)?,
                    });
                }
            }
        }
        None
    }
}

/// Validates `repr` and writes it as a font file (envelope and postcard payload).
#[cfg(any(test, feature = "std"))]
pub fn write(repr: &FontRepr<'_>) -> Result<Vec<u8>, Error> {
    FontView::validate(repr)?;
    let payload = postcard::to_stdvec(repr)?;
    let bytes = crate::envelope::seal(MAGIC, VERSION, &payload);
    FontView::parse(&bytes)?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two glyphs: 'A' a 3×2 bitmap with every coverage level, 'b' an empty 0×0 one.
    fn sample() -> Vec<u8> {
        let a = GlyphEntry {
            code_point: 'A' as u32,
            offset: 0,
            width: 3,
            height: 2,
            left: -1,
            top: 2,
            advance: 4,
        };
        let b = GlyphEntry {
            code_point: 'b' as u32,
            offset: 2,
            width: 0,
            height: 0,
            left: 0,
            top: 0,
            advance: 3,
        };
        // Pixels 0..6 of 'A' at coverage 0, 1, 2, 3, 3, 0.
        let bitmaps = [0b11_10_01_00, 0b00_11];
        let glyphs: Vec<u8> = [a, b].iter().flat_map(|g| g.to_bytes()).collect();
        write(&FontRepr {
            name: "test",
            line_height: 4,
            ascent: 3,
            glyphs: &glyphs,
            bitmaps: &bitmaps,
        })
        .unwrap()
    }

    #[test]
    fn glyphs_are_found_by_code_point_with_their_coverage() {
        let bytes = sample();
        let f = FontView::parse(&bytes).unwrap();
        assert_eq!((f.glyph_count(), f.line_height(), f.ascent()), (2, 4, 3));
        assert_eq!(f.code_points().collect::<Vec<_>>(), ['A', 'b']);
        let a = f.glyph('A').unwrap();
        assert_eq!(
            (a.width, a.height, a.left, a.top, a.advance),
            (3, 2, -1, 2, 4)
        );
        let cov: Vec<u8> = (0..2)
            .flat_map(|y| (0..3).map(move |x| (x, y)))
            .map(|(x, y)| a.coverage(x, y))
            .collect();
        assert_eq!(cov, [0, 1, 2, 3, 3, 0]);
        assert_eq!(a.coverage(3, 0), 0, "outside the bitmap");
        assert_eq!(f.glyph('b').unwrap().advance, 3);
        assert!(f.glyph('B').is_none() && f.glyph('\u{0}').is_none());
    }

    #[test]
    fn broken_tables_are_typed_errors() {
        let entry = |cp: u32, offset: u32, w: u8| GlyphEntry {
            code_point: cp,
            offset,
            width: w,
            height: 1,
            left: 0,
            top: 1,
            advance: 1,
        };
        let check = |glyphs: &[GlyphEntry], bitmaps: &[u8]| {
            let g: Vec<u8> = glyphs.iter().flat_map(|g| g.to_bytes()).collect();
            write(&FontRepr {
                name: "t",
                line_height: 2,
                ascent: 1,
                glyphs: &g,
                bitmaps,
            })
        };
        assert_eq!(
            check(&[entry(66, 0, 1), entry(65, 0, 1)], &[0]).unwrap_err(),
            Error::Duplicate {
                what: "glyph code point",
                index: 1
            }
        );
        assert_eq!(
            check(&[entry(65, 0, 8)], &[0]).unwrap_err(),
            invalid("glyph bitmap range", 0)
        );
        assert_eq!(
            check(&[entry(65, u32::MAX, 1)], &[0]).unwrap_err(),
            invalid("glyph bitmap range", 0)
        );
        assert_eq!(
            check(&[entry(0xD800, 0, 1)], &[0]).unwrap_err(),
            invalid("glyph code point", 0)
        );
        assert_eq!(
            check(&[entry(65, 0, 65)], &[0; 32]).unwrap_err(),
            invalid("glyph size", 0)
        );
        assert_eq!(
            check(&[], &[]).unwrap_err(),
            invalid("glyph table length", 0)
        );
    }

    #[test]
    fn every_truncation_and_bit_flip_is_refused_without_panic() {
        let bytes = sample();
        for n in 0..bytes.len() {
            assert!(FontView::parse(&bytes[..n]).is_err(), "truncated at {n}");
        }
        for i in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[i / 8] ^= 1 << (i % 8);
            // The CRC refuses a flip in the payload, the header checks the rest.
            assert!(FontView::parse(&b).is_err(), "bit {i} flipped");
        }
    }
}
