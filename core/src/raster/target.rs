//! The caller's framebuffer: colour in RGB565 or RGB888 plus a u16 depth buffer.

use super::{DEPTH_FAR, Error, MAX_DIM};

/// A colour buffer in one of the two supported pixel formats, row-major, top row first.
#[derive(Debug)]
pub enum Color<'a> {
    /// One `u16` per pixel: red in bits 15–11, green 10–5, blue 4–0 (native integer, not bytes).
    Rgb565(&'a mut [u16]),
    /// Three bytes per pixel: red, green, blue.
    Rgb888(&'a mut [u8]),
}

/// A framebuffer whose sizes have been checked: a whole `width × height` image, or a band of its
/// rows (for drawing a frame in horizontal bands where RAM holds only a band, handing each finished
/// band to a display driver). Drawing into a band writes exactly the pixels the whole image would
/// have in those rows.
#[derive(Debug)]
pub struct Target<'a> {
    pub(super) width: usize,
    /// Rows of the image.
    pub(super) height: usize,
    /// The image row held at row 0 of the buffers.
    pub(super) top: usize,
    /// Rows held, from `top` (`height − top` at most).
    pub(super) rows: usize,
    /// Rows the buffers have room for.
    capacity: usize,
    pub(super) color: Color<'a>,
    pub(super) depth: &'a mut [u16],
}

impl<'a> Target<'a> {
    /// Wraps caller buffers. `color` needs `width·height` entries (RGB565) or `3·width·height`
    /// bytes (RGB888), `depth` needs `width·height`; longer buffers are fine (the tail is unused).
    pub fn new(
        width: usize,
        height: usize,
        color: Color<'a>,
        depth: &'a mut [u16],
    ) -> Result<Self, Error> {
        Self::band(width, height, height, color, depth)
    }

    /// Wraps caller buffers for bands of `rows` rows of a `width × height` image, starting with the
    /// top band (image rows `0..rows`); `color` and `depth` need room for `width·rows` pixels as in
    /// [`Target::new`]. `rows` is at least 1 and at most `height`.
    pub fn band(
        width: usize,
        height: usize,
        rows: usize,
        color: Color<'a>,
        depth: &'a mut [u16],
    ) -> Result<Self, Error> {
        if width == 0 || height == 0 || width > MAX_DIM || height > MAX_DIM {
            return Err(Error::FramebufferSize { width, height });
        }
        if rows == 0 || rows > height {
            return Err(Error::FramebufferSize {
                width,
                height: rows,
            });
        }
        let pixels = width * rows;
        let (needed, max) = match &color {
            Color::Rgb565(c) => (pixels, c.len()),
            Color::Rgb888(c) => (3 * pixels, c.len()),
        };
        if max < needed {
            return Err(Error::CapacityExceeded { needed, max });
        }
        if depth.len() < pixels {
            return Err(Error::CapacityExceeded {
                needed: pixels,
                max: depth.len(),
            });
        }
        Ok(Target {
            width,
            height,
            top: 0,
            rows,
            capacity: rows,
            color,
            depth,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the image in pixels (of the whole image, also for a band).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The image row the buffers' first row holds (0 for a whole image).
    pub fn top(&self) -> usize {
        self.top
    }

    /// Image rows the buffers hold now, from [`Target::top`] (the last band may be shorter).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Whether the buffers hold the whole image.
    pub fn is_whole(&self) -> bool {
        self.rows == self.height
    }

    /// Moves the band to start at image row `top` (below the last row: an empty band), holding
    /// as many rows as fit. The pixels are left as they were; clear before drawing.
    pub fn set_top(&mut self, top: usize) {
        self.top = top.min(self.height);
        self.rows = self.capacity.min(self.height - self.top);
    }

    /// The held rows' colours when the buffer is RGB565 (`width · rows` entries, top row first).
    pub fn rgb565(&self) -> Option<&[u16]> {
        match &self.color {
            Color::Rgb565(c) => c.get(..self.width * self.rows),
            Color::Rgb888(_) => None,
        }
    }

    /// The held rows' colours when the buffer is RGB888 (`3 · width · rows` bytes, top row first).
    pub fn rgb888(&self) -> Option<&[u8]> {
        match &self.color {
            Color::Rgb888(c) => c.get(..3 * self.width * self.rows),
            Color::Rgb565(_) => None,
        }
    }

    /// Fills the held rows' colours with `rgb` and resets their depth to [`DEPTH_FAR`].
    pub fn clear(&mut self, rgb: [u8; 3]) {
        let pixels = self.width * self.rows;
        match &mut self.color {
            Color::Rgb565(c) => c
                .iter_mut()
                .take(pixels)
                .for_each(|p| *p = pack_rgb565(rgb)),
            Color::Rgb888(c) => c
                .chunks_exact_mut(3)
                .take(pixels)
                .for_each(|p| p.copy_from_slice(&rgb)),
        }
        self.depth
            .iter_mut()
            .take(pixels)
            .for_each(|d| *d = DEPTH_FAR);
    }

    /// Clears only the depth buffer (for drawing a second mesh that must not be hidden by the first).
    pub fn clear_depth(&mut self) {
        let pixels = self.width * self.rows;
        self.depth
            .iter_mut()
            .take(pixels)
            .for_each(|d| *d = DEPTH_FAR);
    }
}

/// RGB888 → RGB565, each channel rounded to the nearest level (`(v·31 + 127) / 255` for red and
/// blue, `(v·63 + 127) / 255` for green), so 0 and 255 map to the ends exactly.
pub const fn pack_rgb565(rgb: [u8; 3]) -> u16 {
    let r = (rgb[0] as u32 * 31 + 127) / 255;
    let g = (rgb[1] as u32 * 63 + 127) / 255;
    let b = (rgb[2] as u32 * 31 + 127) / 255;
    ((r << 11) | (g << 5) | b) as u16
}

/// RGB888 as `0x00RRGGBB`, the form the triangle loop stores in its shade table.
pub const fn pack_rgb888(rgb: [u8; 3]) -> u32 {
    ((rgb[0] as u32) << 16) | ((rgb[1] as u32) << 8) | rgb[2] as u32
}

/// A pixel format as seen by the inner loops: one packed colour written at a pixel index. Indices are
/// in range by construction (the loops clamp to the framebuffer); `get_mut` keeps it panic-free.
pub(super) trait Pixels {
    fn pack(rgb: [u8; 3]) -> u32;
    fn put(&mut self, index: usize, packed: u32);
}

pub(super) struct P565<'b>(pub &'b mut [u16]);
pub(super) struct P888<'b>(pub &'b mut [u8]);

impl Pixels for P565<'_> {
    #[inline(always)]
    fn pack(rgb: [u8; 3]) -> u32 {
        u32::from(pack_rgb565(rgb))
    }
    #[inline(always)]
    fn put(&mut self, index: usize, packed: u32) {
        if let Some(p) = self.0.get_mut(index) {
            *p = packed as u16;
        }
    }
}

impl Pixels for P888<'_> {
    #[inline(always)]
    fn pack(rgb: [u8; 3]) -> u32 {
        pack_rgb888(rgb)
    }
    #[inline(always)]
    fn put(&mut self, index: usize, packed: u32) {
        let i = 3 * index;
        if let Some(p) = self.0.get_mut(i..i + 3) {
            p.copy_from_slice(&[(packed >> 16) as u8, (packed >> 8) as u8, packed as u8]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb565_packing_is_exact() {
        assert_eq!(pack_rgb565([0, 0, 0]), 0x0000);
        assert_eq!(pack_rgb565([255, 255, 255]), 0xFFFF);
        assert_eq!(pack_rgb565([255, 0, 0]), 0xF800);
        assert_eq!(pack_rgb565([0, 255, 0]), 0x07E0);
        assert_eq!(pack_rgb565([0, 0, 255]), 0x001F);
        // 128·31 = 3968, +127 = 4095, /255 = 16 → 0b10000 in red; 128·63 = 8064, +127 = 8191,
        // /255 = 32 in green; 4·31 + 127 = 251, /255 = 0 in blue (4 is below half a level).
        assert_eq!(pack_rgb565([128, 128, 4]), (16 << 11) | (32 << 5));
        // 5·31 + 127 = 282 → 1 (5 is above half a blue level, 255/62 ≈ 4.1).
        assert_eq!(pack_rgb565([0, 0, 5]), 1);
        assert_eq!(pack_rgb888([0x12, 0x34, 0x56]), 0x123456);
    }

    #[test]
    fn a_band_holds_its_rows_and_moves_down_the_image() {
        let (mut c, mut d) = ([0u16; 4 * 3], [0u16; 4 * 3]);
        for rows in [0, 11] {
            assert_eq!(
                Target::band(4, 10, rows, Color::Rgb565(&mut c), &mut d).unwrap_err(),
                Error::FramebufferSize {
                    width: 4,
                    height: rows
                }
            );
        }
        assert_eq!(
            Target::band(4, 10, 4, Color::Rgb565(&mut c), &mut d).unwrap_err(),
            Error::CapacityExceeded {
                needed: 16,
                max: 12
            }
        );
        let mut t = Target::band(4, 10, 3, Color::Rgb565(&mut c), &mut d).unwrap();
        assert_eq!(
            (t.top(), t.rows(), t.height(), t.is_whole()),
            (0, 3, 10, false)
        );
        t.set_top(9);
        assert_eq!((t.top(), t.rows()), (9, 1), "the last band is shorter");
        t.clear([255, 0, 0]);
        assert_eq!(t.rgb565().unwrap(), &[0xF800; 4]);
        t.set_top(12);
        assert_eq!((t.top(), t.rows()), (10, 0), "past the image: empty");
        assert!(
            c[4..].iter().all(|&p| p == 0),
            "only the held row was cleared"
        );
        let whole = Target::new(4, 3, Color::Rgb565(&mut c), &mut d).unwrap();
        assert!(whole.is_whole() && whole.rgb888().is_none());
    }

    #[test]
    fn sizes_are_checked() {
        let mut c = [0u16; 12];
        let mut d = [0u16; 12];
        assert_eq!(
            Target::new(0, 3, Color::Rgb565(&mut c), &mut d).unwrap_err(),
            Error::FramebufferSize {
                width: 0,
                height: 3
            }
        );
        assert_eq!(
            Target::new(MAX_DIM + 1, 1, Color::Rgb565(&mut c), &mut d).unwrap_err(),
            Error::FramebufferSize {
                width: MAX_DIM + 1,
                height: 1
            }
        );
        assert_eq!(
            Target::new(4, 4, Color::Rgb565(&mut c), &mut d).unwrap_err(),
            Error::CapacityExceeded {
                needed: 16,
                max: 12
            }
        );
        let mut c8 = [0u8; 35];
        assert_eq!(
            Target::new(4, 3, Color::Rgb888(&mut c8), &mut d).unwrap_err(),
            Error::CapacityExceeded {
                needed: 36,
                max: 35
            }
        );
        let mut d2 = [0u16; 11];
        assert_eq!(
            Target::new(4, 3, Color::Rgb565(&mut c), &mut d2).unwrap_err(),
            Error::CapacityExceeded {
                needed: 12,
                max: 11
            }
        );
        let mut t = Target::new(4, 3, Color::Rgb565(&mut c), &mut d).unwrap();
        t.clear([255, 0, 0]);
        assert!(c.iter().all(|&p| p == 0xF800));
        assert!(d.iter().all(|&z| z == DEPTH_FAR));
    }
}
