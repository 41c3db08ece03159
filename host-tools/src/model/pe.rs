//! Sinusoidal positional encoding, eq. 4: `PE(p, 2i) = sin(p / 10000^(2i/d))`, `PE(p, 2i+1) = cos(…)`.

use candle_core::{Device, Result, Tensor};

/// Rows `start..start + len` of the encoding, shape `len × d`.
pub fn sinusoidal(start: usize, len: usize, d: usize, device: &Device) -> Result<Tensor> {
    let mut values = Vec::with_capacity(len * d);
    for p in start..start + len {
        for c in 0..d {
            let i2 = (c - c % 2) as f64;
            let angle = p as f64 / 10000f64.powf(i2 / d as f64);
            values.push(if c % 2 == 0 { angle.sin() } else { angle.cos() } as f32);
        }
    }
    Tensor::from_vec(values, (len, d), device)
}
