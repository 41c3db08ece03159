//! The rotation best aligning a few rest directions to target directions (Kabsch / Wahba's problem),
//! solved by Horn's quaternion method: the optimum is the dominant eigenvector of a symmetric 4×4
//! matrix built from the cross-covariance (Horn 1987, J. Opt. Soc. Am. A 4(4), eq. 30ff). The
//! eigenvector is found by repeated squaring of the shifted matrix (a power iteration of order 2³²),
//! so there is no SVD, no heap and a fixed amount of work.

use crate::math::{Quat, Vec3, qnormalize};

/// Squarings of the shifted matrix: order 2^SQUARINGS power iteration. Eigenvalue ratios as close as
/// 1 − 1e-6 still converge (to f32 precision) within 32.
const SQUARINGS: usize = 32;

type M4 = [[f32; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0f32; 4]; 4];
    for (ci, ai) in c.iter_mut().zip(a.iter()) {
        for (j, cij) in ci.iter_mut().enumerate() {
            let mut s = 0.0;
            for (aik, bk) in ai.iter().zip(b.iter()) {
                s += aik * bk.get(j).copied().unwrap_or(0.0);
            }
            *cij = s;
        }
    }
    c
}

fn max_abs(a: &M4) -> f32 {
    a.iter()
        .flat_map(|r| r.iter())
        .fold(0.0f32, |m, x| libm::fmaxf(m, libm::fabsf(*x)))
}

fn apply(a: &M4, v: [f32; 4]) -> [f32; 4] {
    let mut o = [0.0f32; 4];
    for (oi, ai) in o.iter_mut().zip(a.iter()) {
        *oi = ai.iter().zip(v.iter()).map(|(x, y)| x * y).sum();
    }
    o
}

/// The rotation `q` maximising `Σ tᵢ · (q rᵢ)`. `guess` (any rotation, e.g. last frame's) picks the
/// answer when the optimum is not unique (collinear directions); the result is a unit quaternion
/// `[x, y, z, w]` for any finite or non-finite input (identity when nothing is usable).
pub fn horn_rotation(rest: &[Vec3], target: &[Vec3], guess: Quat) -> Quat {
    // S_ab = Σ r_a t_b.
    let mut s = [[0.0f32; 3]; 3];
    let mut sigma = 0.0f32;
    for (r, t) in rest.iter().zip(target.iter()) {
        for (sa, ra) in s.iter_mut().zip(r.iter()) {
            for (sab, tb) in sa.iter_mut().zip(t.iter()) {
                *sab += ra * tb;
            }
        }
        sigma += crate::math::sqrt(r.iter().map(|x| x * x).sum::<f32>())
            * crate::math::sqrt(t.iter().map(|x| x * x).sum::<f32>());
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    // Horn's N in (w, x, y, z) order; its eigenvalues lie in [−σ, σ], so N + σI is positive
    // semi-definite and its dominant eigenvector is N's largest.
    let n: M4 = [
        [sxx + syy + szz + sigma, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz + sigma, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz + sigma, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz + sigma],
    ];
    if !n.iter().flatten().all(|x| x.is_finite()) {
        return qnormalize(guess);
    }
    let mut p = n;
    for _ in 0..SQUARINGS {
        let m = max_abs(&p);
        if !(m > 0.0 && m.is_finite()) {
            return qnormalize(guess);
        }
        let k = 1.0 / m;
        for x in p.iter_mut().flatten() {
            *x *= k;
        }
        p = mul(&p, &p);
    }
    let g = qnormalize(guess);
    let mut v = apply(&p, [g[3], g[0], g[1], g[2]]);
    // Two plain iterations on N itself remove what rounding in the squarings left.
    for _ in 0..2 {
        let m = crate::math::sqrt(v.iter().map(|x| x * x).sum::<f32>());
        if !(m > 1e-20 && m.is_finite()) {
            // The guess was orthogonal to the answer: the projector's largest row spans it
            // (it is symmetric, so rows are columns).
            v = p.iter().fold([0.0f32; 4], |b, &c| {
                let nb: f32 = b.iter().map(|x| x * x).sum();
                let nc: f32 = c.iter().map(|x| x * x).sum();
                if nc > nb { c } else { b }
            });
            continue;
        }
        v = apply(&n, v.map(|x| x / m));
    }
    let [w, x, y, z] = v;
    qnormalize([x, y, z, w])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{QUAT_IDENTITY, angle, from_axis_angle, qconj, qmul, rotate};

    #[test]
    fn recovers_a_known_rotation_from_four_directions() {
        let q = from_axis_angle([0.36, 0.48, 0.8], 2.1);
        let rest = [
            [0.1, 1.0, 0.02],
            [0.0, 1.0, 0.0],
            [-0.08, 0.97, 0.0],
            [-0.17, 0.9, 0.01],
        ];
        let target = rest.map(|r| rotate(q, r));
        let got = horn_rotation(&rest, &target, QUAT_IDENTITY);
        assert!(angle(qmul(qconj(q), got)) < 1e-3, "{got:?}");
    }

    #[test]
    fn degenerate_input_is_finite() {
        let z = [[0.0f32; 3]; 4];
        assert_eq!(horn_rotation(&z, &z, QUAT_IDENTITY), QUAT_IDENTITY);
        let nan = [[f32::NAN; 3]; 4];
        assert_eq!(horn_rotation(&nan, &z, QUAT_IDENTITY), QUAT_IDENTITY);
        // Collinear: rotation about the line is free; the result still maps the line correctly.
        let l = [[0.0, 1.0, 0.0]; 4];
        let t = [[1.0, 0.0, 0.0]; 4];
        let q = horn_rotation(&l, &t, QUAT_IDENTITY);
        let r = rotate(q, [0.0, 1.0, 0.0]);
        assert!((r[0] - 1.0).abs() < 1e-4, "{r:?}");
    }
}
