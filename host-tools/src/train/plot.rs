//! The loss-curve picture (`loss.png`): train (blue) and dev (red) loss against step on a log y
//! axis with a grid line and label per decade, axis titles and a legend.
//!
//! Drawn with plotters' bitmap backend into an RGB buffer and encoded by `image`. The text is set in
//! DejaVu Sans, bundled in `host-tools/assets/fonts/` (subset to ASCII), so a machine without
//! system fonts or fontconfig draws the same picture.

use std::sync::OnceLock;

use crate::output::RgbImage;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

const W: u32 = 800;
const H: u32 = 500;
const TRAIN: RGBColor = RGBColor(30, 90, 220);
const DEV: RGBColor = RGBColor(220, 40, 40);

/// The family name the chart's text asks for, registered from the bundled font.
const FAMILY: &str = "sans-serif";
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-ascii.ttf");

/// Registers the bundled font under [`FAMILY`] once per process.
fn register_bundled_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    anyhow::ensure!(ok, "the bundled plot font is not a valid TrueType font");
    Ok(())
}

/// The positive, finite points of a curve, as (step, loss).
fn plotted(curve: &[(usize, f32)]) -> Vec<(f64, f64)> {
    curve
        .iter()
        .filter(|p| p.1.is_finite() && p.1 > 0.0)
        .map(|&(s, l)| (s as f64, f64::from(l)))
        .collect()
}

/// The y range: whole decades around every plotted loss, at least one decade (0.1..1 when there is
/// nothing to plot).
fn decades(points: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in points {
        lo = lo.min(l.log10());
        hi = hi.max(l.log10());
    }
    if !lo.is_finite() {
        return (0.1, 1.0);
    }
    let (lo, hi) = (lo.floor(), hi.ceil().max(lo.floor() + 1.0));
    (10f64.powf(lo), 10f64.powf(hi))
}

/// PNG of train and dev loss against step.
pub fn loss_png(train: &[(usize, f32)], dev: &[(usize, f32)]) -> anyhow::Result<Vec<u8>> {
    register_bundled_font()?;
    let (train, dev) = (plotted(train), plotted(dev));
    let steps = train.iter().chain(&dev).map(|p| p.0).fold(1.0, f64::max);
    let (lo, hi) = decades(train.iter().chain(&dev).map(|p| p.1));
    let mut rgb = vec![0u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (W, H)).into_drawing_area();
        let draw = |e| anyhow::anyhow!("drawing the loss plot: {e}");
        root.fill(&WHITE).map_err(draw)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(20)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..steps, (lo..hi).log_scale())
            .map_err(draw)?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("loss")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style((FAMILY, 15))
            .draw()
            .map_err(draw)?;
        for (points, colour, name) in [(train, TRAIN, "train"), (dev, DEV, "dev")] {
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(draw)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FAMILY, 15))
            .background_style(WHITE)
            .border_style(BLACK)
            .draw()
            .map_err(draw)?;
        root.present().map_err(draw)?;
    }
    let img = RgbImage::from_raw(W, H, rgb)
        .ok_or_else(|| anyhow::anyhow!("the loss plot buffer is not {W}x{H} RGB"))?;
    img.png()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plot_is_a_png_with_both_curves_and_text() {
        let train: Vec<(usize, f32)> = (1..=20).map(|s| (s * 10, 1.0 / s as f32)).collect();
        let dev = [(50, 0.3), (100, 0.2), (150, f32::NAN), (200, 0.08)];
        let png = loss_png(&train, &dev).unwrap();
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (W, H));
        let count = |c: RGBColor| img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
        assert!(count(TRAIN) > 200, "train curve");
        assert!(count(DEV) > 100, "dev curve");
        // Labels and titles are dark anti-aliased text, not just the black axes.
        let dark = img
            .pixels()
            .filter(|p| p.0.iter().all(|&v| v < 100))
            .count();
        assert!(dark > 2000, "{dark} dark pixels");
    }

    #[test]
    fn an_empty_or_non_positive_run_still_draws() {
        for curve in [&[][..], &[(0, 0.0), (1, f32::INFINITY)][..]] {
            let png = loss_png(curve, curve).unwrap();
            assert!(image::load_from_memory(&png).is_ok());
        }
        assert_eq!(decades([0.05, 0.4].into_iter()), (0.01, 1.0));
        assert_eq!(decades([0.5].into_iter()), (0.1, 1.0));
    }
}
