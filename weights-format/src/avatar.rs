//! The avatar file (DESIGN §7): a skinned rest mesh, its bones, top-4 skin weights and the map from the
//! 50 pose joints to bones.
//!
//! Contract: [`AvatarView::parse`] checks the envelope (magic, version, length, CRC32) and every field
//! once — lengths, vertex and bone indices, weight sums, parent order, finite floats — so that every
//! accessor afterwards is infallible and panic-free. Parsing borrows the file (`&[u8]` in flash) and
//! never allocates; [`AvatarView`] is a few kilobytes of stack (the bone table is bounded by
//! [`MAX_BONES`]). The byte layout is in `SPEC.md`, "Avatar file".
//!
//! Coordinates: metres, y up, the avatar faces +z, +x is the avatar's own left.

use serde::{Deserialize, Serialize};

use crate::Error;

/// File magic: "STGA" (STGT avatar).
pub const MAGIC: [u8; 4] = crate::envelope::MAGIC_AVATAR;
/// The avatar format version of a plain file (see SPEC.md, "Stability").
pub const VERSION: u16 = 2;
/// The same payload sealed (signature, key id, content version: [`crate::signed`]).
pub const SEALED_VERSION: u16 = 3;
/// The versions this reader accepts.
pub const FORMAT: crate::envelope::Format = crate::envelope::Format {
    magic: MAGIC,
    version: VERSION,
    sealed_version: SEALED_VERSION,
};
/// Most bones a file may hold; bone indices are `u8`.
pub const MAX_BONES: usize = 64;
/// Most index lists (the full mesh plus lower levels of detail).
pub const MAX_LODS: usize = 4;
/// Most vertices: triangle indices are `u16`.
pub const MAX_VERTICES: usize = 1 << 16;
/// Joints in a pose frame (the layout of `stgt_core::graph`; core asserts they agree).
pub const JOINTS: usize = 50;
/// Skin influences per vertex.
pub const INFLUENCES: usize = 4;
/// Every vertex's weights sum to exactly this, so `Σ wᵢ/255 = 1` with no renormalisation on device.
pub const WEIGHT_SUM: u32 = 255;
/// Largest coordinate magnitude, metres, anywhere in the file (vertices, bones, anchors). A finite
/// but huge value (1e38) would overflow to infinity in skinning or framing; a person fits easily.
pub const MAX_EXTENT_M: f32 = 1000.0;

// Triangle indices are u16, bone and joint indices u8.
const _: () = assert!(MAX_VERTICES == u16::MAX as usize + 1);
const _: () = assert!(MAX_BONES <= u8::MAX as usize);
const _: () = assert!(JOINTS <= u8::MAX as usize);

/// Bytes per quantised position (three little-endian `i16`).
pub const POSITION_BYTES: usize = 6;
/// Bytes per quantised normal (three `i8`, unit length times 127).
pub const NORMAL_BYTES: usize = 3;
/// Bytes per triangle (three little-endian `u16` vertex indices).
pub const TRIANGLE_BYTES: usize = 6;
/// Bytes per vertex colour (RGB888).
pub const COLOR_BYTES: usize = 3;

/// How a bone's rotation is found from the pose joints (DESIGN §8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Drive {
    /// Swing only: the shortest arc taking the rest segment `from → to` onto the target's.
    Swing {
        /// Joint at the bone's head end.
        from: u8,
        /// Joint at the far end.
        to: u8,
    },
    /// Swing, with the twist set by the bend plane through `from → to → bend` (an elbow).
    Hinge {
        /// Joint at the bone's head end (shoulder).
        from: u8,
        /// Joint at the far end (elbow).
        to: u8,
        /// The next joint along the limb (wrist), which spans the bend plane.
        bend: u8,
    },
    /// Swing, with the twist taken from the palm frame of the child bone driven by [`Drive::Palm`]
    /// (forearm pronation).
    Forearm {
        /// Joint at the bone's head end (elbow).
        from: u8,
        /// Joint at the far end (wrist).
        to: u8,
    },
    /// A full rotation from the palm frame: the rotation best aligning the rest vectors
    /// `from → knuckle` to the target's (Kabsch).
    Palm {
        /// The wrist joint.
        from: u8,
        /// Knuckle joints (index, middle, ring, pinky MCP).
        knuckles: [u8; 4],
    },
}

impl Drive {
    /// Every joint index this drive reads.
    fn joints(&self) -> [u8; 5] {
        match *self {
            Drive::Swing { from, to } | Drive::Forearm { from, to } => [from, to, to, to, to],
            Drive::Hinge { from, to, bend } => [from, to, bend, bend, bend],
            Drive::Palm { from, knuckles } => {
                let [a, b, c, d] = knuckles;
                [from, a, b, c, d]
            }
        }
    }
}

/// One bone of the rig, in the rest (bind) pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bone<'a> {
    /// Rig name (`upperarm_l`, `index_02_r`, …).
    pub name: &'a str,
    /// Parent bone; always an earlier bone, so index order is a valid evaluation order.
    pub parent: Option<u8>,
    /// Head (the pivot), metres.
    pub head: [f32; 3],
    /// Tail, metres.
    pub tail: [f32; 3],
    /// The bone's own rest frame in avatar axes, `[x, y, z, w]`: its y axis runs head → tail and x/z
    /// follow the rig's roll (Blender's convention), for exporters; IK and skinning work in avatar axes.
    pub orientation: [f32; 4],
    /// How the IK drives it; `None` keeps its rest rotation relative to the parent.
    pub drive: Option<Drive>,
}

/// Where a pose joint sits on the avatar: a rest position carried rigidly by one bone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointAnchor {
    /// The bone carrying the joint; `None` when the avatar has no counterpart.
    pub bone: Option<u8>,
    /// Rest position, metres.
    pub rest: [f32; 3],
}

/// The postcard payload of an avatar file. Borrowed fields are raw little-endian arrays, read with
/// explicit conversions by [`AvatarView`] (never transmuted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AvatarRepr<'a> {
    /// Free text naming the source (for `host-tools` to print).
    pub name: &'a str,
    /// Number of vertices `n`.
    pub vertex_count: u32,
    /// Dequantisation: `position = offset + scale · q` per axis.
    pub position_scale: [f32; 3],
    /// Dequantisation offset, metres.
    pub position_offset: [f32; 3],
    /// `n × 3` little-endian `i16`.
    pub positions: &'a [u8],
    /// `n × 3` `i8`, optional (the device may derive normals instead).
    pub normals: Option<&'a [u8]>,
    /// Index lists over the same vertices: `[0]` is the full mesh, later ones lower levels of detail.
    /// Each is `t × 3` little-endian `u16`.
    #[serde(borrow)]
    pub lods: heapless::Vec<&'a [u8], MAX_LODS>,
    /// Bones, parents first.
    #[serde(borrow)]
    pub bones: heapless::Vec<Bone<'a>, MAX_BONES>,
    /// `n × 4` bone indices.
    pub skin_bones: &'a [u8],
    /// `n × 4` weights, each vertex summing to exactly [`WEIGHT_SUM`]; unused slots weigh 0.
    pub skin_weights: &'a [u8],
    /// One anchor per pose joint, exactly [`JOINTS`].
    pub joints: heapless::Vec<JointAnchor, JOINTS>,
    /// `n × 3` RGB888 surface colours (skin, clothes, face), optional: without them a renderer
    /// paints one colour. They belong to the vertices, so skinning carries them with the body.
    pub colors: Option<&'a [u8]>,
}

/// A validated avatar file. Every accessor is infallible.
#[derive(Debug, Clone)]
pub struct AvatarView<'a> {
    repr: AvatarRepr<'a>,
}

fn invalid(field: &'static str, index: usize) -> Error {
    Error::InvalidAvatar { field, index }
}

fn shape(what: &'static str, expected: usize, actual: usize) -> Error {
    Error::Shape {
        what,
        index: 0,
        expected,
        actual,
    }
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The vertex positions of `r`, dequantised: `offset + scale · q` per axis.
fn dequantised<'r>(r: &'r AvatarRepr<'_>) -> impl Iterator<Item = [f32; 3]> + 'r {
    let (s, o) = (r.position_scale, r.position_offset);
    r.positions.chunks_exact(POSITION_BYTES).map(move |c| {
        let q = |i: usize| f32::from(u16_at(c, i).cast_signed());
        [o[0] + s[0] * q(0), o[1] + s[1] * q(1), o[2] + s[2] * q(2)]
    })
}

/// Finite and within [`MAX_EXTENT_M`] of the origin on every axis.
fn in_extent(v: &[f32]) -> bool {
    v.iter().all(|x| x.abs() <= MAX_EXTENT_M)
}

fn u16_at(chunk: &[u8], i: usize) -> u16 {
    match (chunk.get(2 * i), chunk.get(2 * i + 1)) {
        (Some(&a), Some(&b)) => u16::from_le_bytes([a, b]),
        _ => 0,
    }
}

impl<'a> AvatarView<'a> {
    /// Check the envelope and every field of an avatar file.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        let payload = crate::envelope::open_file(bytes, &FORMAT)?.payload;
        let repr: AvatarRepr<'a> = postcard::from_bytes(payload)?;
        // Only the writer's own (shortest) encoding is accepted, so every file round-trips exactly.
        if !crate::model::is_canonical(&repr, payload) {
            return Err(Error::Postcard(crate::Decode::NonCanonical));
        }
        Self::validate(&repr)?;
        Ok(AvatarView { repr })
    }

    fn validate(r: &AvatarRepr<'a>) -> Result<(), Error> {
        let n = r.vertex_count as usize;
        if n == 0 || n > MAX_VERTICES {
            return Err(invalid("vertex_count", n));
        }
        if !finite(&r.position_scale)
            || !finite(&r.position_offset)
            || r.position_scale.iter().any(|&s| s <= 0.0)
        {
            return Err(Error::NonFinite {
                what: "position scale/offset",
                index: 0,
            });
        }
        if r.positions.len() != n * POSITION_BYTES {
            return Err(shape("positions", n * POSITION_BYTES, r.positions.len()));
        }
        // Every dequantised vertex inside the extent (a finite but huge scale would overflow later).
        if let Some(v) = dequantised(r).position(|p| !in_extent(&p)) {
            return Err(invalid("vertex position extent", v));
        }
        if let Some(nrm) = r.normals
            && nrm.len() != n * NORMAL_BYTES
        {
            return Err(shape("normals", n * NORMAL_BYTES, nrm.len()));
        }
        if let Some(c) = r.colors
            && c.len() != n * COLOR_BYTES
        {
            return Err(shape("colors", n * COLOR_BYTES, c.len()));
        }
        if r.lods.is_empty() {
            return Err(invalid("lods", 0));
        }
        for (l, lod) in r.lods.iter().enumerate() {
            if lod.is_empty() || lod.len() % TRIANGLE_BYTES != 0 {
                return Err(invalid("lod length", l));
            }
            if lod.chunks_exact(2).any(|c| usize::from(u16_at(c, 0)) >= n) {
                return Err(invalid("lod vertex index", l));
            }
        }
        let nb = r.bones.len();
        if nb == 0 {
            return Err(invalid("bones", 0));
        }
        for (b, bone) in r.bones.iter().enumerate() {
            if let Some(p) = bone.parent
                && usize::from(p) >= b
            {
                // Parents first also rules out cycles.
                return Err(invalid("bone parent", b));
            }
            if !finite(&bone.head) || !finite(&bone.tail) || !finite(&bone.orientation) {
                return Err(Error::NonFinite {
                    what: "bone head/tail/orientation",
                    index: b,
                });
            }
            if !in_extent(&bone.head) || !in_extent(&bone.tail) {
                return Err(invalid("bone head/tail extent", b));
            }
            let q = bone.orientation;
            let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
            if (n2 - 1.0).abs() > 1e-3 {
                return Err(invalid("bone orientation", b));
            }
            if let Some(d) = bone.drive
                && d.joints().iter().any(|&j| usize::from(j) >= JOINTS)
            {
                return Err(invalid("bone drive joint", b));
            }
        }
        for (what, s) in [
            ("skin bones", r.skin_bones),
            ("skin weights", r.skin_weights),
        ] {
            if s.len() != n * INFLUENCES {
                return Err(shape(what, n * INFLUENCES, s.len()));
            }
        }
        if let Some(i) = r.skin_bones.iter().position(|&b| usize::from(b) >= nb) {
            return Err(invalid("skin bone index", i / INFLUENCES));
        }
        for (v, w) in r.skin_weights.chunks_exact(INFLUENCES).enumerate() {
            if w.iter().map(|&x| u32::from(x)).sum::<u32>() != WEIGHT_SUM {
                return Err(invalid("skin weight sum", v));
            }
        }
        if r.joints.len() != JOINTS {
            return Err(shape("joint anchors", JOINTS, r.joints.len()));
        }
        for (j, a) in r.joints.iter().enumerate() {
            if a.bone.is_some_and(|b| usize::from(b) >= nb) || !in_extent(&a.rest) {
                return Err(invalid("joint anchor", j));
            }
        }
        Ok(())
    }

    /// The decoded payload (all of it validated).
    pub fn repr(&self) -> &AvatarRepr<'a> {
        &self.repr
    }

    /// Free-text source name.
    pub fn name(&self) -> &'a str {
        self.repr.name
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.repr.vertex_count as usize
    }

    /// Rest positions, metres, dequantised.
    pub fn positions(&self) -> impl Iterator<Item = [f32; 3]> + '_ {
        dequantised(&self.repr)
    }

    /// Rest position of vertex `v`, or `None` past the end.
    pub fn position(&self, v: usize) -> Option<[f32; 3]> {
        self.positions().nth(v)
    }

    /// Rest unit normals, if the file has them.
    pub fn normals(&self) -> Option<impl Iterator<Item = [f32; 3]> + '_> {
        self.repr.normals.map(|n| {
            n.chunks_exact(NORMAL_BYTES).map(|c| {
                let f = |i: usize| f32::from(c.get(i).map_or(0, |&b| b.cast_signed())) / 127.0;
                [f(0), f(1), f(2)]
            })
        })
    }

    /// Per-vertex RGB888 colours, if the file has them (zero-copy: one `[r, g, b]` per vertex).
    pub fn colors(&self) -> Option<&'a [[u8; COLOR_BYTES]]> {
        self.repr.colors.map(|c| c.as_chunks::<COLOR_BYTES>().0)
    }

    /// Number of index lists (1 + lower levels of detail).
    pub fn lod_count(&self) -> usize {
        self.repr.lods.len()
    }

    /// Triangles of level `lod` (0 = full mesh); empty past the last level.
    pub fn triangles(&self, lod: usize) -> impl Iterator<Item = [u16; 3]> + '_ {
        let bytes: &[u8] = self.repr.lods.get(lod).copied().unwrap_or(&[]);
        bytes
            .chunks_exact(TRIANGLE_BYTES)
            .map(|c| [u16_at(c, 0), u16_at(c, 1), u16_at(c, 2)])
    }

    /// Triangle count of level `lod`.
    pub fn triangle_count(&self, lod: usize) -> usize {
        self.repr
            .lods
            .get(lod)
            .map_or(0, |l| l.len() / TRIANGLE_BYTES)
    }

    /// Bones, parents before children.
    pub fn bones(&self) -> &[Bone<'a>] {
        &self.repr.bones
    }

    /// Skin influences per vertex: bone indices and weights (summing to [`WEIGHT_SUM`]).
    pub fn skin(&self) -> impl Iterator<Item = ([u8; 4], [u8; 4])> + '_ {
        self.repr
            .skin_bones
            .chunks_exact(INFLUENCES)
            .zip(self.repr.skin_weights.chunks_exact(INFLUENCES))
            .map(|(b, w)| {
                let a = |s: &[u8]| core::array::from_fn(|i| s.get(i).copied().unwrap_or(0));
                (a(b), a(w))
            })
    }

    /// The anchor of each of the [`JOINTS`] pose joints.
    pub fn joints(&self) -> &[JointAnchor] {
        &self.repr.joints
    }
}

/// Serialise and seal an avatar; the result is parsed back before it is returned, so a writer can
/// never produce a file the device rejects.
#[cfg(feature = "std")]
pub fn write(repr: &AvatarRepr<'_>) -> Result<Vec<u8>, Error> {
    AvatarView::validate(repr)?;
    let payload = postcard::to_stdvec(repr)?;
    let bytes = crate::envelope::seal(MAGIC, VERSION, &payload);
    AvatarView::parse(&bytes)?;
    Ok(bytes)
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    /// A two-bone, four-vertex avatar: enough to exercise every field.
    fn sample_bytes() -> Vec<u8> {
        let positions: Vec<u8> = [[0i16, 0, 0], [100, 0, 0], [0, 200, 0], [-3, -4, 5]]
            .iter()
            .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
            .collect();
        let normals = [0u8, 127, 0, 0, 127, 0, 129, 0, 0, 0, 0, 127];
        let full: Vec<u8> = [0u16, 1, 2, 0, 2, 3]
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let low: Vec<u8> = [0u16, 1, 2].iter().flat_map(|i| i.to_le_bytes()).collect();
        let mut lods = heapless::Vec::new();
        lods.push(&full[..]).unwrap();
        lods.push(&low[..]).unwrap();
        let mut bones = heapless::Vec::new();
        bones
            .push(Bone {
                name: "root",
                parent: None,
                head: [0.0; 3],
                tail: [0.0, 1.0, 0.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                drive: None,
            })
            .unwrap();
        bones
            .push(Bone {
                name: "arm",
                parent: Some(0),
                head: [0.0, 1.0, 0.0],
                tail: [1.0, 1.0, 0.0],
                orientation: [
                    0.0,
                    0.0,
                    -core::f32::consts::FRAC_1_SQRT_2,
                    core::f32::consts::FRAC_1_SQRT_2,
                ],
                drive: Some(Drive::Hinge {
                    from: 2,
                    to: 3,
                    bend: 4,
                }),
            })
            .unwrap();
        let mut joints = heapless::Vec::new();
        for j in 0..JOINTS {
            let bone = if j < 2 { Some(j as u8) } else { None };
            joints
                .push(JointAnchor {
                    bone,
                    rest: [j as f32, 0.0, 0.0],
                })
                .unwrap();
        }
        let skin_bones = [0u8, 1, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0];
        let skin_weights = [255u8, 0, 0, 0, 200, 55, 0, 0, 128, 127, 0, 0, 85, 85, 85, 0];
        let repr = AvatarRepr {
            name: "test",
            vertex_count: 4,
            position_scale: [0.01, 0.005, 0.02],
            position_offset: [0.0, 1.0, -0.5],
            positions: &positions,
            normals: Some(&normals),
            lods,
            bones,
            skin_bones: &skin_bones,
            skin_weights: &skin_weights,
            joints,
            colors: Some(&[10, 20, 30, 40, 50, 60, 70, 80, 90, 255, 0, 128]),
        };
        write(&repr).unwrap()
    }

    #[test]
    fn round_trip_is_exact_and_accessors_read_hand_values() {
        let bytes = sample_bytes();
        let view = AvatarView::parse(&bytes).unwrap();
        // Re-serialising the parsed payload gives the same bytes.
        assert_eq!(write(view.repr()).unwrap(), bytes);
        assert_eq!(view.vertex_count(), 4);
        assert_eq!(view.position(1), Some([1.0, 1.0, -0.5]));
        assert_eq!(view.position(2), Some([0.0, 2.0, -0.5]));
        assert_eq!(view.position(3), Some([-0.03, 0.98, -0.4]));
        assert_eq!(view.position(4), None);
        let n: Vec<_> = view.normals().unwrap().collect();
        assert_eq!(n[2], [-1.0, 0.0, 0.0]);
        assert_eq!(view.lod_count(), 2);
        assert_eq!(
            view.triangles(0).collect::<Vec<_>>(),
            [[0, 1, 2], [0, 2, 3]]
        );
        assert_eq!(view.triangle_count(1), 1);
        assert_eq!(view.triangles(5).count(), 0);
        assert_eq!(view.bones()[1].name, "arm");
        assert_eq!(view.bones()[1].parent, Some(0));
        let skin: Vec<_> = view.skin().collect();
        assert_eq!(skin[3], ([1, 1, 0, 0], [85, 85, 85, 0]));
        assert_eq!(view.joints().len(), JOINTS);
        assert_eq!(view.joints()[1].bone, Some(1));
        assert_eq!(view.colors().unwrap()[3], [255, 0, 128]);
    }

    #[test]
    fn every_truncation_is_a_typed_error() {
        let bytes = sample_bytes();
        for len in 0..bytes.len() {
            let e = AvatarView::parse(&bytes[..len]).unwrap_err();
            assert!(
                matches!(e, Error::Truncated { .. } | Error::BadMagic),
                "len {len}: {e:?}"
            );
            // Only a prefix shorter than the magic itself can fail to be recognised.
            assert!(
                len < 4 || matches!(e, Error::Truncated { .. }),
                "len {len}: {e:?}"
            );
        }
    }

    #[test]
    fn bit_flips_are_rejected_without_panic() {
        let bytes = sample_bytes();
        let mut rejected = 0;
        for bit in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[bit / 8] ^= 1 << (bit % 8);
            if AvatarView::parse(&b).is_err() {
                rejected += 1;
            }
        }
        // CRC32 detects every single-bit error.
        assert_eq!(rejected, bytes.len() * 8);
        assert!(rejected > 2000, "{rejected}");
    }

    /// Payloads that pass the CRC (re-sealed) but break an invariant must still be refused.
    #[test]
    fn resealed_invalid_payloads_are_refused_by_validation() {
        // Declared first: the payload's borrowed `heapless::Vec` fields are invariant in their lifetime.
        let w = [255u8, 0, 0, 0, 200, 55, 0, 0, 128, 127, 0, 0, 85, 85, 85, 1];
        let tri = [0u8, 0, 1, 0, 4, 0];
        let bytes = sample_bytes();
        let view = AvatarView::parse(&bytes).unwrap();
        let mut bad = view.repr().clone();
        bad.skin_weights = &w;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "skin weight sum",
                index: 3
            }
        );
        let mut bad = view.repr().clone();
        bad.colors = Some(&w[..9]);
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::Shape {
                what: "colors",
                index: 0,
                expected: 12,
                actual: 9
            }
        );
        let mut bad = view.repr().clone();
        bad.bones[0].parent = Some(1);
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "bone parent",
                index: 0
            }
        );
        let mut bad = view.repr().clone();
        // Vertex 2 is the first with a non-zero y (q = 200): 1e30 · 200 is far outside.
        bad.position_scale[1] = 1e30;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "vertex position extent",
                index: 2
            }
        );
        let mut bad = view.repr().clone();
        bad.bones[1].tail[2] = -2.0 * MAX_EXTENT_M;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "bone head/tail extent",
                index: 1
            }
        );
        let mut bad = view.repr().clone();
        bad.lods[1] = &tri;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "lod vertex index",
                index: 1
            }
        );
        // Every payload byte mutated and re-sealed: Err or a valid view, never a panic.
        let payload = postcard::to_stdvec(view.repr()).unwrap();
        for i in 0..payload.len() {
            for x in [0x01u8, 0x80, 0xff] {
                let mut p = payload.clone();
                p[i] ^= x;
                let sealed = crate::envelope::seal(MAGIC, VERSION, &p);
                if let Ok(v) = AvatarView::parse(&sealed) {
                    assert_eq!(v.positions().count(), v.vertex_count());
                }
            }
        }
    }

    #[test]
    #[cfg(target_pointer_width = "64")]
    fn view_size_is_bounded() {
        // SPEC.md states this (x86-64); a firmware budgets it on its stack or in a static.
        assert_eq!(size_of::<AvatarView<'_>>(), 5112);
    }

    #[test]
    fn wrong_version_is_reported() {
        let mut bytes = sample_bytes();
        bytes[4] = 1;
        assert_eq!(
            AvatarView::parse(&bytes).unwrap_err(),
            Error::UnsupportedVersion(1)
        );
    }
}
