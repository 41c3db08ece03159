//! The temporal graph: a chain over frames, `t – t+1` (paper §III-C-1, `L^t_sym ∈ R^{T×T}`).
//!
//! Its `L_sym` has `1` on the diagonal, `−1/√(dₜdₜ₊₁)` between consecutive frames and 0 elsewhere. With
//! degrees 2 inside and 1 at the two ends, the matrix is Toeplitz except next to its ends:
//!
//! | frames `T` | interior `(t, t±1)` | touching frame 0 or `T−1` |
//! |---|---|---|
//! | `T ≥ 3` | `−1/√(2·2) = −0.5` | `−1/√(1·2) ≈ −0.7071` |
//! | `T = 2` | — | `−1/√(1·1) = −1` |
//! | `T = 1` | — (a single isolated frame: `[1]`) | — |
//!
//! The model's temporal bias is indexed by relative offset ([`temporal_offset_bias`]: the interior
//! values), which is valid for any length and for a sliding window, and does not depend on where the
//! window's ends fall; [`temporal_lsym`] gives the exact chain Laplacian for a known length.

use crate::math::sqrt as sqrtf;

use crate::Error;

/// Degree of frame `t` in a chain of `frames` frames.
fn chain_degree(frames: usize, t: usize) -> f32 {
    if frames < 2 {
        0.0
    } else if t == 0 || t + 1 == frames {
        1.0
    } else {
        2.0
    }
}

/// Writes the chain `L_sym` over `frames` frames into `out[..frames²]`, row-major; the rest of `out`
/// is left as it was.
///
/// # Errors
/// [`Error::CapacityExceeded`] if `out` holds fewer than `frames²` values (`needed` saturates at
/// `usize::MAX` if `frames²` overflows).
pub fn temporal_lsym(frames: usize, out: &mut [f32]) -> Result<(), Error> {
    let max = out.len();
    let needed = frames.saturating_mul(frames);
    let out = out
        .get_mut(..needed)
        .ok_or(Error::CapacityExceeded { needed, max })?;
    for (i, row) in out.chunks_exact_mut(frames.max(1)).enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = if i == j {
                1.0
            } else if i.abs_diff(j) == 1 {
                -1.0 / sqrtf(chain_degree(frames, i) * chain_degree(frames, j))
            } else {
                0.0
            };
        }
    }
    Ok(())
}

/// The interior (Toeplitz) value of the chain `L_sym` at relative offset `|t − s|`: `1` at 0, `−0.5` at
/// 1, `0` beyond. It differs from [`temporal_lsym`] only next to the ends, where the offset-1 entry is
/// `−1/√2` (or `−1` when there are just two frames); see the module table.
pub fn temporal_offset_bias(offset: usize) -> f32 {
    match offset {
        0 => 1.0,
        1 => -0.5,
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::eigenvalues;
    use super::*;

    #[test]
    fn four_frames_by_hand() {
        let mut out = [9.0; 17];
        temporal_lsym(4, &mut out).unwrap();
        let h = core::f32::consts::FRAC_1_SQRT_2;
        #[rustfmt::skip]
        let want = [
            1.0, -h,   0.0,  0.0,
            -h,  1.0, -0.5,  0.0,
            0.0, -0.5, 1.0, -h,
            0.0, 0.0, -h,    1.0,
        ];
        for (x, w) in out.iter().zip(&want) {
            assert!((x - w).abs() < 1e-7, "{out:?}");
        }
        assert_eq!(out[16], 9.0, "beyond frames² untouched");
    }

    #[test]
    fn small_lengths() {
        let mut out = [0.0; 4];
        temporal_lsym(2, &mut out).unwrap();
        assert_eq!(out, [1.0, -1.0, -1.0, 1.0]);
        temporal_lsym(1, &mut out).unwrap();
        assert_eq!(out[0], 1.0);
        temporal_lsym(0, &mut []).unwrap();
    }

    #[test]
    fn too_small_buffer_is_a_typed_error() {
        let mut out = [0.0; 8];
        assert_eq!(
            temporal_lsym(3, &mut out),
            Err(Error::CapacityExceeded { needed: 9, max: 8 })
        );
        assert_eq!(
            temporal_lsym(usize::MAX, &mut out),
            Err(Error::CapacityExceeded {
                needed: usize::MAX,
                max: 8
            })
        );
    }

    #[test]
    fn interior_matches_offset_bias() {
        const T: usize = 9;
        let mut out = [0.0; T * T];
        temporal_lsym(T, &mut out).unwrap();
        for i in 1..T - 1 {
            for j in 1..T - 1 {
                assert_eq!(
                    out[i * T + j],
                    temporal_offset_bias(i.abs_diff(j)),
                    "({i},{j})"
                );
            }
        }
        assert_eq!(temporal_offset_bias(0), 1.0);
        assert_eq!(temporal_offset_bias(1), -0.5);
        assert_eq!(temporal_offset_bias(2), 0.0);
        assert_eq!(temporal_offset_bias(usize::MAX), 0.0);
    }

    #[test]
    fn chain_spectrum() {
        // A path on T nodes has normalised-Laplacian eigenvalues 1 − cos(πk/(T−1)), k = 0..T−1.
        const T: usize = 12;
        let mut out = [0.0; T * T];
        temporal_lsym(T, &mut out).unwrap();
        let m: Vec<Vec<f64>> = out
            .chunks(T)
            .map(|r| r.iter().map(|&x| x.into()).collect())
            .collect();
        for (i, row) in m.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                assert_eq!(x, m[j][i]);
            }
        }
        let ev = eigenvalues(&m);
        for (k, e) in ev.iter().enumerate() {
            let want = 1.0 - (core::f64::consts::PI * k as f64 / (T - 1) as f64).cos();
            assert!((e - want).abs() < 1e-6, "k={k}: {e} vs {want}");
        }
    }
}
