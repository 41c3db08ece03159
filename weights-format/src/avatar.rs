//! The avatar file (docs/DESIGN.md §7): a skinned rest mesh, its bones, top-4 skin weights and the
//! map from the 50 pose joints to bones.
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
pub const VERSION: u16 = 4;
/// The same payload sealed (signature, key id, content version: [`crate::signed`]).
pub const SEALED_VERSION: u16 = 5;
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
/// Joints in a pose frame (the layout of `stgt_core::graph`, which re-exports this one).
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

/// How a bone's rotation is found from the pose joints (docs/DESIGN.md §8).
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

/// One level of detail: its own vertex set (positions, normals, skin, colours) and the triangles
/// over it. Level 0 is the full mesh; lower levels are decimated meshes with fewer vertices, so a
/// device skins and stores only what the level draws. Borrowed fields are raw little-endian arrays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Level<'a> {
    /// Number of vertices `n` of this level.
    pub vertex_count: u32,
    /// `n × 3` little-endian `i16`, dequantised with the file's scale and offset.
    pub positions: &'a [u8],
    /// `n × 3` `i8`, optional (the device may derive normals instead).
    pub normals: Option<&'a [u8]>,
    /// `t × 3` little-endian `u16` indices into this level's vertices.
    pub triangles: &'a [u8],
    /// `n × 4` bone indices.
    pub skin_bones: &'a [u8],
    /// `n × 4` weights, each vertex summing to exactly [`WEIGHT_SUM`]; unused slots weigh 0.
    pub skin_weights: &'a [u8],
    /// `n × 3` RGB888 surface colours (skin, clothes, face), optional: without them a renderer
    /// paints one colour. They belong to the vertices, so skinning carries them with the body.
    pub colors: Option<&'a [u8]>,
}

/// The postcard payload of an avatar file. Borrowed fields are raw little-endian arrays, read with
/// explicit conversions by [`AvatarView`] and [`LevelView`] (never transmuted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AvatarRepr<'a> {
    /// Free text naming the source (for `host-tools` to print).
    pub name: &'a str,
    /// Dequantisation of every level's positions: `position = offset + scale · q` per axis.
    pub position_scale: [f32; 3],
    /// Dequantisation offset, metres.
    pub position_offset: [f32; 3],
    /// `[0]` the full mesh, later ones lower levels of detail, each with its own vertices.
    #[serde(borrow)]
    pub levels: heapless::Vec<Level<'a>, MAX_LODS>,
    /// Bones, parents first.
    #[serde(borrow)]
    pub bones: heapless::Vec<Bone<'a>, MAX_BONES>,
    /// One anchor per pose joint, exactly [`JOINTS`].
    pub joints: heapless::Vec<JointAnchor, JOINTS>,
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

/// Quantised positions `q` (three little-endian `i16` each) dequantised: `offset + scale · q`.
fn dequantised(positions: &[u8], s: [f32; 3], o: [f32; 3]) -> impl Iterator<Item = [f32; 3]> + '_ {
    positions.chunks_exact(POSITION_BYTES).map(move |c| {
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

/// Checks one level against its own vertex count and the rig's `bones`; `l` names it in errors.
fn validate_level(
    r: &AvatarRepr<'_>,
    l: usize,
    level: &Level<'_>,
    bones: usize,
) -> Result<(), Error> {
    let n = level.vertex_count as usize;
    if n == 0 || n > MAX_VERTICES {
        return Err(invalid("level vertex_count", l));
    }
    let sized = |what: &'static str, per: usize, actual: usize| {
        if actual == n * per {
            Ok(())
        } else {
            Err(Error::Shape {
                what,
                index: l,
                expected: n * per,
                actual,
            })
        }
    };
    sized("positions", POSITION_BYTES, level.positions.len())?;
    // Every dequantised vertex inside the extent (a finite but huge scale would overflow later).
    if let Some(v) = dequantised(level.positions, r.position_scale, r.position_offset)
        .position(|p| !in_extent(&p))
    {
        return Err(invalid("vertex position extent", v));
    }
    if let Some(nrm) = level.normals {
        sized("normals", NORMAL_BYTES, nrm.len())?;
    }
    if let Some(c) = level.colors {
        sized("colors", COLOR_BYTES, c.len())?;
    }
    let t = level.triangles;
    if t.is_empty() || !t.len().is_multiple_of(TRIANGLE_BYTES) {
        return Err(invalid("level triangles length", l));
    }
    if t.chunks_exact(2).any(|c| usize::from(u16_at(c, 0)) >= n) {
        return Err(invalid("level vertex index", l));
    }
    sized("skin bones", INFLUENCES, level.skin_bones.len())?;
    sized("skin weights", INFLUENCES, level.skin_weights.len())?;
    if let Some(i) = level
        .skin_bones
        .iter()
        .position(|&b| usize::from(b) >= bones)
    {
        return Err(invalid("skin bone index", i / INFLUENCES));
    }
    for (v, w) in level.skin_weights.chunks_exact(INFLUENCES).enumerate() {
        if w.iter().map(|&x| u32::from(x)).sum::<u32>() != WEIGHT_SUM {
            return Err(invalid("skin weight sum", v));
        }
    }
    Ok(())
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
        if !finite(&r.position_scale)
            || !finite(&r.position_offset)
            || r.position_scale.iter().any(|&s| s <= 0.0)
        {
            return Err(Error::NonFinite {
                what: "position scale/offset",
                index: 0,
            });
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
        if r.levels.is_empty() {
            return Err(invalid("levels", 0));
        }
        for (l, level) in r.levels.iter().enumerate() {
            validate_level(r, l, level, nb)?;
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

    /// Number of levels of detail (1 + lower levels).
    pub fn lod_count(&self) -> usize {
        self.repr.levels.len()
    }

    /// Level of detail `lod` (0 = full mesh), or `None` past the last level.
    pub fn level(&self, lod: usize) -> Option<LevelView<'a>> {
        self.repr.levels.get(lod).map(|level| LevelView {
            level: level.clone(),
            scale: self.repr.position_scale,
            offset: self.repr.position_offset,
        })
    }

    /// The full mesh (level 0, which every valid file has).
    pub fn full(&self) -> LevelView<'a> {
        // `validate` refused a file without levels, so this is level 0; the fallback is unreachable.
        self.level(0).unwrap_or(LevelView {
            level: Level {
                vertex_count: 0,
                positions: &[],
                normals: None,
                triangles: &[],
                skin_bones: &[],
                skin_weights: &[],
                colors: None,
            },
            scale: [1.0; 3],
            offset: [0.0; 3],
        })
    }

    /// Bones, parents before children.
    pub fn bones(&self) -> &[Bone<'a>] {
        &self.repr.bones
    }

    /// The anchor of each of the [`JOINTS`] pose joints.
    pub fn joints(&self) -> &[JointAnchor] {
        &self.repr.joints
    }
}

/// One validated level of detail of an [`AvatarView`]: every accessor is infallible and its
/// indices are the level's own.
#[derive(Debug, Clone)]
pub struct LevelView<'a> {
    level: Level<'a>,
    scale: [f32; 3],
    offset: [f32; 3],
}

impl<'a> LevelView<'a> {
    /// The level's arrays as stored (validated).
    pub fn repr(&self) -> &Level<'a> {
        &self.level
    }

    /// Dequantisation step per axis (the file's).
    pub fn position_scale(&self) -> [f32; 3] {
        self.scale
    }

    /// Dequantisation offset per axis (the file's).
    pub fn position_offset(&self) -> [f32; 3] {
        self.offset
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.level.vertex_count as usize
    }

    /// Rest positions, metres, dequantised.
    pub fn positions(&self) -> impl Iterator<Item = [f32; 3]> + 'a {
        dequantised(self.level.positions, self.scale, self.offset)
    }

    /// Rest position of vertex `v`, or `None` past the end.
    pub fn position(&self, v: usize) -> Option<[f32; 3]> {
        let c = self
            .level
            .positions
            .get(v * POSITION_BYTES..(v + 1) * POSITION_BYTES)?;
        dequantised(c, self.scale, self.offset).next()
    }

    /// Rest unit normals, if the level has them.
    pub fn normals(&self) -> Option<impl Iterator<Item = [f32; 3]> + 'a> {
        self.level
            .normals
            .map(|n| n.as_chunks::<NORMAL_BYTES>().0.iter().map(|&c| normal(c)))
    }

    /// Per-vertex RGB888 colours, if the level has them (zero-copy: one `[r, g, b]` per vertex).
    pub fn colors(&self) -> Option<&'a [[u8; COLOR_BYTES]]> {
        self.level.colors.map(|c| c.as_chunks::<COLOR_BYTES>().0)
    }

    /// Triangles, as indices into this level's vertices.
    pub fn triangles(&self) -> impl Iterator<Item = [u16; 3]> + 'a {
        self.level
            .triangles
            .chunks_exact(TRIANGLE_BYTES)
            .map(|c| [u16_at(c, 0), u16_at(c, 1), u16_at(c, 2)])
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.level.triangles.len() / TRIANGLE_BYTES
    }

    /// Skin influences per vertex: bone indices and weights (summing to [`WEIGHT_SUM`]).
    pub fn skin(&self) -> impl Iterator<Item = ([u8; 4], [u8; 4])> + 'a {
        let bones = self.level.skin_bones.as_chunks::<INFLUENCES>().0;
        let weights = self.level.skin_weights.as_chunks::<INFLUENCES>().0;
        bones.iter().copied().zip(weights.iter().copied())
    }
}

/// A stored normal (three `i8`, unit length × 127) as f32: what every reader of the file computes,
/// so a device reading normals in place gets the same bits as one that decoded them at start.
#[inline(always)]
pub fn normal(c: [u8; NORMAL_BYTES]) -> [f32; 3] {
    c.map(|b| f32::from(b.cast_signed()) / 127.0)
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
        let colors = [10u8, 20, 30, 40, 50, 60, 70, 80, 90, 255, 0, 128];
        let mut levels = heapless::Vec::new();
        levels
            .push(Level {
                vertex_count: 4,
                positions: &positions,
                normals: Some(&normals),
                triangles: &full,
                skin_bones: &skin_bones,
                skin_weights: &skin_weights,
                colors: Some(&colors),
            })
            .unwrap();
        // The lower level keeps the first three vertices, without normals or colours.
        levels
            .push(Level {
                vertex_count: 3,
                positions: &positions[..18],
                normals: None,
                triangles: &low,
                skin_bones: &skin_bones[..12],
                skin_weights: &skin_weights[..12],
                colors: None,
            })
            .unwrap();
        let repr = AvatarRepr {
            name: "test",
            position_scale: [0.01, 0.005, 0.02],
            position_offset: [0.0, 1.0, -0.5],
            levels,
            bones,
            joints,
        };
        write(&repr).unwrap()
    }

    #[test]
    fn round_trip_is_exact_and_accessors_read_hand_values() {
        let bytes = sample_bytes();
        let view = AvatarView::parse(&bytes).unwrap();
        // Re-serialising the parsed payload gives the same bytes.
        assert_eq!(write(view.repr()).unwrap(), bytes);
        let full = view.full();
        assert_eq!(full.vertex_count(), 4);
        assert_eq!(full.position(1), Some([1.0, 1.0, -0.5]));
        assert_eq!(full.position(2), Some([0.0, 2.0, -0.5]));
        assert_eq!(full.position(3), Some([-0.03, 0.98, -0.4]));
        assert_eq!(full.position(4), None);
        let n: Vec<_> = full.normals().unwrap().collect();
        assert_eq!(n[2], [-1.0, 0.0, 0.0]);
        assert_eq!(view.lod_count(), 2);
        assert_eq!(full.triangles().collect::<Vec<_>>(), [[0, 1, 2], [0, 2, 3]]);
        let low = view.level(1).unwrap();
        assert_eq!(low.vertex_count(), 3);
        assert_eq!(low.triangle_count(), 1);
        assert!(low.normals().is_none() && low.colors().is_none());
        assert!(view.level(2).is_none());
        assert_eq!(view.bones()[1].name, "arm");
        assert_eq!(view.bones()[1].parent, Some(0));
        let skin: Vec<_> = full.skin().collect();
        assert_eq!(skin[3], ([1, 1, 0, 0], [85, 85, 85, 0]));
        assert_eq!(view.joints().len(), JOINTS);
        assert_eq!(view.joints()[1].bone, Some(1));
        assert_eq!(full.colors().unwrap()[3], [255, 0, 128]);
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
        bad.levels[0].skin_weights = &w;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "skin weight sum",
                index: 3
            }
        );
        let mut bad = view.repr().clone();
        bad.levels[0].colors = Some(&w[..9]);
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
        bad.levels[1].triangles = &tri;
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::InvalidAvatar {
                field: "level vertex index",
                index: 1
            }
        );
        // Index 3 is a vertex of the full mesh but not of the three-vertex level.
        let tri3 = [0u8, 0, 1, 0, 3, 0];
        let mut bad = view.repr().clone();
        bad.levels[1].triangles = &tri3;
        assert!(write(&bad).is_err());
        let mut bad = view.repr().clone();
        bad.levels[1].skin_bones = &w[..8];
        assert_eq!(
            write(&bad).unwrap_err(),
            Error::Shape {
                what: "skin bones",
                index: 1,
                expected: 12,
                actual: 8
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
                    let full = v.full();
                    assert_eq!(full.positions().count(), full.vertex_count());
                }
            }
        }
    }

    #[test]
    #[cfg(target_pointer_width = "64")]
    fn view_size_is_bounded() {
        // SPEC.md states this (x86-64); a firmware budgets it on its stack or in a static.
        assert_eq!(size_of::<AvatarView<'_>>(), 5376);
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
