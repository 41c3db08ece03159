//! Base mesh + rig + weights → the device avatar file (docs/DESIGN.md §7, §8).

use anyhow::{Context, Result, bail};
use std::collections::{BTreeMap, HashMap};

use stgt_core::graph::{self, HAND_POINTS, JOINTS};
use stgt_core::math::{self, Quat, Vec3};
use stgt_weights::avatar::{self as fmt, AvatarRepr, Bone, Drive, JointAnchor, WEIGHT_SUM};
use stgt_weights::heapless;

use super::look::{self, Landmarks, Look, Part};
use super::obj::Obj;
use super::rig::{RigBone, Weights, place};

/// The MakeHuman mesh is in decimetres; the avatar file is in metres.
pub const UNIT: f32 = 0.1;
/// The skin group of the base mesh; the other helpers (tights, hair, joint cubes) are excluded.
pub const BODY_GROUP: &str = "body";
/// The eyeball helpers, kept so that the face has eyes (painted sclera, iris and pupil).
pub const EYE_GROUPS: [&str; 2] = ["helper-l-eye", "helper-r-eye"];

/// What the import measured, for the operator and the report.
#[derive(Debug, Default, Clone)]
pub struct Stats {
    /// Vertices kept.
    pub vertices: usize,
    /// Source quads (or polygons) in the body group.
    pub source_faces: usize,
    /// Triangles per level of detail, full mesh first.
    pub triangles: Vec<usize>,
    /// Vertices per level of detail (each level keeps the ones its triangles use).
    pub level_vertices: Vec<usize>,
    /// meshopt's relative error per lower level of detail.
    pub lod_error: Vec<f32>,
    /// Bones.
    pub bones: usize,
    /// Vertices with more than four influences before truncation.
    pub over_four: usize,
    /// Largest influence count seen.
    pub max_influences: usize,
    /// Weight mass dropped by keeping the top 4: largest and mean over the vertices that lost any.
    pub dropped_max: f32,
    /// See `dropped_max`.
    pub dropped_mean: f32,
    /// Largest position quantisation error, metres.
    pub quant_error: f32,
}

/// One vertex's influences, strongest first.
pub type Influences = Vec<(u8, f32)>;

/// Everything the import produced, in file order, before quantisation.
#[derive(Debug, Clone)]
pub struct Imported {
    /// Rest positions, metres.
    pub positions: Vec<Vec3>,
    /// Full-mesh triangles.
    pub triangles: Vec<[u16; 3]>,
    /// All source influences per vertex (for measuring truncation).
    pub influences: Vec<Influences>,
    /// Per-vertex colours (what the file stores).
    pub colors: Vec<[u8; 3]>,
    /// The sealed file.
    pub bytes: Vec<u8>,
    /// Counts and measured errors.
    pub stats: Stats,
}

/// Blender bone frame from head, tail and roll in Blender's z-up axes, returned in avatar (y-up) axes.
fn orientation(head: Vec3, tail: Vec3, roll: f32) -> Quat {
    // Avatar (OBJ) axes are Blender's rotated −90° about x: (x, y, z)_blender = (x, −z, y)_obj.
    let to_bl = |v: Vec3| [v[0], -v[2], v[1]];
    let dir = to_bl(math::sub(tail, head));
    // Blender: the bone's y axis is its direction, reached by the minimal rotation from +y, then rolled.
    let align = math::shortest_arc([0.0, 1.0, 0.0], dir);
    let q_bl = math::qmul(align, math::from_axis_angle([0.0, 1.0, 0.0], roll));
    let c = math::from_axis_angle([1.0, 0.0, 0.0], -core::f32::consts::FRAC_PI_2);
    math::qmul(c, q_bl)
}

/// Parents before children: depth first from the roots, siblings by name.
fn bone_order(rig: &BTreeMap<String, RigBone>) -> Result<Vec<String>> {
    let mut children: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (name, b) in rig {
        if !b.parent.is_empty() && !rig.contains_key(&b.parent) {
            bail!("bone `{name}`: parent `{}` is not in the rig", b.parent);
        }
        children.entry(b.parent.as_str()).or_default().push(name);
    }
    let mut order = Vec::new();
    let mut stack: Vec<&str> = children.get("").cloned().unwrap_or_default();
    stack.reverse();
    while let Some(n) = stack.pop() {
        order.push(n.to_string());
        if let Some(c) = children.get(n) {
            stack.extend(c.iter().rev());
        }
    }
    if order.len() != rig.len() {
        bail!(
            "rig: {} of {} bones are not reachable from a root (cycle?)",
            rig.len() - order.len(),
            rig.len()
        );
    }
    if order.len() > fmt::MAX_BONES {
        bail!(
            "rig has {} bones; the avatar file holds at most {}",
            order.len(),
            fmt::MAX_BONES
        );
    }
    Ok(order)
}

/// Round non-negative weights to integers summing to exactly [`WEIGHT_SUM`] (largest remainder).
pub fn quantise_weights(w: &[f32]) -> Vec<u8> {
    let total: f64 = w.iter().map(|&x| f64::from(x.max(0.0))).sum();
    if total <= 0.0 {
        let mut out = vec![0u8; w.len()];
        if let Some(first) = out.first_mut() {
            *first = WEIGHT_SUM as u8;
        }
        return out;
    }
    let scaled: Vec<f64> = w
        .iter()
        .map(|&x| f64::from(x.max(0.0)) / total * f64::from(WEIGHT_SUM))
        .collect();
    let mut out: Vec<u32> = scaled.iter().map(|s| s.floor() as u32).collect();
    let short = WEIGHT_SUM - out.iter().sum::<u32>();
    let mut by_rem: Vec<usize> = (0..w.len()).collect();
    // Largest fractional part first; ties to the earlier (stronger) influence.
    by_rem.sort_by(|&a, &b| {
        (scaled[b] - scaled[b].floor())
            .total_cmp(&(scaled[a] - scaled[a].floor()))
            .then(a.cmp(&b))
    });
    for &i in by_rem.iter().take(short as usize) {
        out[i] += 1;
    }
    out.into_iter().map(|x| x as u8).collect()
}

/// Per-axis quantisation: `p = offset + scale · q`, q in i16, spanning each axis's full range.
fn quantise_positions(p: &[Vec3]) -> ([f32; 3], [f32; 3], Vec<u8>, f32) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in p {
        for a in 0..3 {
            lo[a] = lo[a].min(v[a]);
            hi[a] = hi[a].max(v[a]);
        }
    }
    let scale: [f32; 3] =
        core::array::from_fn(|a| ((hi[a] - lo[a]) / 65535.0).max(f32::MIN_POSITIVE));
    // q = −32768 at the minimum.
    let offset: [f32; 3] = core::array::from_fn(|a| lo[a] + 32768.0 * scale[a]);
    let mut bytes = Vec::with_capacity(p.len() * 6);
    let mut err = 0.0f32;
    for v in p {
        for a in 0..3 {
            let q = ((v[a] - offset[a]) / scale[a])
                .round()
                .clamp(-32768.0, 32767.0) as i16;
            err = err.max((offset[a] + scale[a] * f32::from(q) - v[a]).abs());
            bytes.extend_from_slice(&q.to_le_bytes());
        }
    }
    (scale, offset, bytes, err)
}

/// Area-weighted vertex normals, quantised to i8 × 127.
fn normals(p: &[Vec3], tris: &[[u16; 3]]) -> Vec<u8> {
    let mut n = vec![[0.0f32; 3]; p.len()];
    for t in tris {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let f = math::cross(math::sub(b, a), math::sub(c, a));
        for &i in t {
            n[i as usize] = math::add(n[i as usize], f);
        }
    }
    n.iter()
        .flat_map(|v| {
            math::normalize_or(*v, [0.0, 1.0, 0.0]).map(|c| ((c * 127.0).round() as i8) as u8)
        })
        .collect()
}

fn lod(positions: &[Vec3], tris: &[[u16; 3]], fraction: f32) -> (Vec<[u16; 3]>, f32) {
    let indices: Vec<u32> = tris.iter().flatten().map(|&i| u32::from(i)).collect();
    let target = ((indices.len() as f32 * fraction) as usize / 3) * 3;
    let mut error = 0.0f32;
    // Error bound 5 % of the mesh extent: loose enough to reach the target, the target decides.
    let out = meshopt::simplify_decoder(
        &indices,
        positions,
        target,
        0.05,
        meshopt::SimplifyOptions::None,
        Some(&mut error),
    );
    let tris = out
        .chunks_exact(3)
        .map(|c| [c[0] as u16, c[1] as u16, c[2] as u16])
        .collect();
    (tris, error)
}

/// The full mesh's per-vertex arrays as the file stores them (bytes per vertex: 6, 3, 4, 4, 3).
struct LevelArrays<'a> {
    positions: &'a [u8],
    normals: &'a [u8],
    skin_bones: &'a [u8],
    skin_weights: &'a [u8],
    colors: &'a [u8],
}

/// One level's arrays, owned until the file is written.
struct OwnedLevel {
    vertex_count: usize,
    positions: Vec<u8>,
    normals: Vec<u8>,
    triangles: Vec<u8>,
    skin_bones: Vec<u8>,
    skin_weights: Vec<u8>,
    colors: Vec<u8>,
}

fn tri_bytes(t: &[[u16; 3]]) -> Vec<u8> {
    t.iter().flatten().flat_map(|i| i.to_le_bytes()).collect()
}

impl LevelArrays<'_> {
    /// Every vertex, with `triangles` as they are.
    fn all(&self, triangles: &[[u16; 3]]) -> OwnedLevel {
        OwnedLevel {
            vertex_count: self.positions.len() / fmt::POSITION_BYTES,
            positions: self.positions.to_vec(),
            normals: self.normals.to_vec(),
            triangles: tri_bytes(triangles),
            skin_bones: self.skin_bones.to_vec(),
            skin_weights: self.skin_weights.to_vec(),
            colors: self.colors.to_vec(),
        }
    }

    /// The vertices `triangles` use, in ascending order of their full-mesh index, and the
    /// triangles renumbered onto them (same order, same winding).
    fn subset(&self, triangles: &[[u16; 3]]) -> OwnedLevel {
        let mut used: Vec<u16> = triangles.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let local: HashMap<u16, u16> = used
            .iter()
            .enumerate()
            .map(|(k, &v)| (v, k as u16))
            .collect();
        let pick = |bytes: &[u8], per: usize| -> Vec<u8> {
            used.iter()
                .flat_map(|&v| &bytes[usize::from(v) * per..(usize::from(v) + 1) * per])
                .copied()
                .collect()
        };
        let renumbered: Vec<[u16; 3]> = triangles.iter().map(|t| t.map(|v| local[&v])).collect();
        OwnedLevel {
            vertex_count: used.len(),
            positions: pick(self.positions, fmt::POSITION_BYTES),
            normals: pick(self.normals, fmt::NORMAL_BYTES),
            triangles: tri_bytes(&renumbered),
            skin_bones: pick(self.skin_bones, fmt::INFLUENCES),
            skin_weights: pick(self.skin_weights, fmt::INFLUENCES),
            colors: pick(self.colors, fmt::COLOR_BYTES),
        }
    }
}

impl OwnedLevel {
    fn level(&self) -> fmt::Level<'_> {
        fmt::Level {
            vertex_count: self.vertex_count as u32,
            positions: &self.positions,
            normals: Some(&self.normals),
            triangles: &self.triangles,
            skin_bones: &self.skin_bones,
            skin_weights: &self.skin_weights,
            colors: Some(&self.colors),
        }
    }
}

fn joint_of(name: &str) -> Result<usize> {
    graph::JOINT_NAMES
        .iter()
        .position(|n| *n == name)
        .with_context(|| format!("joint `{name}` is not in stgt_core::graph"))
}

/// Mean of a helper group's vertices, metres.
fn group_centre(obj: &Obj, group: &str) -> Result<Vec3> {
    let v = obj
        .group_vertices(group)
        .filter(|v| !v.is_empty())
        .with_context(|| format!("base mesh has no `{group}` group"))?;
    let sum = v
        .iter()
        .fold([0.0; 3], |s, &i| math::add(s, obj.positions[i as usize]));
    Ok(math::scale(sum, UNIT / v.len() as f32))
}

/// Convert the three MakeHuman sources (the mesh already shaped by `look.body`) into the avatar
/// file, painted as `look` says.
pub fn convert(
    obj: &Obj,
    rig: &BTreeMap<String, RigBone>,
    weights: &Weights,
    lods: &[f32],
    look: &Look,
) -> Result<Imported> {
    let mut stats = Stats::default();
    let body = obj
        .groups
        .get(BODY_GROUP)
        .with_context(|| format!("base mesh has no `{BODY_GROUP}` group"))?;
    stats.source_faces = body.len();
    let mut faces: Vec<&Vec<u32>> = body.iter().collect();
    let mut used = obj.group_vertices(BODY_GROUP).unwrap_or_default();
    for g in EYE_GROUPS {
        let eye = obj
            .groups
            .get(g)
            .with_context(|| format!("base mesh has no `{g}` group"))?;
        faces.extend(eye);
        used.extend(obj.group_vertices(g).unwrap_or_default());
    }
    used.sort_unstable();
    used.dedup();
    let eye_vertices: std::collections::BTreeSet<u32> = EYE_GROUPS
        .iter()
        .flat_map(|g| obj.group_vertices(g).unwrap_or_default())
        .collect();
    if used.len() > fmt::MAX_VERTICES {
        bail!(
            "body has {} vertices; u16 indices allow {}",
            used.len(),
            fmt::MAX_VERTICES
        );
    }
    // Source vertex → file vertex (the body group is 0..13380 in hm08, but do not rely on it).
    let remap: BTreeMap<u32, u16> = used
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, i as u16))
        .collect();
    let positions: Vec<Vec3> = used
        .iter()
        .map(|&v| math::scale(obj.positions[v as usize], UNIT))
        .collect();
    stats.vertices = positions.len();

    let mut triangles = Vec::new();
    for f in faces {
        let f: Vec<u16> = f.iter().map(|v| remap[v]).collect();
        if f.len() == 4 {
            // Split a quad along its shorter diagonal: flatter, better-shaped triangles.
            let d = |a: u16, b: u16| {
                math::norm(math::sub(positions[a as usize], positions[b as usize]))
            };
            if d(f[0], f[2]) <= d(f[1], f[3]) {
                triangles.push([f[0], f[1], f[2]]);
                triangles.push([f[0], f[2], f[3]]);
            } else {
                triangles.push([f[0], f[1], f[3]]);
                triangles.push([f[1], f[2], f[3]]);
            }
        } else {
            for k in 1..f.len() - 1 {
                triangles.push([f[0], f[k], f[k + 1]]);
            }
        }
    }

    let order = bone_order(rig)?;
    let index: BTreeMap<&str, u8> = order
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i as u8))
        .collect();
    let mut heads = Vec::new();
    let mut tails = Vec::new();
    for name in &order {
        let b = &rig[name];
        heads.push(math::scale(place(&b.head, obj, name)?, UNIT));
        tails.push(math::scale(place(&b.tail, obj, name)?, UNIT));
    }
    let bone = |n: &str| {
        index
            .get(n)
            .copied()
            .with_context(|| format!("the rig has no bone `{n}` (expected the game_engine rig)"))
    };
    let head_of = |n: &str| bone(n).map(|b| heads[b as usize]);
    let tail_of = |n: &str| bone(n).map(|b| tails[b as usize]);

    // Anchors: where each pose joint sits on the avatar (a bone head, so drives pivot exactly there).
    let mut anchors = vec![
        JointAnchor {
            bone: None,
            rest: [0.0; 3]
        };
        JOINTS
    ];
    let mut drives: BTreeMap<u8, Drive> = BTreeMap::new();
    let mut set = |j: usize, b: &str, rest: Vec3| -> Result<()> {
        anchors[j] = JointAnchor {
            bone: Some(bone(b)?),
            rest,
        };
        Ok(())
    };
    // The pose neck is mid-shoulder (OpenPose BODY_25), so its anchor is too, carried by the chest.
    let neck = math::scale(
        math::add(tail_of("clavicle_l")?, tail_of("clavicle_r")?),
        0.5,
    );
    set(graph::NECK, "spine_03", neck)?;
    // The nose tip: the most forward vertex on the midline above the neck joint.
    let neck_y = head_of("neck_01")?[1];
    let nose = positions
        .iter()
        .filter(|p| p[1] > neck_y + 0.05 && p[0].abs() < 0.01)
        .max_by(|a, b| a[2].total_cmp(&b[2]))
        .copied()
        .context("base mesh: no face vertices above the neck for the nose")?;
    set(graph::NOSE, "head", nose)?;
    const FINGERS: [&str; 5] = ["thumb", "index", "middle", "ring", "pinky"];
    for (side, s) in [("L", "l"), ("R", "r")] {
        let j = |n: &str| joint_of(&format!("{side}_{n}"));
        let b = |n: &str| format!("{n}_{s}");
        set(j("SHOULDER")?, &b("upperarm"), head_of(&b("upperarm"))?)?;
        set(j("ELBOW")?, &b("lowerarm"), head_of(&b("lowerarm"))?)?;
        set(j("WRIST")?, &b("hand"), head_of(&b("hand"))?)?;
        let hand0 = j("WRIST_H")?;
        set(hand0, &b("hand"), head_of(&b("hand"))?)?;
        for (f, finger) in FINGERS.iter().enumerate() {
            for k in 0..3 {
                let bn = b(&format!("{finger}_0{}", k + 1));
                set(hand0 + 1 + 4 * f + k, &bn, head_of(&bn)?)?;
            }
            let tip = b(&format!("{finger}_03"));
            set(hand0 + 4 + 4 * f, &tip, tail_of(&tip)?)?;
        }
        let u8j = |x: usize| x as u8;
        drives.insert(
            bone(&b("clavicle"))?,
            Drive::Swing {
                from: u8j(graph::NECK),
                to: u8j(j("SHOULDER")?),
            },
        );
        drives.insert(
            bone(&b("upperarm"))?,
            Drive::Hinge {
                from: u8j(j("SHOULDER")?),
                to: u8j(j("ELBOW")?),
                bend: u8j(j("WRIST")?),
            },
        );
        drives.insert(
            bone(&b("lowerarm"))?,
            Drive::Forearm {
                from: u8j(j("ELBOW")?),
                to: u8j(j("WRIST")?),
            },
        );
        drives.insert(
            bone(&b("hand"))?,
            Drive::Palm {
                from: u8j(hand0),
                knuckles: [5, 9, 13, 17].map(|k| u8j(hand0 + k)),
            },
        );
        for (f, finger) in FINGERS.iter().enumerate() {
            for k in 0..3 {
                let from = hand0 + 1 + 4 * f + k;
                drives.insert(
                    bone(&b(&format!("{finger}_0{}", k + 1)))?,
                    Drive::Swing {
                        from: u8j(from),
                        to: u8j(from + 1),
                    },
                );
            }
        }
    }
    const _: () = assert!(HAND_POINTS == 21);
    // The head is not driven: one nose point cannot tell head pitch from missing depth, and on the
    // fixture clips (almost no z) aiming neck → nose tilted the head back by about 30° in every frame.
    // The nose stays anchored for forward kinematics and overlays.

    let mut bones: heapless::Vec<Bone<'_>, { fmt::MAX_BONES }> = heapless::Vec::new();
    for (i, name) in order.iter().enumerate() {
        let b = &rig[name];
        let parent = if b.parent.is_empty() {
            None
        } else {
            Some(index[b.parent.as_str()])
        };
        bones
            .push(Bone {
                name,
                parent,
                head: heads[i],
                tail: tails[i],
                orientation: orientation(heads[i], tails[i], b.roll),
                drive: drives.get(&(i as u8)).copied(),
            })
            .map_err(|_| anyhow::anyhow!("too many bones"))?;
    }
    stats.bones = bones.len();

    // Skin: all source influences per kept vertex, strongest first.
    let mut influences: Vec<Influences> = vec![Vec::new(); positions.len()];
    for (bname, list) in &weights.weights {
        let b = bone(bname)?;
        for &(v, w) in list {
            if let Some(&i) = remap.get(&v)
                && w > 0.0
            {
                influences[i as usize].push((b, w));
            }
        }
    }
    let mut skin_bones = Vec::with_capacity(positions.len() * 4);
    let mut skin_weights = Vec::with_capacity(positions.len() * 4);
    let mut dropped = Vec::new();
    for (v, inf) in influences.iter_mut().enumerate() {
        inf.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        if inf.is_empty() {
            bail!("vertex {v} has no skin weights");
        }
        stats.max_influences = stats.max_influences.max(inf.len());
        let total: f32 = inf.iter().map(|x| x.1).sum();
        if inf.len() > 4 {
            stats.over_four += 1;
            dropped.push(inf[4..].iter().map(|x| x.1).sum::<f32>() / total);
        }
        let top: Vec<(u8, f32)> = inf.iter().take(4).copied().collect();
        let q = quantise_weights(&top.iter().map(|x| x.1).collect::<Vec<_>>());
        for k in 0..4 {
            let (b, w) = match (top.get(k), q.get(k)) {
                (Some(&(b, _)), Some(&w)) => (b, w),
                _ => (0, 0),
            };
            skin_bones.push(b);
            skin_weights.push(w);
        }
    }
    stats.dropped_max = dropped.iter().copied().fold(0.0, f32::max);
    stats.dropped_mean = if dropped.is_empty() {
        0.0
    } else {
        dropped.iter().sum::<f32>() / dropped.len() as f32
    };

    let marks = Landmarks {
        eyes: [
            group_centre(obj, EYE_GROUPS[0])?,
            group_centre(obj, EYE_GROUPS[1])?,
        ],
        // Between the teeth helpers: where the lips meet (the `joint-mouth` cube sits higher,
        // at the nose).
        mouth: math::scale(
            math::add(
                group_centre(obj, "helper-upper-teeth")?,
                group_centre(obj, "helper-lower-teeth")?,
            ),
            0.5,
        ),
        neck: head_of("neck_01")?,
        spine: head_of("spine_01")?,
        pelvis: head_of("pelvis")?,
        forearms: [
            (head_of("lowerarm_l")?, tail_of("lowerarm_l")?),
            (head_of("lowerarm_r")?, tail_of("lowerarm_r")?),
        ],
    };
    let parts: Vec<Part> = used
        .iter()
        .map(|v| {
            if eye_vertices.contains(v) {
                Part::Eye
            } else {
                Part::Body
            }
        })
        .collect();
    let dominant: Vec<&str> = influences
        .iter()
        .map(|inf| inf.first().map_or("", |&(b, _)| order[b as usize].as_str()))
        .collect();
    let colors = look::paint(look, &marks, &positions, &parts, &dominant);
    let clothed: Vec<bool> = colors
        .iter()
        .map(|c| [look.shirt, look.trousers].contains(c))
        .collect();
    let mut positions = positions;
    look::drape(&mut positions, &triangles, &clothed, look::DRAPE_ITERATIONS);
    let color_bytes: Vec<u8> = colors.iter().flatten().copied().collect();

    let (scale, offset, qpos, qerr) = quantise_positions(&positions);
    stats.quant_error = qerr;
    let nrm = normals(&positions, &triangles);
    let mut level_meshes = vec![triangles.clone()];
    for &f in lods {
        if !(f > 0.0 && f < 1.0) {
            bail!("--lod {f}: expected a fraction of the full mesh's triangles in (0, 1)");
        }
        let (t, e) = lod(&positions, &triangles, f);
        stats.lod_error.push(e);
        level_meshes.push(t);
    }
    if level_meshes.len() > fmt::MAX_LODS {
        bail!(
            "{} levels of detail; the file holds at most {}",
            level_meshes.len(),
            fmt::MAX_LODS
        );
    }
    // Each level keeps only the vertices its triangles use, with their data carried over.
    let full = LevelArrays {
        positions: &qpos,
        normals: &nrm,
        skin_bones: &skin_bones,
        skin_weights: &skin_weights,
        colors: &color_bytes,
    };
    let owned: Vec<OwnedLevel> = level_meshes
        .iter()
        .enumerate()
        .map(|(l, t)| {
            let level = if l == 0 { full.all(t) } else { full.subset(t) };
            stats.triangles.push(t.len());
            stats.level_vertices.push(level.vertex_count);
            level
        })
        .collect();
    let mut levels = heapless::Vec::new();
    for o in &owned {
        levels
            .push(o.level())
            .map_err(|_| anyhow::anyhow!("too many levels of detail"))?;
    }
    let name = format!(
        "MakeHuman hm08 base mesh, game_engine rig (anny 0.6.2, CC0); body {}",
        look.body
            .iter()
            .map(|(t, w)| format!("{t}:{w}"))
            .collect::<Vec<_>>()
            .join(",")
    );
    let repr = AvatarRepr {
        name: &name,
        position_scale: scale,
        position_offset: offset,
        levels,
        bones,
        joints: heapless::Vec::from_slice(&anchors).map_err(|_| anyhow::anyhow!("joint table"))?,
    };
    let bytes = fmt::write(&repr)
        .map_err(|e| anyhow::anyhow!("avatar file rejected by its own reader: {e}"))?;
    Ok(Imported {
        positions,
        triangles,
        influences,
        colors,
        bytes,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_remainder_sums_to_255() {
        assert_eq!(quantise_weights(&[0.5, 0.5]), vec![128, 127]);
        assert_eq!(quantise_weights(&[1.0, 1.0, 1.0]), vec![85, 85, 85]);
        assert_eq!(
            quantise_weights(&[0.7, 0.2, 0.06, 0.04]),
            vec![179, 51, 15, 10]
        );
        assert_eq!(quantise_weights(&[0.0, 0.0]), vec![255, 0]);
        for w in [
            [0.333, 0.333, 0.334, 0.0],
            [0.9, 0.05, 0.03, 0.02],
            [0.26, 0.25, 0.25, 0.24],
        ] {
            assert_eq!(
                quantise_weights(&w)
                    .iter()
                    .map(|&x| u32::from(x))
                    .sum::<u32>(),
                255
            );
        }
    }

    #[test]
    fn blender_frame_points_y_along_the_bone() {
        let q = orientation([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.3);
        let y = math::rotate(q, [0.0, 1.0, 0.0]);
        assert!(math::norm(math::sub(y, [0.0, 0.0, 1.0])) < 1e-6, "{y:?}");
    }
}
