//! Static activation scales (docs/DESIGN.md §5): every int8 matmul input gets one symmetric
//! per-tensor scale `c / 127`, where the clip `c` is chosen from the absolute values the decoder
//! saw at that input while decoding calibration data in float. The device quantises the KV
//! caches with them; Linear inputs and queries it quantises per row, these scales being the
//! fallback for a row with no finite maximum.
//!
//! Values are collected in a histogram of `|x|` with [`BINS`] equal bins whose width doubles (pairs of
//! bins merge) whenever a value falls past the end, so memory stays fixed however much data is
//! observed and no value is ever dropped. Clips and clipping fractions are therefore known to one bin
//! (≤ 1/[`BINS`] of the largest value, relative).
//!
//! Methods:
//! - `absmax`: `c` = the largest value. No clipping, but one outlier coarsens every other value's step.
//! - `percentile`: `c` = the 99.99th percentile of `|x|`: a fixed tail fraction is clipped whatever the
//!   distribution's shape.
//! - `mse`: `c` minimises the expected squared error of quantise-dequantise over the observed
//!   distribution, clipping error `(|x| − c)²` above `c` plus uniform rounding noise `Δ²/12`,
//!   `Δ = c/127`, below it.
//!
//! The default is `percentile`: in attention and residual streams the rare large values carry
//! signal, so `mse`, which weighs every value alike and clips them, costs more downstream than a
//! coarser step; `absmax` lets single outliers coarsen every step. The comparison that chose it is
//! in docs/CALIBRATION.md.

use std::collections::BTreeMap;

use anyhow::Result;
use stgt_core::decode::{Decoder, MemoryPlan};
use stgt_core::graph::JOINTS;
use stgt_weights::model::ModelView;

use crate::dataset::Sample;
use crate::device::{core_err, forced_input, observed_joints};

/// Bins per histogram.
pub const BINS: usize = 2048;

/// The percentile of `percentile` calibration.
pub const PERCENTILE: f64 = 99.99;

/// Candidate clips tried by `mse`: bin edges spaced `BINS / MSE_CANDIDATES` bins apart.
const MSE_CANDIDATES: usize = 512;

/// How a clip is chosen from a histogram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Method {
    /// The 99.99th percentile of |x|.
    Percentile,
    /// The clip minimising expected quantisation MSE.
    Mse,
    /// The largest |x| seen.
    Absmax,
}

/// Histogram of absolute values.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    width: f64,
    counts: Vec<u64>,
    total: u64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Histogram {
            width: 0.0,
            counts: vec![0; BINS],
            total: 0,
            max: 0.0,
        }
    }

    /// Values observed (non-finite ones are skipped: the float decoder never produces them on real
    /// data, and counting them would poison every clip).
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The largest |x| seen.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Adds values.
    pub fn add(&mut self, values: &[f32]) {
        for &v in values {
            if !v.is_finite() {
                continue;
            }
            let a = f64::from(v).abs();
            self.total += 1;
            self.max = self.max.max(a);
            if a == 0.0 {
                self.counts[0] += 1;
                continue;
            }
            if self.width == 0.0 {
                // First non-zero value sits at the middle of the range.
                self.width = 2.0 * a / BINS as f64;
            }
            while a >= self.width * BINS as f64 {
                self.grow();
            }
            let bin = ((a / self.width) as usize).min(BINS - 1);
            self.counts[bin] += 1;
        }
    }

    fn grow(&mut self) {
        for i in 0..BINS / 2 {
            self.counts[i] = self.counts[2 * i] + self.counts[2 * i + 1];
        }
        self.counts[BINS / 2..].fill(0);
        self.width *= 2.0;
    }

    /// The clip of `method` (0 for an all-zero or empty histogram).
    pub fn clip(&self, method: Method) -> f64 {
        if self.max == 0.0 {
            return 0.0;
        }
        match method {
            Method::Absmax => self.max,
            Method::Percentile => self.percentile(PERCENTILE / 100.0),
            Method::Mse => self.mse_clip(),
        }
    }

    /// Upper edge of the first bin where the cumulative count reaches `q · total`, capped at max.
    fn percentile(&self, q: f64) -> f64 {
        let need = (q * self.total as f64).ceil() as u64;
        let mut acc = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= need {
                return ((i + 1) as f64 * self.width).min(self.max);
            }
        }
        self.max
    }

    /// Expected squared error of clipping at `c` with 127 levels, bins represented by their centres.
    pub fn mse(&self, c: f64) -> f64 {
        let step = c / 127.0;
        let noise = step * step / 12.0;
        let mut err = 0.0;
        for (i, &n) in self.counts.iter().enumerate() {
            if n == 0 {
                continue;
            }
            let v = (i as f64 + 0.5) * self.width;
            let e = if v > c { (v - c) * (v - c) } else { noise };
            err += e * n as f64;
        }
        err / self.total.max(1) as f64
    }

    fn mse_clip(&self) -> f64 {
        let stride = BINS / MSE_CANDIDATES;
        let mut best = (self.mse(self.max), self.max);
        for k in 1..=MSE_CANDIDATES {
            let c = (k * stride) as f64 * self.width;
            if c >= self.max {
                break;
            }
            let e = self.mse(c);
            if e < best.0 {
                best = (e, c);
            }
        }
        best.1
    }

    /// Fraction of observed values above `c` (to one bin: bins whose lower edge is ≥ `c`).
    pub fn clipped_fraction(&self, c: f64) -> f64 {
        if self.total == 0 || c >= self.max {
            return 0.0;
        }
        let first = (c / self.width).ceil() as usize;
        let above: u64 = self.counts.iter().skip(first).sum();
        above as f64 / self.total as f64
    }
}

/// One histogram per matmul input, keyed by the weight tensor it multiplies.
#[derive(Debug, Clone, Default)]
pub struct Calibration {
    /// Histograms by weight tensor name.
    pub inputs: BTreeMap<String, Histogram>,
    /// Input width of each linear weight whose per-channel input mean is collected (bias correction).
    pub widths: BTreeMap<String, usize>,
    /// Per-input-channel sums and row counts of those inputs.
    pub sums: BTreeMap<String, (Vec<f64>, u64)>,
}

impl Calibration {
    /// Records the input values of the matmul with weight `name`.
    pub fn observe(&mut self, name: &str, values: &[f32]) {
        if let Some(h) = self.inputs.get_mut(name) {
            h.add(values);
        } else {
            let mut h = Histogram::new();
            h.add(values);
            self.inputs.insert(name.to_string(), h);
        }
        if let Some(&w) = self.widths.get(name)
            && w > 0
            && values.len().is_multiple_of(w)
        {
            let (sum, rows) = self
                .sums
                .entry(name.to_string())
                .or_insert_with(|| (vec![0.0; w], 0));
            for row in values.chunks_exact(w) {
                for (a, &x) in sum.iter_mut().zip(row) {
                    *a += f64::from(x);
                }
            }
            *rows += (values.len() / w) as u64;
        }
    }

    /// Mean input of each channel of the matmul with weight `name`, if observed.
    pub fn input_mean(&self, name: &str) -> Option<Vec<f64>> {
        let (sum, rows) = self.sums.get(name)?;
        (*rows > 0).then(|| sum.iter().map(|s| s / *rows as f64).collect())
    }

    /// Decodes each sample twice in the decoder's float calibration mode, observing every product
    /// input: teacher-forced on its ground-truth frames (the real pose distribution the model was
    /// trained on) and free-running from the rest frame until the counter stops it (what the device
    /// actually sees at run time: its own outputs, drift included, and frames past the true end).
    /// Samples with a gloss the model does not know are skipped and counted.
    pub fn decode(view: &ModelView<'_>, samples: &[Sample]) -> Result<(Self, usize, usize)> {
        let max_glosses = samples.iter().map(|s| s.glosses.len()).max().unwrap_or(1);
        let max_glosses = max_glosses.min(usize::from(view.config().max_glosses));
        let plan = MemoryPlan::for_calibration(view, max_glosses).map_err(core_err)?;
        let mut f32_buf = vec![0f32; plan.f32_words];
        let mut i8_buf = vec![0i8; plan.i8_bytes];
        let mut cal = Calibration::default();
        for t in view.tensors() {
            if t.dtype() == stgt_weights::DType::I8
                && t.name().ends_with(".weight")
                && let Some(&w) = t.shape().get(1)
            {
                cal.widths.insert(t.name().to_string(), usize::try_from(w)?);
            }
        }
        let observed = observed_joints(view);
        let (mut used, mut frames) = (0, 0);
        let bar = indicatif::ProgressBar::new(samples.len() as u64);
        bar.set_message("calibrating");
        let max_frames = usize::from(view.config().max_frames);
        for s in samples {
            bar.inc(1);
            let Some(ids) = s
                .glosses
                .iter()
                .map(|g| view.gloss_id(g))
                .collect::<Option<Vec<u16>>>()
            else {
                continue;
            };
            if ids.len() > max_glosses {
                continue;
            }
            used += 1;
            let mut out = [[0f32; 3]; JOINTS];
            {
                let mut dec =
                    Decoder::start_calibrating(view, &ids, &mut f32_buf, &mut i8_buf, &mut cal)
                        .map_err(core_err)?;
                let rest = *dec.rest_frame();
                let mut prev = rest;
                for gt in s.frames.iter().take(max_frames) {
                    dec.next_frame_forced(&prev, &mut out).map_err(core_err)?;
                    prev = forced_input(gt, &rest, &observed);
                    frames += 1;
                }
            }
            let mut dec =
                Decoder::start_calibrating(view, &ids, &mut f32_buf, &mut i8_buf, &mut cal)
                    .map_err(core_err)?;
            while dec.next_frame(&mut out).map_err(core_err)?.is_some() {
                frames += 1;
            }
        }
        bar.finish_and_clear();
        Ok((cal, used, frames))
    }
}

impl stgt_core::decode::Observer for Calibration {
    fn observe(&mut self, tensor: &str, input: &[f32]) {
        Calibration::observe(self, tensor, input);
    }
}

/// Chosen scale of one activation input, with its statistics.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InputScale {
    /// Weight tensor (or scale tensor) name.
    pub name: String,
    /// Values observed.
    pub observed: u64,
    /// Largest |x|.
    pub max: f64,
    /// The clip.
    pub clip: f64,
    /// `clip / 127`.
    pub scale: f32,
    /// Fraction of observed values beyond the clip.
    pub clipped: f64,
}

/// Scales of every observed input under `method`.
pub fn scales(cal: &Calibration, method: Method) -> Vec<InputScale> {
    cal.inputs
        .iter()
        .map(|(name, h)| {
            let clip = h.clip(method);
            InputScale {
                name: name.clone(),
                observed: h.total(),
                max: h.max(),
                clip,
                scale: (clip / 127.0) as f32,
                clipped: h.clipped_fraction(clip),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absmax_is_the_largest_value_and_clips_nothing() {
        let mut h = Histogram::new();
        h.add(&[0.5, -3.0, 1.0, f32::NAN, 2.0]);
        assert_eq!(h.total(), 4);
        assert_eq!(h.clip(Method::Absmax), 3.0);
        assert_eq!(h.clipped_fraction(3.0), 0.0);
    }

    #[test]
    fn growing_keeps_every_count() {
        let mut h = Histogram::new();
        h.add(&[1e-3]);
        h.add(&[1e3, -5.0, 7.0]);
        assert_eq!(h.counts.iter().sum::<u64>(), 4);
        assert!(h.width * BINS as f64 > 1e3);
    }

    #[test]
    fn percentile_and_mse_cut_a_lone_outlier() {
        // 10⁶ values uniform on [0, 1) and one at 100: the 99.99th percentile sits near 1 (100
        // values allowed above it). For MSE with clip c in [1, 100], the error is
        // c²/(127²·12) (rounding, nearly all values) + (100 − c)²/10⁶ (the outlier), minimal at
        // c* = 100 / (1 + 10⁶/(127²·12)) ≈ 16.2: far below absmax's 100.
        let mut h = Histogram::new();
        let v: Vec<f32> = (0..1_000_000).map(|i| i as f32 / 1_000_000.0).collect();
        h.add(&v);
        h.add(&[100.0]);
        let p = h.clip(Method::Percentile);
        assert!((0.95..=1.1).contains(&p), "percentile clip {p}");
        let m = h.clip(Method::Mse);
        let want = 100.0 / (1.0 + 1e6 / (127.0f64 * 127.0 * 12.0));
        assert!((m - want).abs() < 0.5, "mse clip {m}, analytic {want}");
        assert!(h.mse(m) < h.mse(100.0));
        // Only the outlier is clipped, to histogram resolution (one bin = 100/1024 here).
        assert!(h.clipped_fraction(1.2) <= 2.0 / 1_000_001.0);
    }

    #[test]
    fn mse_of_uniform_data_is_rounding_noise() {
        // Uniform on [0, 1], clipped at 1: error is Δ²/12 with Δ = 1/127 (to histogram resolution:
        // bins are represented by their centres, so the top bin's centre may lie past the clip).
        let mut h = Histogram::new();
        let v: Vec<f32> = (0..=10_000).map(|i| i as f32 / 10_000.0).collect();
        h.add(&v);
        let e = h.mse(h.max());
        let want = (1.0 / 127.0f64).powi(2) / 12.0;
        assert!((e - want).abs() < 0.05 * want, "{e} vs {want}");
    }
}
