//! Deterministic symmetric per-output-channel weight quantiser (host conversion and tests).
//!
//! Row `o` of a `[rows × cols]` matrix gets `scale[o] = max_j |w[o][j]| / 127` and
//! `q[o][j] = quantize_one(w[o][j], scale[o])` (half away from zero, saturating to ±127), so the
//! largest weight of each row maps to ±127 exactly. A row whose scale would be zero (all zeros, or
//! so tiny that the division underflows) gets scale 1.0 and quantises to zeros, which keeps every
//! stored scale positive and finite as the model file requires. Non-finite weights are refused:
//! they mean a broken checkpoint, not an input to saturate.

use super::check_len;
use super::quantize::{quantize_one, row_scale};
use crate::Error;

/// Quantises `w` (`rows × cols`, row-major) into `q` (same length) and `scales` (`rows` values).
///
/// Errors: [`Error::SizeOverflow`] if `rows · cols` overflows; [`Error::LengthMismatch`] if
/// `w.len() != rows · cols`, `q.len() != w.len()` or
/// `scales.len() != rows`; [`Error::NonFinite`] with the flat index of the first NaN or ±∞ weight
/// (outputs are then partly written).
pub fn quantize_per_channel(
    w: &[f32],
    rows: usize,
    cols: usize,
    q: &mut [i8],
    scales: &mut [f32],
) -> Result<(), Error> {
    let elements = rows.checked_mul(cols).ok_or(Error::SizeOverflow)?;
    check_len(elements, w.len())?;
    check_len(w.len(), q.len())?;
    check_len(rows, scales.len())?;
    if cols == 0 {
        scales.fill(1.0);
        return Ok(());
    }
    let rows_iter = w.chunks_exact(cols).zip(q.chunks_exact_mut(cols));
    for (o, ((wr, qr), s)) in rows_iter.zip(scales.iter_mut()).enumerate() {
        if let Some(j) = wr.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                index: o * cols + j,
            });
        }
        let scale = row_scale(wr).unwrap_or(1.0);
        *s = scale;
        for (qv, &v) in qr.iter_mut().zip(wr) {
            *qv = quantize_one(v, scale);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_row_scales() {
        let w = [
            0.5, -1.27, 0.0, /* row 1 */ 0.0, 0.0, 0.0, /* row 2 */ 2.54, 1.0, -0.015,
        ];
        let mut q = [0i8; 9];
        let mut s = [0f32; 3];
        quantize_per_channel(&w, 3, 3, &mut q, &mut s).unwrap();
        assert_eq!(s, [1.27 / 127.0, 1.0, 2.54 / 127.0]);
        assert_eq!(q, [50, -127, 0, 0, 0, 0, 127, 50, -1]);
    }

    #[test]
    fn every_row_reaches_127() {
        // The largest weight divided by (itself / 127) must land on ±127 for any magnitude.
        let mut x = 1.0e-30f32;
        while x < 1.0e30 {
            let w = [x, -x * 0.3];
            let mut q = [0i8; 2];
            let mut s = [0f32; 1];
            quantize_per_channel(&w, 1, 2, &mut q, &mut s).unwrap();
            assert_eq!(q[0], 127, "x = {x}");
            x *= 1.37;
        }
    }

    #[test]
    fn errors() {
        let mut q = [0i8; 4];
        let mut s = [0f32; 2];
        assert_eq!(
            quantize_per_channel(&[1.0, f32::NAN, 0.0, 0.0], 2, 2, &mut q, &mut s),
            Err(Error::NonFinite { index: 1 })
        );
        assert_eq!(
            quantize_per_channel(&[1.0; 3], 2, 2, &mut q, &mut s),
            Err(Error::LengthMismatch {
                expected: 4,
                actual: 3
            })
        );
        assert_eq!(
            quantize_per_channel(&[1.0; 4], 2, 2, &mut q, &mut s[..1]),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 1
            })
        );
    }
}
