//! Linear blend skinning (paper §III-D, docs/DESIGN.md §8) with at most four influences per vertex.
//!
//! Contract:
//! - Inputs are plain slices: rest positions (f32, or i16 with a per-axis scale and offset as an
//!   avatar file stores them), optional rest normals, per-vertex bone indices `[u8; 4]` and weights
//!   `[u8; 4]`, and one 3×4 skinning matrix per bone (`global pose × inverse bind`, row-major, the
//!   fourth column is the translation).
//! - [`Mesh::new`] validates once (equal lengths; the largest bone index with a non-zero weight is
//!   remembered); [`Mesh::skin`] checks only the matrix count and output lengths, then runs an inner
//!   loop that cannot fail.
//! - Output goes into caller buffers `&mut [[f32; 3]]` of exactly the vertex count or longer (extra
//!   entries are left untouched). No heap, no panic.
//!
//! Numerics: per vertex the four matrices are blended first, `M = Σ wᵢ Mᵢ / Σ wᵢ`, and `M` is applied
//! once. Weights are divided by their actual sum, so an avatar whose weights sum to 255
//! (docs/DESIGN.md §7) gets exactly `wᵢ / 255`, and any other sum is still a convex blend; a vertex
//! whose weights are all zero keeps its rest position and normal. Normals are transformed by the
//! linear 3×3 part of the same blended matrix and renormalised: exact for rigid bone transforms
//! (rotation + translation, which is what IK and forward kinematics produce), the usual LBS
//! approximation in between. A normal that blends to zero length (opposing rotations) or to a
//! non-finite value is written as `[0, 0, 0]`, which the rasterizer shades with ambient light only.
//! Non-finite matrices give non-finite positions, which the rasterizer skips. The summation order
//! is fixed, so results are bit-identical across runs and targets (no FMA contraction in Rust
//! unless asked for).

use crate::Error;
use stgt_weights::avatar::{NORMAL_BYTES, POSITION_BYTES};

/// A skinning matrix: rows are the output x, y, z; column 3 is the translation.
pub type Mat3x4 = [[f32; 4]; 3];

/// The identity skinning matrix (bone at its bind pose).
pub const IDENTITY: Mat3x4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];

/// Influences per vertex: the avatar file's (`stgt_weights::avatar::INFLUENCES`), defined once.
pub use stgt_weights::avatar::INFLUENCES;

/// Rest positions in one of the two forms a caller holds them.
#[derive(Debug, Clone, Copy)]
pub enum RestPositions<'a> {
    /// Already dequantised positions.
    Float(&'a [[f32; 3]]),
    /// Quantised positions read in place from an avatar file (three little-endian `i16` each,
    /// any alignment); the rest position is `q * scale + offset` per axis.
    Quantised {
        /// Quantised coordinates, as stored.
        positions: &'a [[u8; POSITION_BYTES]],
        /// Per-axis step.
        scale: [f32; 3],
        /// Per-axis offset (the value of `q = 0`).
        offset: [f32; 3],
    },
}

impl RestPositions<'_> {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        match self {
            RestPositions::Float(p) => p.len(),
            RestPositions::Quantised { positions, .. } => positions.len(),
        }
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rest normals in one of the two forms a caller holds them.
#[derive(Debug, Clone, Copy)]
pub enum RestNormals<'a> {
    /// Unit vectors.
    Float(&'a [[f32; 3]]),
    /// Packed as an avatar file stores them, read in place (`stgt_weights::avatar::normal`).
    Packed(&'a [[u8; NORMAL_BYTES]]),
}

impl RestNormals<'_> {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        match self {
            RestNormals::Float(n) => n.len(),
            RestNormals::Packed(n) => n.len(),
        }
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A validated skinned mesh: rest geometry and influences, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct Mesh<'a> {
    rest: RestPositions<'a>,
    normals: Option<RestNormals<'a>>,
    bones: &'a [[u8; INFLUENCES]],
    weights: &'a [[u8; INFLUENCES]],
    bones_needed: usize,
}

impl<'a> Mesh<'a> {
    /// Checks that every per-vertex input has one entry per rest position and records how many
    /// skinning matrices [`Mesh::skin`] will need (largest bone index with a non-zero weight, plus one).
    pub fn new(
        rest: RestPositions<'a>,
        normals: Option<RestNormals<'a>>,
        bones: &'a [[u8; INFLUENCES]],
        weights: &'a [[u8; INFLUENCES]],
    ) -> Result<Self, Error> {
        let n = rest.len();
        for found in [bones.len(), weights.len()]
            .into_iter()
            .chain(normals.map(|r| r.len()))
        {
            if found != n {
                return Err(Error::LengthMismatch {
                    expected: n,
                    actual: found,
                });
            }
        }
        let mut bones_needed = 0usize;
        for (b, w) in bones.iter().zip(weights) {
            for (&bi, &wi) in b.iter().zip(w) {
                if wi != 0 {
                    bones_needed = bones_needed.max(usize::from(bi) + 1);
                }
            }
        }
        Ok(Mesh {
            rest,
            normals,
            bones,
            weights,
            bones_needed,
        })
    }

    /// Number of vertices.
    pub fn vertices(&self) -> usize {
        self.rest.len()
    }

    /// Skinning matrices [`Mesh::skin`] needs at least.
    pub fn bones_needed(&self) -> usize {
        self.bones_needed
    }

    /// Whether rest normals were supplied (and [`Mesh::skin`] can write posed normals).
    pub fn has_normals(&self) -> bool {
        self.normals.is_some()
    }

    /// Poses the mesh: writes `positions[i]` (and `normals[i]` when both rest normals and an output
    /// buffer are given) for every vertex `i`.
    ///
    /// Errors: [`Error::BoneOutOfRange`] when `matrices` has fewer entries than
    /// [`Mesh::bones_needed`]; [`Error::CapacityExceeded`] when an output buffer is shorter than the
    /// vertex count; [`Error::LengthMismatch`] when an output normal buffer is given for a mesh
    /// without rest normals. Nothing is written on error.
    pub fn skin(
        &self,
        matrices: &[Mat3x4],
        positions: &mut [[f32; 3]],
        normals: Option<&mut [[f32; 3]]>,
    ) -> Result<(), Error> {
        let normal_io = self.check(matrices, positions, normals)?;
        // One monomorphised loop per input form, so the inner loop has no per-vertex match.
        match self.rest {
            RestPositions::Float(p) => {
                self.run_normals(matrices, p.iter().copied(), positions, normal_io);
            }
            RestPositions::Quantised {
                positions: q,
                scale,
                offset,
            } => {
                let deq = q.iter().map(move |q| dequantise(q, scale, offset));
                self.run_normals(matrices, deq, positions, normal_io);
            }
        }
        Ok(())
    }

    /// [`Mesh::run`] for the form of the rest normals.
    fn run_normals(
        &self,
        matrices: &[Mat3x4],
        rest: impl Iterator<Item = [f32; 3]>,
        out: &mut [[f32; 3]],
        normal_io: NormalIo<'_>,
    ) {
        match normal_io {
            None => self.run(
                matrices,
                rest,
                out,
                None::<(core::iter::Empty<_>, &mut [_])>,
            ),
            Some((RestNormals::Float(rn), on)) => {
                self.run(matrices, rest, out, Some((rn.iter().copied(), on)));
            }
            Some((RestNormals::Packed(rn), on)) => {
                let unpacked = rn.iter().map(|&c| stgt_weights::avatar::normal(c));
                self.run(matrices, rest, out, Some((unpacked, on)));
            }
        }
    }

    /// The checks of a skinning pass: enough matrices, outputs at least the vertex count long.
    fn check<'n>(
        &self,
        matrices: &[Mat3x4],
        positions: &[[f32; 3]],
        normals: Option<&'n mut [[f32; 3]]>,
    ) -> Result<NormalIo<'n>, Error>
    where
        'a: 'n,
    {
        let n = self.vertices();
        if matrices.len() < self.bones_needed {
            return Err(Error::BoneOutOfRange {
                bone: self.bones_needed - 1,
                bones: matrices.len(),
            });
        }
        if positions.len() < n {
            return Err(Error::CapacityExceeded {
                needed: n,
                max: positions.len(),
            });
        }
        let normal_io = match (self.normals, normals) {
            (Some(rest), Some(out)) => {
                if out.len() < n {
                    return Err(Error::CapacityExceeded {
                        needed: n,
                        max: out.len(),
                    });
                }
                Some((rest, out))
            }
            (None, Some(_)) => {
                return Err(Error::LengthMismatch {
                    expected: n,
                    actual: 0,
                });
            }
            (_, None) => None,
        };
        Ok(normal_io)
    }

    fn run<N: Iterator<Item = [f32; 3]>>(
        &self,
        matrices: &[Mat3x4],
        rest: impl Iterator<Item = [f32; 3]>,
        out: &mut [[f32; 3]],
        normals: Option<(N, &mut [[f32; 3]])>,
    ) {
        let influences = self.bones.iter().zip(self.weights);
        // Two loops rather than a per-vertex `Option` test: the position-only one is what a flat
        // shaded device runs.
        match normals {
            None => {
                for ((p, (b, w)), o) in rest.zip(influences).zip(out.iter_mut()) {
                    *o = pose_position(blend(matrices, b, w).as_ref(), p);
                }
            }
            Some((rn, on)) => {
                for (((p, (b, w)), o), (r, d)) in rest
                    .zip(influences)
                    .zip(out.iter_mut())
                    .zip(rn.zip(on.iter_mut()))
                {
                    let m = blend(matrices, b, w);
                    *o = pose_position(m.as_ref(), p);
                    *d = pose_normal(m.as_ref(), r);
                }
            }
        }
    }
}

/// A quantised rest position (three little-endian `i16`) in the mesh's units.
#[inline(always)]
fn dequantise(q: &[u8; POSITION_BYTES], scale: [f32; 3], offset: [f32; 3]) -> [f32; 3] {
    let &[x0, x1, y0, y1, z0, z1] = q;
    let c = |lo: u8, hi: u8| f32::from(i16::from_le_bytes([lo, hi]));
    [
        c(x0, x1) * scale[0] + offset[0],
        c(y0, y1) * scale[1] + offset[1],
        c(z0, z1) * scale[2] + offset[2],
    ]
}

/// Rest position `p` under the blended matrix; a vertex without weights (`None`) keeps it.
#[inline(always)]
fn pose_position(m: Option<&Mat3x4>, p: [f32; 3]) -> [f32; 3] {
    m.map_or(p, |m| apply(m, p))
}

/// Rest normal `r` under the blended matrix, renormalised; `None` keeps it.
#[inline(always)]
fn pose_normal(m: Option<&Mat3x4>, r: [f32; 3]) -> [f32; 3] {
    m.map_or(r, |m| normalise(linear(m, r)))
}

/// Rest normals in, posed normals out.
type NormalIo<'n> = Option<(RestNormals<'n>, &'n mut [[f32; 3]])>;

/// `Σ (wᵢ / Σw) Mᵢ` over the non-zero weights, or `None` when all weights are zero. Bones were
/// range-checked against `matrices` by [`Mesh::skin`]; a missing one (unreachable) contributes
/// nothing. The division is folded into the weights so the blend is 12 multiply-adds per
/// influence and no final scaling pass.
#[inline(always)]
fn blend(matrices: &[Mat3x4], b: &[u8; INFLUENCES], w: &[u8; INFLUENCES]) -> Option<Mat3x4> {
    let sum = w.iter().map(|&x| u32::from(x)).sum::<u32>();
    if sum == 0 {
        return None;
    }
    // For the avatar's sum of 255 this is the same 1/255 every time.
    let inv = 1.0 / sum as f32;
    let mut acc = [[0.0f32; 4]; 3];
    for (&bi, &wi) in b.iter().zip(w) {
        if wi == 0 {
            continue;
        }
        if let Some(m) = matrices.get(usize::from(bi)) {
            let wf = f32::from(wi) * inv;
            for (ar, mr) in acc.iter_mut().zip(m) {
                for (a, &v) in ar.iter_mut().zip(mr) {
                    *a += wf * v;
                }
            }
        }
    }
    Some(acc)
}

#[inline(always)]
fn apply(m: &Mat3x4, p: [f32; 3]) -> [f32; 3] {
    [
        m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2] + m[0][3],
        m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2] + m[1][3],
        m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2] + m[2][3],
    ]
}

#[inline(always)]
fn linear(m: &Mat3x4, v: [f32; 3]) -> [f32; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Unit vector, or zero when the input has zero or non-finite length.
#[inline(always)]
fn normalise(v: [f32; 3]) -> [f32; 3] {
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if len2 > 0.0 && len2.is_finite() {
        let inv = 1.0 / crate::math::sqrt(len2);
        [v[0] * inv, v[1] * inv, v[2] * inv]
    } else {
        [0.0; 3]
    }
}

/// The skinning matrix of a bone posed rigidly about its head: a rest point `p` carried by the bone
/// goes to `posed_head + R (p − rest_head)`, with `R` the global rotation `[x, y, z, w]` (the
/// forward-kinematics convention of `stgt_core::ik`). This is `global × inverse bind` for a bind
/// pose that is a pure translation to the rest head. The quaternion is normalised here; a zero or
/// non-finite one means no rotation.
pub fn rigid(rotation: [f32; 4], rest_head: [f32; 3], posed_head: [f32; 3]) -> Mat3x4 {
    let [x, y, z, w] = rotation;
    let n2 = x * x + y * y + z * z + w * w;
    let r = if n2 > 0.0 && n2.is_finite() {
        // 2/|q|² folds the normalisation into the usual unit-quaternion formula.
        let s = 2.0 / n2;
        [
            [
                1.0 - s * (y * y + z * z),
                s * (x * y - z * w),
                s * (x * z + y * w),
            ],
            [
                s * (x * y + z * w),
                1.0 - s * (x * x + z * z),
                s * (y * z - x * w),
            ],
            [
                s * (x * z - y * w),
                s * (y * z + x * w),
                1.0 - s * (x * x + y * y),
            ],
        ]
    } else {
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    };
    let t = |row: [f32; 3], k: f32| {
        k - (row[0] * rest_head[0] + row[1] * rest_head[1] + row[2] * rest_head[2])
    };
    [
        [r[0][0], r[0][1], r[0][2], t(r[0], posed_head[0])],
        [r[1][0], r[1][1], r[1][2], t(r[1], posed_head[1])],
        [r[2][0], r[2][1], r[2][2], t(r[2], posed_head[2])],
    ]
}

/// Composes two skinning matrices as affine maps: `a ∘ b` (apply `b` first).
pub fn compose(a: &Mat3x4, b: &Mat3x4) -> Mat3x4 {
    let mut out = [[0.0f32; 4]; 3];
    for (o, ar) in out.iter_mut().zip(a) {
        for (c, oc) in o.iter_mut().enumerate() {
            let col = |r: usize| b.get(r).and_then(|row| row.get(c)).copied().unwrap_or(0.0);
            let t = if c == 3 { ar[3] } else { 0.0 };
            *oc = ar[0] * col(0) + ar[1] * col(1) + ar[2] * col(2) + t;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rotation of `angle` radians about z through `pivot`, as a skinning matrix.
    fn rot_z_about(angle: f32, pivot: [f32; 3]) -> Mat3x4 {
        let (s, c) = (angle.sin(), angle.cos());
        // x' = R (x − p) + p
        [
            [c, -s, 0.0, pivot[0] - (c * pivot[0] - s * pivot[1])],
            [s, c, 0.0, pivot[1] - (s * pivot[0] + c * pivot[1])],
            [0.0, 0.0, 1.0, 0.0],
        ]
    }

    fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
    }

    const TOL: f32 = 1e-5;

    #[test]
    fn single_influence_is_the_bone_transform() {
        let rest = [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let normals = [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let bones = [[1, 0, 0, 0]; 2];
        let weights = [[255, 0, 0, 0]; 2];
        let mesh = Mesh::new(
            RestPositions::Float(&rest),
            Some(RestNormals::Float(&normals)),
            &bones,
            &weights,
        )
        .unwrap();
        assert_eq!(mesh.bones_needed(), 2);
        let m = [
            IDENTITY,
            rot_z_about(core::f32::consts::FRAC_PI_2, [1.0, 0.0, 0.0]),
        ];
        let mut out = [[9.0; 3]; 2];
        let mut outn = [[9.0; 3]; 2];
        mesh.skin(&m, &mut out, Some(&mut outn)).unwrap();
        // Quarter turn about (1,0,0): (1,0,0) stays, (2,0,0) goes to (1,1,0); the +y normal turns to −x.
        assert!(close(out[0], [1.0, 0.0, 0.0], TOL), "{:?}", out[0]);
        assert!(close(out[1], [1.0, 1.0, 0.0], TOL), "{:?}", out[1]);
        assert!(close(outn[1], [-1.0, 0.0, 0.0], TOL), "{:?}", outn[1]);
    }

    #[test]
    fn half_and_half_blend_is_the_midpoint_and_normal_is_renormalised() {
        // Bone 0 translates by +2 in x, bone 1 by −2: an equal blend leaves the vertex in place.
        let mut a = IDENTITY;
        a[0][3] = 2.0;
        let mut b = IDENTITY;
        b[0][3] = -2.0;
        let rest = [[0.5, 0.25, -1.0]];
        let bones = [[0, 1, 0, 0]];
        // 128 + 127 = 255: the blend is 128/255 and 127/255, so x moves by 2·(1/255).
        let weights = [[128, 127, 0, 0]];
        let mesh = Mesh::new(RestPositions::Float(&rest), None, &bones, &weights).unwrap();
        let mut out = [[0.0; 3]];
        mesh.skin(&[a, b], &mut out, None).unwrap();
        assert!(
            close(out[0], [0.5 + 2.0 / 255.0, 0.25, -1.0], TOL),
            "{:?}",
            out[0]
        );

        // Normals: +90° and 0° about z blended 50/50 give the 45° direction after renormalising.
        let rest = [[0.0; 3]];
        let n = [[1.0, 0.0, 0.0]];
        let weights = [[100, 100, 0, 0]];
        let mesh = Mesh::new(
            RestPositions::Float(&rest),
            Some(RestNormals::Float(&n)),
            &bones,
            &weights,
        )
        .unwrap();
        let m = [
            IDENTITY,
            rot_z_about(core::f32::consts::FRAC_PI_2, [0.0; 3]),
        ];
        let mut outn = [[0.0; 3]];
        mesh.skin(&m, &mut out, Some(&mut outn)).unwrap();
        let h = core::f32::consts::FRAC_1_SQRT_2;
        assert!(close(outn[0], [h, h, 0.0], TOL), "{:?}", outn[0]);
    }

    #[test]
    fn file_forms_match_float() {
        let q = [[100i16, -200, 300], [-32768, 32767, 0]];
        let scale = [0.001, 0.002, 0.0005];
        let offset = [1.0, -1.0, 0.5];
        let deq: [[f32; 3]; 2] = core::array::from_fn(|i| {
            core::array::from_fn(|k| f32::from(q[i][k]) * scale[k] + offset[k])
        });
        let bones = [[0, 1, 2, 3]; 2];
        let weights = [[60, 65, 70, 60]; 2];
        let m = [
            rot_z_about(0.3, [0.1, 0.2, 0.0]),
            rot_z_about(-0.7, [0.0, 1.0, 0.0]),
            IDENTITY,
            rot_z_about(1.1, [-1.0, 0.0, 0.0]),
        ];
        // As an avatar file stores them: little-endian bytes, and normals packed × 127.
        let bytes = q.map(|p| {
            let [a, b, c] = p.map(i16::to_le_bytes);
            [a[0], a[1], b[0], b[1], c[0], c[1]]
        });
        let packed = [[127u8, 0, 0], [0, 129, 90]];
        let unpacked = packed.map(stgt_weights::avatar::normal);
        let mq = Mesh::new(
            RestPositions::Quantised {
                positions: &bytes,
                scale,
                offset,
            },
            Some(RestNormals::Packed(&packed)),
            &bones,
            &weights,
        )
        .unwrap();
        let mf = Mesh::new(
            RestPositions::Float(&deq),
            Some(RestNormals::Float(&unpacked)),
            &bones,
            &weights,
        )
        .unwrap();
        let (mut a, mut b) = ([[0.0; 3]; 2], [[0.0; 3]; 2]);
        let (mut an, mut bn) = ([[0.0; 3]; 2], [[0.0; 3]; 2]);
        mq.skin(&m, &mut a, Some(&mut an)).unwrap();
        mf.skin(&m, &mut b, Some(&mut bn)).unwrap();
        assert_eq!((a, an), (b, bn));
    }

    #[test]
    fn zero_weights_keep_rest_and_ignore_their_bone_index() {
        let rest = [[3.0, 4.0, 5.0]];
        let n = [[0.0, 0.0, 1.0]];
        // Bone 200 has weight 0, so it is never looked up and needs no matrix.
        let bones = [[200, 0, 0, 0]];
        let weights = [[0, 0, 0, 0]];
        let mesh = Mesh::new(
            RestPositions::Float(&rest),
            Some(RestNormals::Float(&n)),
            &bones,
            &weights,
        )
        .unwrap();
        assert_eq!(mesh.bones_needed(), 0);
        let (mut o, mut on) = ([[0.0; 3]], [[0.0; 3]]);
        mesh.skin(&[], &mut o, Some(&mut on)).unwrap();
        assert_eq!(o, rest);
        assert_eq!(on, n);
    }

    #[test]
    fn typed_errors() {
        let rest = [[0.0; 3]; 3];
        let bones = [[0, 0, 0, 5]; 3];
        let weights = [[250, 0, 0, 5]; 3];
        assert_eq!(
            Mesh::new(RestPositions::Float(&rest), None, &bones[..2], &weights).unwrap_err(),
            Error::LengthMismatch {
                expected: 3,
                actual: 2,
            }
        );
        let n2 = [[0.0; 3]; 2];
        assert_eq!(
            Mesh::new(
                RestPositions::Float(&rest),
                Some(RestNormals::Float(&n2)),
                &bones,
                &weights
            )
            .unwrap_err(),
            Error::LengthMismatch {
                expected: 3,
                actual: 2,
            }
        );
        let mesh = Mesh::new(RestPositions::Float(&rest), None, &bones, &weights).unwrap();
        assert_eq!(mesh.bones_needed(), 6);
        let mut out = [[7.0; 3]; 3];
        assert_eq!(
            mesh.skin(&[IDENTITY; 5], &mut out, None).unwrap_err(),
            Error::BoneOutOfRange { bone: 5, bones: 5 }
        );
        assert_eq!(out, [[7.0; 3]; 3], "nothing written on error");
        assert_eq!(
            mesh.skin(&[IDENTITY; 6], &mut out[..2], None).unwrap_err(),
            Error::CapacityExceeded { needed: 3, max: 2 }
        );
        let mut on = [[0.0; 3]; 3];
        assert_eq!(
            mesh.skin(&[IDENTITY; 6], &mut out, Some(&mut on))
                .unwrap_err(),
            Error::LengthMismatch {
                expected: 3,
                actual: 0,
            }
        );
    }

    #[test]
    fn non_finite_matrices_do_not_panic_and_normals_stay_finite() {
        let rest = [[1.0, 2.0, 3.0]];
        let n = [[0.0, 1.0, 0.0]];
        let bones = [[0, 0, 0, 0]];
        let weights = [[255, 0, 0, 0]];
        let mesh = Mesh::new(
            RestPositions::Float(&rest),
            Some(RestNormals::Float(&n)),
            &bones,
            &weights,
        )
        .unwrap();
        let m = [[[f32::NAN; 4]; 3]];
        let (mut o, mut on) = ([[0.0; 3]], [[1.0; 3]]);
        mesh.skin(&m, &mut o, Some(&mut on)).unwrap();
        assert!(o[0].iter().all(|v| v.is_nan()));
        assert_eq!(on[0], [0.0; 3]);
    }

    #[test]
    fn rigid_turns_about_the_rest_head_and_moves_it() {
        // A quarter turn about z (q = [0, 0, sin 45°, cos 45°], given unnormalised ×3) about the
        // rest head (1, 0, 0), moved to (5, 5, 5): the point (2, 0, 0) goes to (5, 6, 5).
        let h = core::f32::consts::FRAC_1_SQRT_2 * 3.0;
        let m = rigid([0.0, 0.0, h, h], [1.0, 0.0, 0.0], [5.0, 5.0, 5.0]);
        let p = [2.0, 0.0, 0.0];
        let out: [f32; 3] =
            core::array::from_fn(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3]);
        assert!(close(out, [5.0, 6.0, 5.0], TOL), "{out:?}");
        // Degenerate rotation: a pure translation.
        let m = rigid([0.0; 4], [1.0, 2.0, 3.0], [1.0, 2.0, 4.0]);
        assert_eq!(
            m,
            [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 1.0]
            ]
        );
    }

    #[test]
    fn compose_applies_right_first() {
        let mut t = IDENTITY;
        t[0][3] = 1.0;
        let r = rot_z_about(core::f32::consts::FRAC_PI_2, [0.0; 3]);
        // Translate then rotate: (0,0,0) → (1,0,0) → (0,1,0).
        let m = compose(&r, &t);
        assert!(close([m[0][3], m[1][3], m[2][3]], [0.0, 1.0, 0.0], TOL));
    }
}
