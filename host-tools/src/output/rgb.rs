//! The RGB frame every panel is drawn into and every output is written from: 8 bits a channel,
//! row-major. Our own small type rather than the `image` crate's, so the lean build (`sign`,
//! `render`) does not compile a general image library and its colour management for one buffer.

use anyhow::{Context, Result};
use std::path::Path;

/// One pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Rgb(pub [u8; 3]);

/// An RGB image, `width × height` pixels, row-major, three bytes a pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl RgbImage {
    /// Black.
    pub fn new(width: u32, height: u32) -> RgbImage {
        RgbImage::from_pixel(width, height, Rgb([0; 3]))
    }

    /// Every pixel `p`.
    pub fn from_pixel(width: u32, height: u32, p: Rgb) -> RgbImage {
        let n = width as usize * height as usize;
        RgbImage {
            width,
            height,
            data: p.0.repeat(n),
        }
    }

    /// Pixel `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> Rgb) -> RgbImage {
        let mut data = Vec::with_capacity(width as usize * height as usize * 3);
        for y in 0..height {
            for x in 0..width {
                data.extend_from_slice(&f(x, y).0);
            }
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    /// The image over `data` (three bytes a pixel), or `None` if its length is not the size's.
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Option<RgbImage> {
        (data.len() == width as usize * height as usize * 3).then_some(RgbImage {
            width,
            height,
            data,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// `(width, height)`.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The bytes, row-major, three a pixel.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// Every pixel, row by row.
    pub fn pixels(&self) -> impl Iterator<Item = Rgb> + '_ {
        self.data.as_chunks::<3>().0.iter().map(|&p| Rgb(p))
    }

    fn at(&self, x: u32, y: u32) -> usize {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside {}x{}",
            self.width,
            self.height
        );
        (y as usize * self.width as usize + x as usize) * 3
    }

    /// Pixel `(x, y)`; panics outside the image (a drawing bug, not an input).
    pub fn get_pixel(&self, x: u32, y: u32) -> Rgb {
        let i = self.at(x, y);
        Rgb([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    /// Sets pixel `(x, y)`; panics outside the image (a drawing bug, not an input).
    pub fn put_pixel(&mut self, x: u32, y: u32, p: Rgb) {
        let i = self.at(x, y);
        self.data[i..i + 3].copy_from_slice(&p.0);
    }

    /// The image as a PNG file's bytes.
    pub fn png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().context("writing a PNG header")?;
        w.write_image_data(&self.data)
            .context("writing PNG image data")?;
        w.finish().context("finishing a PNG")?;
        Ok(out)
    }

    /// Writes the image to `path` as a PNG.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.png()?).with_context(|| format!("writing {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_round_trip_through_a_png() {
        let img = RgbImage::from_fn(5, 3, |x, y| Rgb([x as u8 * 40, y as u8 * 80, 7]));
        assert_eq!(img.get_pixel(4, 2), Rgb([160, 160, 7]));
        assert_eq!(img.pixels().count(), 15);
        let back = image::load_from_memory(&img.png().unwrap())
            .unwrap()
            .to_rgb8();
        assert_eq!(back.dimensions(), (5, 3));
        assert_eq!(back.as_raw().as_slice(), img.as_raw());
        assert!(RgbImage::from_raw(2, 2, vec![0; 11]).is_none());
        let mut m = RgbImage::new(2, 1);
        m.put_pixel(1, 0, Rgb([1, 2, 3]));
        assert_eq!(m.as_raw(), [0, 0, 0, 1, 2, 3]);
    }
}
