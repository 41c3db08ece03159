//! Tiny 3-D vector and quaternion math for IK, skinning and the rasterizer.
//!
//! Plain data: a [`Vec3`] is `[x, y, z]`, a [`Quat`] is `[x, y, z, w]` (the glTF order; `w` is the
//! scalar part) and always means a rotation when it comes out of a function here (unit length).
//! Every function is total: NaN, ∞ or zero-length input gives a finite, defined result (a fallback
//! direction or the identity), never a panic. `libm` only, no FMA contraction, so results are the same
//! on every target.

/// `√x`, correctly rounded (IEEE 754), so the same bits as `libm::sqrtf` on every target: the FPU's
/// `VSQRT.F32` on hard-float Armv7E-M (the build script's `stgt_vfp`), where `libm` would run a
/// software loop, and `libm::sqrtf` elsewhere.
#[inline(always)]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(stgt_vfp)]
    {
        let bits: u32;
        // SAFETY: register-only FPU instructions of every hard-float Armv7E-M target; `s15` is
        // declared clobbered. (Stable Rust gates the `sreg` operand class behind the unstable `vfp2`
        // feature, so the value travels through a core register.)
        #[allow(unsafe_code)]
        unsafe {
            core::arch::asm!(
                "vmov s15, {x}",
                "vsqrt.f32 s15, s15",
                "vmov {r}, s15",
                x = in(reg) x.to_bits(),
                r = lateout(reg) bits,
                out("s15") _,
                options(pure, nomem, nostack),
            );
        }
        f32::from_bits(bits)
    }
    #[cfg(not(stgt_vfp))]
    {
        libm::sqrtf(x)
    }
}

/// `libm::fminf`, bit for bit (a NaN operand gives the other; of two equal values, `b`), written as
/// one compare: on a core without `VMINNM` (the Armv7E-M FPU) `f32::min` is a call into software.
#[inline(always)]
pub fn min(a: f32, b: f32) -> f32 {
    if a < b || b.is_nan() { a } else { b }
}

/// `libm::fmaxf`, bit for bit (a NaN operand gives the other; of two equal values, `a`); see [`min`].
#[inline(always)]
pub fn max(a: f32, b: f32) -> f32 {
    if b > a || a.is_nan() { b } else { a }
}

/// A 3-D vector `[x, y, z]`.
pub type Vec3 = [f32; 3];
/// A rotation quaternion `[x, y, z, w]`.
pub type Quat = [f32; 4];

/// The identity rotation.
pub const QUAT_IDENTITY: Quat = [0.0, 0.0, 0.0, 1.0];

/// Below this squared length a vector has no usable direction. Joint coordinates are in metres or
/// shoulder widths, where 1e-6 (a micrometre-scale segment) is far below any real bone.
pub const EPS_LEN2: f32 = 1e-12;

/// `a + b`.
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b`.
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s · a`.
pub fn scale(a: Vec3, s: f32) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
pub fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a × b`.
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean length.
pub fn norm(a: Vec3) -> f32 {
    sqrt(dot(a, a))
}

/// True when every component is finite.
pub fn is_finite3(a: Vec3) -> bool {
    a[0].is_finite() && a[1].is_finite() && a[2].is_finite()
}

/// `a / |a|`, or `None` when `a` is non-finite or too short to have a direction.
pub fn try_normalize(a: Vec3) -> Option<Vec3> {
    if !is_finite3(a) {
        return None;
    }
    let n2 = dot(a, a);
    // `n2` can overflow to ∞ for huge finite input; then the direction is still defined after scaling.
    if !n2.is_finite() {
        let m = libm::fmaxf(
            libm::fmaxf(libm::fabsf(a[0]), libm::fabsf(a[1])),
            libm::fabsf(a[2]),
        );
        return try_normalize(scale(a, 1.0 / m));
    }
    if n2 <= EPS_LEN2 {
        return None;
    }
    Some(scale(a, 1.0 / sqrt(n2)))
}

/// `a / |a|`, or `fallback` when `a` has no direction.
pub fn normalize_or(a: Vec3, fallback: Vec3) -> Vec3 {
    try_normalize(a).unwrap_or(fallback)
}

/// Any unit vector perpendicular to the unit vector `a` (the axis of a 180° turn).
pub fn any_perpendicular(a: Vec3) -> Vec3 {
    // Cross with the coordinate axis least aligned with `a`, so the result is never short.
    let ax = [libm::fabsf(a[0]), libm::fabsf(a[1]), libm::fabsf(a[2])];
    let e = if ax[0] <= ax[1] && ax[0] <= ax[2] {
        [1.0, 0.0, 0.0]
    } else if ax[1] <= ax[2] {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    normalize_or(cross(a, e), [1.0, 0.0, 0.0])
}

/// Hamilton product `a · b` (apply `b` first, then `a`).
pub fn qmul(a: Quat, b: Quat) -> Quat {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// Conjugate, the inverse of a unit quaternion.
pub fn qconj(q: Quat) -> Quat {
    [-q[0], -q[1], -q[2], q[3]]
}

/// `q / |q|` with `w ≥ 0` (one canonical sign), or the identity when `q` is not a usable rotation.
pub fn qnormalize(q: Quat) -> Quat {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if !n2.is_finite() || n2 <= EPS_LEN2 {
        return QUAT_IDENTITY;
    }
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    let s = sign / sqrt(n2);
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// Rotate `v` by the unit quaternion `q`.
pub fn rotate(q: Quat, v: Vec3) -> Vec3 {
    // v' = v + 2w(u × v) + 2u × (u × v), u = vector part: 2 cross products instead of two qmuls.
    let u = [q[0], q[1], q[2]];
    let t = scale(cross(u, v), 2.0);
    add(add(v, scale(t, q[3])), cross(u, t))
}

/// Rotation by `angle` radians about the unit `axis`.
pub fn from_axis_angle(axis: Vec3, angle: f32) -> Quat {
    let (s, c) = libm::sincosf(0.5 * angle);
    qnormalize([axis[0] * s, axis[1] * s, axis[2] * s, c])
}

/// Rotation from a Rodrigues (axis · angle) vector, the θ of SMPL and paper eq. 11.
pub fn from_rodrigues(r: Vec3) -> Quat {
    if !is_finite3(r) {
        return QUAT_IDENTITY;
    }
    let angle = norm(r);
    if angle <= 1e-8 {
        // sin(θ/2)/θ → 1/2 as θ → 0.
        return qnormalize([0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0]);
    }
    from_axis_angle(scale(r, 1.0 / angle), angle)
}

/// Rodrigues vector (axis · angle, angle in [0, π]) of a rotation.
pub fn to_rodrigues(q: Quat) -> Vec3 {
    let q = qnormalize(q);
    let u = [q[0], q[1], q[2]];
    let s = norm(u);
    if s <= 1e-8 {
        return scale(u, 2.0);
    }
    // atan2 keeps full precision near 0 and π, where acos(w) would not.
    let angle = 2.0 * libm::atan2f(s, q[3]);
    scale(u, angle / s)
}

/// The rotation angle of `q` in radians, in [0, π].
pub fn angle(q: Quat) -> f32 {
    let q = qnormalize(q);
    2.0 * libm::atan2f(norm([q[0], q[1], q[2]]), q[3])
}

/// The shortest-arc rotation taking direction `from` onto direction `to` (both need not be unit).
/// Identity when either has no direction; a 180° turn about a perpendicular when they are opposite.
pub fn shortest_arc(from: Vec3, to: Vec3) -> Quat {
    let (Some(a), Some(b)) = (try_normalize(from), try_normalize(to)) else {
        return QUAT_IDENTITY;
    };
    let c = dot(a, b);
    if c < -1.0 + 1e-6 {
        let axis = any_perpendicular(a);
        return [axis[0], axis[1], axis[2], 0.0];
    }
    // Half-way quaternion: [a × b, 1 + a·b] normalised is the rotation by the angle between them.
    let x = cross(a, b);
    qnormalize([x[0], x[1], x[2], 1.0 + c])
}

/// Swing–twist split of `q` about the unit `axis`: `q = swing · twist`, `twist` a rotation about
/// `axis`. Returns the signed twist angle in (−π, π].
pub fn twist_angle(q: Quat, axis: Vec3) -> f32 {
    let q = qnormalize(q);
    let p = dot([q[0], q[1], q[2]], axis);
    if libm::fabsf(p) <= 1e-9 && libm::fabsf(q[3]) <= 1e-9 {
        // A pure 180° swing perpendicular to the axis: the twist is undefined, call it zero.
        return 0.0;
    }
    let a = 2.0 * libm::atan2f(p, q[3]);
    wrap_angle(a)
}

/// `a` wrapped into (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    use core::f32::consts::PI;
    if !a.is_finite() {
        return 0.0;
    }
    let mut a = libm::fmodf(a, 2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

/// Angle in radians between two directions, 0 when either has none.
pub fn angle_between(a: Vec3, b: Vec3) -> f32 {
    // atan2(|a×b|, a·b) is accurate for small angles, unlike acos of the dot product.
    let s = norm(cross(a, b));
    let c = dot(a, b);
    if !s.is_finite() || !c.is_finite() || (s == 0.0 && c == 0.0) {
        return 0.0;
    }
    libm::atan2f(s, c)
}

/// The 3×3 rotation matrix of `q`, rows first.
pub fn to_mat3(q: Quat) -> [[f32; 3]; 3] {
    let [x, y, z, w] = qnormalize(q);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The rotation of a right-handed orthonormal frame whose columns are `x`, `y`, `z` (Shepperd's method:
/// branch on the largest diagonal term so the square root never sees a small number).
pub fn from_frame(x: Vec3, y: Vec3, z: Vec3) -> Quat {
    let (m00, m11, m22) = (x[0], y[1], z[2]);
    let tr = m00 + m11 + m22;
    let q = if tr > 0.0 {
        let s = 2.0 * sqrt(1.0 + tr);
        [
            (y[2] - z[1]) / s,
            (z[0] - x[2]) / s,
            (x[1] - y[0]) / s,
            0.25 * s,
        ]
    } else if m00 > m11 && m00 > m22 {
        let s = 2.0 * sqrt(libm::fmaxf(1.0 + m00 - m11 - m22, 0.0));
        [
            0.25 * s,
            (y[0] + x[1]) / s,
            (z[0] + x[2]) / s,
            (y[2] - z[1]) / s,
        ]
    } else if m11 > m22 {
        let s = 2.0 * sqrt(libm::fmaxf(1.0 + m11 - m00 - m22, 0.0));
        [
            (y[0] + x[1]) / s,
            0.25 * s,
            (z[1] + y[2]) / s,
            (z[0] - x[2]) / s,
        ]
    } else {
        let s = 2.0 * sqrt(libm::fmaxf(1.0 + m22 - m00 - m11, 0.0));
        [
            (z[0] + x[2]) / s,
            (z[1] + y[2]) / s,
            0.25 * s,
            (x[1] - y[0]) / s,
        ]
    };
    qnormalize(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_and_max_are_fminf_and_fmaxf() {
        let v = [
            f32::NEG_INFINITY,
            -2.5,
            -1e-45,
            -0.0,
            0.0,
            1e-45,
            3.0,
            f32::INFINITY,
            f32::NAN,
        ];
        for &a in &v {
            for &b in &v {
                let (lo, hi) = (min(a, b), max(a, b));
                let (want_lo, want_hi) = (libm::fminf(a, b), libm::fmaxf(a, b));
                assert!(
                    lo.to_bits() == want_lo.to_bits() || (lo.is_nan() && want_lo.is_nan()),
                    "min({a}, {b}) = {lo}, fminf {want_lo}"
                );
                assert!(
                    hi.to_bits() == want_hi.to_bits() || (hi.is_nan() && want_hi.is_nan()),
                    "max({a}, {b}) = {hi}, fmaxf {want_hi}"
                );
            }
        }
    }
    use core::f32::consts::{FRAC_PI_2, PI};

    fn close3(a: Vec3, b: Vec3, tol: f32) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    #[test]
    fn rotate_quarter_turn_about_z_maps_x_to_y() {
        let q = from_axis_angle([0.0, 0.0, 1.0], FRAC_PI_2);
        assert!(close3(rotate(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], 1e-6));
        let m = to_mat3(q);
        assert!(close3(m[0], [0.0, -1.0, 0.0], 1e-6));
    }

    #[test]
    fn rodrigues_round_trip_including_near_pi() {
        for r in [
            [0.3, -0.2, 0.9],
            [0.0, 0.0, 0.0],
            [PI - 1e-3, 0.0, 0.0],
            [1e-9, 0.0, 0.0],
        ] {
            let back = to_rodrigues(from_rodrigues(r));
            assert!(close3(back, r, 1e-5), "{r:?} -> {back:?}");
        }
    }

    #[test]
    fn shortest_arc_aligns_and_handles_opposite_and_degenerate() {
        let a = [0.2, 0.9, -0.3];
        let b = [-0.5, 0.1, 0.7];
        let q = shortest_arc(a, b);
        let r = rotate(q, normalize_or(a, [1.0, 0.0, 0.0]));
        assert!(close3(r, normalize_or(b, [1.0, 0.0, 0.0]), 1e-6));
        // Shortest: the axis is perpendicular to both.
        assert!(dot([q[0], q[1], q[2]], a).abs() < 1e-6);
        let q = shortest_arc([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]);
        assert!(close3(rotate(q, [1.0, 0.0, 0.0]), [-1.0, 0.0, 0.0], 1e-6));
        assert_eq!(shortest_arc([0.0; 3], [1.0, 0.0, 0.0]), QUAT_IDENTITY);
        assert_eq!(
            shortest_arc([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0]),
            QUAT_IDENTITY
        );
        let q = shortest_arc([f32::MAX, f32::MAX, 0.0], [0.0, 1.0, 0.0]);
        assert!((angle(q) - PI / 4.0).abs() < 1e-6);
    }

    #[test]
    fn twist_angle_recovers_twist_of_swing_times_twist() {
        let axis = [0.0, 1.0, 0.0];
        let twist = from_axis_angle(axis, 0.7);
        let swing = from_axis_angle([1.0, 0.0, 0.0], 0.4);
        assert!((twist_angle(qmul(swing, twist), axis) - 0.7).abs() < 1e-5);
        assert!((twist_angle(from_axis_angle(axis, -2.5), axis) + 2.5).abs() < 1e-5);
    }

    #[test]
    fn from_frame_inverts_to_mat3_in_every_branch() {
        for (axis, ang) in [
            ([0.0, 0.0, 1.0], 0.3),
            ([1.0, 0.0, 0.0], 3.0),
            ([0.0, 1.0, 0.0], 3.0),
            ([0.0, 0.0, 1.0], 3.0),
            ([0.6, 0.0, 0.8], 2.0),
        ] {
            let q = from_axis_angle(axis, ang);
            let m = to_mat3(q);
            let col = |j: usize| [m[0][j], m[1][j], m[2][j]];
            let back = from_frame(col(0), col(1), col(2));
            let d = qmul(qconj(q), back);
            assert!(angle(d) < 1e-3, "{axis:?} {ang}: {back:?}");
        }
    }

    #[test]
    fn non_finite_input_gives_finite_output() {
        let bad = [f32::NAN, f32::INFINITY, 0.0];
        assert_eq!(from_rodrigues(bad), QUAT_IDENTITY);
        assert_eq!(qnormalize([f32::NAN, 0.0, 0.0, 1.0]), QUAT_IDENTITY);
        assert_eq!(angle_between(bad, [1.0, 0.0, 0.0]), 0.0);
        assert_eq!(wrap_angle(f32::INFINITY), 0.0);
        assert!(is_finite3(to_rodrigues([f32::NAN; 4])));
    }
}
