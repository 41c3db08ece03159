//! The loss-curve picture (`loss.png`).

use image::{ImageFormat, Rgb, RgbImage};

const W: u32 = 800;
const H: u32 = 500;
const MARGIN: u32 = 70;

fn line(img: &mut RgbImage, (x0, y0): (f32, f32), (x1, y1): (f32, f32), c: Rgb<u8>) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let f = i as f32 / n as f32;
        let (x, y) = (x0 + (x1 - x0) * f, y0 + (y1 - y0) * f);
        for (dx, dy) in [(0i32, 0i32), (1, 0), (0, 1)] {
            let (px, py) = (x.round() as i32 + dx, y.round() as i32 + dy);
            if px >= 0 && py >= 0 && (px as u32) < W && (py as u32) < H {
                img.put_pixel(px as u32, py as u32, c);
            }
        }
    }
}

/// 3×5 glyphs of the few characters the labels use, one row per entry, bit 2 = left column.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '-' => [0, 0, 7, 0, 0],
        'E' => [7, 4, 7, 4, 7],
        'a' => [0, 3, 5, 5, 3],
        'd' => [1, 3, 5, 5, 3],
        'e' => [2, 5, 7, 4, 3],
        'i' => [2, 0, 2, 2, 2],
        'n' => [0, 6, 5, 5, 5],
        'p' => [0, 6, 5, 6, 4],
        'r' => [0, 6, 5, 4, 4],
        's' => [3, 4, 2, 1, 6],
        't' => [2, 7, 2, 2, 3],
        'v' => [0, 5, 5, 5, 2],
        _ => [0; 5],
    }
}

/// Draws `text` with its top-left corner at (x, y), 3 pixels per glyph pixel.
fn text(img: &mut RgbImage, x: i32, y: i32, text: &str, c: Rgb<u8>) {
    const S: i32 = 3;
    for (n, ch) in text.chars().enumerate() {
        for (r, bits) in glyph(ch).iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    for dy in 0..S {
                        for dx in 0..S {
                            let px = x + (n as i32 * 4 + col) * S + dx;
                            let py = y + r as i32 * S + dy;
                            if px >= 0 && py >= 0 && (px as u32) < W && (py as u32) < H {
                                img.put_pixel(px as u32, py as u32, c);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// PNG of train (blue) and dev (red) loss against step, log-scale y with a grey line and a
/// `1E-k` label per decade, the last step under the right end of the x axis, and a legend.
pub fn loss_png(train: &[(usize, f32)], dev: &[(usize, f32)]) -> anyhow::Result<Vec<u8>> {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let all = train
        .iter()
        .chain(dev)
        .filter(|p| p.1.is_finite() && p.1 > 0.0);
    let (mut lo, mut hi, mut smax) = (f32::INFINITY, f32::NEG_INFINITY, 1usize);
    for &(s, l) in all {
        lo = lo.min(l.log10());
        hi = hi.max(l.log10());
        smax = smax.max(s);
    }
    if !lo.is_finite() {
        lo = -1.0;
        hi = 0.0;
    }
    let (lo, hi) = (lo.floor(), hi.ceil().max(lo.floor() + 1.0));
    let (x0, x1, y0, y1) = (
        MARGIN as f32,
        (W - MARGIN) as f32,
        (H - MARGIN) as f32,
        MARGIN as f32,
    );
    let to_px = |s: usize, l: f32| {
        (
            x0 + (x1 - x0) * s as f32 / smax as f32,
            y0 + (y1 - y0) * (l.log10() - lo) / (hi - lo),
        )
    };
    let mut decade = lo;
    while decade <= hi {
        let y = y0 + (y1 - y0) * (decade - lo) / (hi - lo);
        line(&mut img, (x0, y), (x1, y), Rgb([220, 220, 220]));
        line(&mut img, (x0 - 8.0, y), (x0, y), Rgb([0, 0, 0]));
        let label = format!("1E{}", decade as i32);
        text(&mut img, 4, y as i32 - 7, &label, Rgb([0, 0, 0]));
        decade += 1.0;
    }
    line(&mut img, (x0, y0), (x1, y0), Rgb([0, 0, 0]));
    line(&mut img, (x0, y0), (x0, y1), Rgb([0, 0, 0]));
    let black = Rgb([0, 0, 0]);
    text(&mut img, x0 as i32 - 4, y0 as i32 + 10, "0", black);
    let last = smax.to_string();
    text(
        &mut img,
        x1 as i32 - 12 * last.len() as i32 + 3,
        y0 as i32 + 10,
        &last,
        black,
    );
    text(
        &mut img,
        ((x0 + x1) / 2.0) as i32 - 24,
        y0 as i32 + 30,
        "step",
        black,
    );
    text(&mut img, x1 as i32 - 150, 15, "train", Rgb([30, 90, 220]));
    text(&mut img, x1 as i32 - 60, 15, "dev", Rgb([220, 40, 40]));
    for (curve, colour) in [(train, Rgb([30, 90, 220])), (dev, Rgb([220, 40, 40]))] {
        let pts: Vec<_> = curve
            .iter()
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .map(|&(s, l)| to_px(s, l))
            .collect();
        for w in pts.windows(2) {
            line(&mut img, w[0], w[1], colour);
        }
        for &p in &pts {
            line(&mut img, (p.0 - 2.0, p.1), (p.0 + 2.0, p.1), colour);
        }
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, ImageFormat::Png)?;
    Ok(bytes.into_inner())
}
