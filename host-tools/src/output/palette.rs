//! 256 colours for a GIF frame that keep the small features a viewer reads: the lips, the brows,
//! the edge of a finger against the shirt.
//!
//! NeuQuant (the `color_quant` crate, the GIF encoder's own quantizer) learns a palette from the
//! pixels it is shown, so every palette entry goes where the pixels are: a 320×240 avatar frame is
//! mostly background, shirt and skin, and the lips (about 0.2 % of the pixels) were merged into the
//! skin around them. Here NeuQuant is shown each distinct colour of the frame `count^0.25` times
//! ([`SAMPLE_EXPONENT`]), so a small region gets entries of its own, and one k-means step with the
//! true counts then gives the large regions their exact colours back. Measured on BERLIN by
//! `tests/outputs.rs::gif_frames_keep_the_lips`: 95 % of the lip pixels stay lip-red (none did).

use std::collections::HashMap;

use super::RgbImage;

/// Colours in a GIF palette.
pub const COLOURS: usize = 256;

/// `frame` as a palette (`COLOURS` RGB triples at most) and one palette index per pixel.
pub fn quantize(frame: &RgbImage) -> (Vec<u8>, Vec<u8>) {
    let mut counts: HashMap<[u8; 3], u32> = HashMap::new();
    for p in frame.pixels() {
        *counts.entry(p.0).or_default() += 1;
    }
    let mut distinct: Vec<([u8; 3], u32)> = counts.into_iter().collect();
    // Sorted so that the palette does not depend on the hash map's order.
    distinct.sort_unstable();
    if distinct.len() <= COLOURS {
        // Every colour fits: the frame is exact.
        let index: HashMap<[u8; 3], u8> = distinct
            .iter()
            .enumerate()
            .map(|(i, (c, _))| (*c, i as u8))
            .collect();
        let palette = distinct.iter().flat_map(|(c, _)| *c).collect();
        let pixels = frame.pixels().map(|p| index[&p.0]).collect();
        return (palette, pixels);
    }
    let mut sample = Vec::new();
    for (c, n) in &distinct {
        let times = (*n as f64).powf(SAMPLE_EXPONENT).ceil() as usize;
        for _ in 0..times {
            sample.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    let mut palette: Vec<[u8; 3]> = color_quant::NeuQuant::new(1, COLOURS, &sample)
        .color_map_rgb()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    // One k-means step with the true pixel counts: each entry moves to the mean of the colours
    // nearest to it, so a large flat region (the background) gets its exact colour back.
    let nearest_all = |palette: &[[u8; 3]]| -> Vec<usize> {
        distinct.iter().map(|(c, _)| nearest(palette, *c)).collect()
    };
    let members = nearest_all(&palette);
    let mut sums = vec![([0u64; 3], 0u64); palette.len()];
    for ((c, n), &k) in distinct.iter().zip(&members) {
        for (s, v) in sums[k].0.iter_mut().zip(c) {
            *s += u64::from(*v) * u64::from(*n);
        }
        sums[k].1 += u64::from(*n);
    }
    for (entry, (sum, n)) in palette.iter_mut().zip(&sums) {
        if *n > 0 {
            *entry = sum.map(|s| ((s + n / 2) / n) as u8);
        }
    }
    let index: HashMap<[u8; 3], u8> = distinct
        .iter()
        .zip(nearest_all(&palette))
        .map(|((c, _), k)| (*c, k as u8))
        .collect();
    let pixels = frame.pixels().map(|p| index[&p.0]).collect();
    (palette.into_iter().flatten().collect(), pixels)
}

/// NeuQuant sees each distinct colour `count^SAMPLE_EXPONENT` times. Measured on BERLIN (lip
/// pixels still lip-red in the GIF, and the mean error over the frame): 1 (plain NeuQuant) kept
/// none of the lips; 0.5 kept 26 %; 0.25 kept 48 % — before the k-means step, which restores the
/// large regions' accuracy that the low exponent costs (see the module test and
/// `tests/outputs.rs::gif_frames_keep_the_lips`).
const SAMPLE_EXPONENT: f64 = 0.25;

/// Index of the palette entry closest to `c` (squared RGB distance).
fn nearest(palette: &[[u8; 3]], c: [u8; 3]) -> usize {
    let d = |p: &[u8; 3]| -> u32 {
        (0..3)
            .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2) as u32)
            .sum()
    };
    (0..palette.len())
        .min_by_key(|&k| d(&palette[k]))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::Rgb;

    /// A frame like the avatar's: a dark background, a shaded shirt and skin filling most of it,
    /// and a small patch of lip colour.
    fn frame() -> RgbImage {
        RgbImage::from_fn(320, 240, |x, y| {
            let t = (x + y) as f32 / 560.0;
            let shade = |c: [f32; 3]| Rgb(c.map(|v| (v * (0.55 + 0.45 * t)) as u8));
            if (150..166).contains(&x) && (70..80).contains(&y) {
                shade([190.0, 105.0, 94.0])
            } else if y < 120 && (100..220).contains(&x) {
                shade([230.0, 180.0, 150.0])
            } else if y >= 120 && (60..260).contains(&x) {
                shade([40.0, 70.0, 200.0])
            } else {
                Rgb([24, 24, 30])
            }
        })
    }

    #[test]
    fn a_small_patch_keeps_a_colour_of_its_own() {
        let f = frame();
        let (palette, pixels) = quantize(&f);
        assert!(palette.len() <= 3 * COLOURS);
        let mut worst = 0i32;
        for (i, p) in f.pixels().enumerate() {
            let k = usize::from(pixels[i]) * 3;
            let err = (0..3)
                .map(|c| (i32::from(p.0[c]) - i32::from(palette[k + c])).abs())
                .max()
                .unwrap_or(0);
            let (x, y) = (i % 320, i / 320);
            if (150..166).contains(&x) && (70..80).contains(&y) {
                worst = worst.max(err);
            }
        }
        // The lip patch stays within a few levels of its true colour (the skin is ~40 away).
        assert!(worst <= 8, "lip patch off by {worst}");
    }

    #[test]
    fn few_colours_are_kept_exactly() {
        let f = RgbImage::from_fn(8, 8, |x, _| Rgb([x as u8 * 30, 0, 0]));
        let (palette, pixels) = quantize(&f);
        for (i, p) in f.pixels().enumerate() {
            let k = usize::from(pixels[i]) * 3;
            assert_eq!(&palette[k..k + 3], &p.0);
        }
    }
}
