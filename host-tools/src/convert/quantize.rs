//! Float checkpoint tensors → model-file tensors (docs/DESIGN.md §5): every linear weight (rank 2,
//! `[out, in]`, including the gloss embedding) becomes `I8` with one symmetric scale per output
//! channel (`stgt_core::quant::quantize_per_channel`); biases, LayerNorm parameters, graph biases
//! and buffers stay `F32`. Names are kept exactly as in docs/TENSORS.md.

use anyhow::{Context, Result};
use stgt_weights::model::TensorData;

/// Weight quantisation error of one tensor.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WeightError {
    /// Tensor name.
    pub name: String,
    /// `[out, in]`.
    pub shape: [usize; 2],
    /// `‖W − Ŵ‖ / ‖W‖` over the whole tensor (0 for an all-zero tensor).
    pub rel_rms: f64,
}

/// Quantises one linear weight `[out, in]`; the input scale is filled in by calibration.
pub fn linear(name: &str, dims: [usize; 2], w: &[f32]) -> Result<(TensorData, WeightError)> {
    let [rows, cols] = dims;
    let mut q = vec![0i8; w.len()];
    let mut scales = vec![0f32; rows];
    stgt_core::quant::quantize_per_channel(w, rows, cols, &mut q, &mut scales)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("quantising {name} [{rows}, {cols}]"))?;
    let (mut num, mut den) = (0f64, 0f64);
    for (o, (wr, qr)) in w
        .chunks_exact(cols.max(1))
        .zip(q.chunks_exact(cols.max(1)))
        .enumerate()
    {
        for (&a, &b) in wr.iter().zip(qr) {
            let d = f64::from(a) - f64::from(b) * f64::from(scales[o]);
            num += d * d;
            den += f64::from(a) * f64::from(a);
        }
    }
    let rel_rms = if den > 0.0 { (num / den).sqrt() } else { 0.0 };
    let shape = [u32::try_from(rows)?, u32::try_from(cols)?];
    Ok((
        TensorData::i8(name, &shape, &q, &scales, 0.0),
        WeightError {
            name: name.into(),
            shape: dims,
            rel_rms,
        },
    ))
}

/// An F32 tensor.
pub fn float(name: &str, dims: &[usize], values: &[f32]) -> Result<TensorData> {
    let shape: Vec<u32> = dims
        .iter()
        .map(|&d| u32::try_from(d))
        .collect::<Result<_, _>>()?;
    anyhow::ensure!(
        values.iter().all(|v| v.is_finite()),
        "tensor {name} holds a NaN or infinity"
    );
    Ok(TensorData::f32(name, &shape, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_channel_error_is_half_a_step_at_most() {
        // Row 0: max 1.27 → scale 0.01; 0.005 rounds to ±0.01 (half away from zero), error 0.005.
        let w = [1.27, 0.005, -0.5, 0.0, 2.54, 0.0];
        let (t, e) = linear("x.weight", [2, 3], &w).unwrap();
        assert_eq!(t.scales, [0.01, 0.02]);
        assert_eq!(
            t.data.iter().map(|&b| b as i8).collect::<Vec<_>>(),
            [127, 1, -50, 0, 127, 0]
        );
        let num = 0.005f64.powi(2);
        let den = 1.27f64.powi(2) + 0.005f64.powi(2) + 0.25 + 2.54f64.powi(2);
        assert!(
            (e.rel_rms - (num / den).sqrt()).abs() < 1e-6,
            "{}",
            e.rel_rms
        );
    }
}
