//! `--gltf`: a clip as one binary glTF 2.0 file (`.glb`) that any glTF player (three.js, Blender, a
//! signage browser) animates with its own skinning.
//!
//! The file holds the avatar's mesh at one level of detail (only the vertices that level uses),
//! its skin (one joint node per avatar bone, inverse bind matrices, at most four normalised
//! weights per vertex from the avatar file), one material with the avatar's vertex colours
//! (linearised from sRGB, as glTF's `COLOR_0` is linear), and one animation with a rotation
//! keyframe per bone per frame.
//!
//! The rotations are the ones the GIF is drawn with: the clip is lifted by [`lift_clip`] and
//! solved by the same [`Poser`] (`stgt_core::ik::solve`, then `forward`) as [`super::pipeline`],
//! and each bone's keyframe is its normalised local rotation. The mapping is exact, not fitted:
//! `ik::forward` places a bone at `parent_head + parent_rotation · (rest_head − rest_parent_head)`
//! with global rotation `parent_rotation · local`, which is a glTF node whose translation is
//! `rest_head − rest_parent_head` and whose rotation is `local`; and `skin::rigid` is that node's
//! world matrix times an inverse bind matrix that translates by `−rest_head`. A vertex whose
//! weights are all zero stays at rest on the device; here it is bound to the identity armature
//! node, which is then the skin's last joint.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use stgt_weights::avatar::AvatarView;

use super::avatar::{Poser, mesh_from_avatar};
use super::{Clip, Lift, lift_clip, scene};

/// What [`export`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exported {
    /// Vertices of the exported level of detail.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Skin joints (the avatar's bones, plus the armature when some vertex has no weight).
    pub joints: usize,
    /// Keyframes per joint (the clip's frames).
    pub keyframes: usize,
    /// Bytes of the `.glb`.
    pub bytes: usize,
}

/// Writes `clip` on `view` at level of detail `lod` to `path` as a `.glb`, atomically
/// ([`crate::output`]).
pub fn write(
    path: &Path,
    view: &AvatarView<'_>,
    clip: &Clip,
    lod: usize,
    lift: Lift,
) -> Result<Exported> {
    let (bytes, mut info) =
        export(view, clip, lod, lift).with_context(|| format!("exporting {}", path.display()))?;
    info.bytes = bytes.len();
    crate::output::create_parent(path)?;
    crate::output::write_atomic(path, &bytes)?;
    Ok(info)
}

/// The `.glb` bytes of `clip` on `view` at level of detail `lod` ([`Exported::bytes`] is left 0).
pub fn export(
    view: &AvatarView<'_>,
    clip: &Clip,
    lod: usize,
    lift: Lift,
) -> Result<(Vec<u8>, Exported)> {
    anyhow::ensure!(!clip.frames.is_empty(), "the clip has no frames");
    anyhow::ensure!(
        clip.fps.is_finite() && clip.fps > 0.0,
        "frame rate {} is not positive",
        clip.fps
    );
    let mesh = mesh_from_avatar(view, lod)?;
    let tris = &mesh.triangles;
    let bones = view.bones();
    anyhow::ensure!(!bones.is_empty(), "the avatar has no bones");

    // Keyframes: the pipeline's IK, frame by frame, from a fresh state.
    let (targets, _) = lift_clip(view, &clip.frames, lift);
    let mut poser = Poser::new(view);
    let mut matrices = Vec::new();
    let mut rotations: Vec<Vec<[f32; 4]>> = vec![Vec::with_capacity(targets.len()); bones.len()];
    for (f, t) in targets.iter().enumerate() {
        poser
            .pose(t, &mut matrices)
            .with_context(|| format!("frame {f}"))?;
        for (track, q) in rotations.iter_mut().zip(poser.local()) {
            let mut q = unit(*q);
            // Same rotation, the sign nearer the previous key: players that lerp components
            // (rather than slerp) then take the short way too.
            if track.last().is_some_and(|p| dot4(p, &q) < 0.0) {
                q = q.map(|c| -c);
            }
            track.push(q);
        }
    }

    let geometry = Geometry::new(&mesh, tris, bones.len())?;
    let mut b = Builder::default();
    let position = b.vec3(
        &geometry.positions,
        true,
        Some(json::buffer::Target::ArrayBuffer),
    );
    let normal = b.vec3(
        &geometry.normals,
        false,
        Some(json::buffer::Target::ArrayBuffer),
    );
    let joints = b.joints(&geometry.joints);
    let weights = b.floats(
        bytemuck_f32(geometry.weights.iter().flatten()),
        geometry.weights.len(),
        json::accessor::Type::Vec4,
        Some(json::buffer::Target::ArrayBuffer),
    );
    let indices = b.indices(&geometry.indices);
    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), position);
    attributes.insert(Valid(json::mesh::Semantic::Normals), normal);
    attributes.insert(Valid(json::mesh::Semantic::Joints(0)), joints);
    attributes.insert(Valid(json::mesh::Semantic::Weights(0)), weights);
    let base = if let Some(c) = &geometry.colors {
        let color = b.vec3(c, false, Some(json::buffer::Target::ArrayBuffer));
        attributes.insert(Valid(json::mesh::Semantic::Colors(0)), color);
        [1.0; 4]
    } else {
        let [r, g, bl] = scene::SKIN.map(linear);
        [r, g, bl, 1.0]
    };

    let n = bones.len();
    let armature = json::Index::<json::Node>::new(n as u32);
    let mesh_node = json::Index::<json::Node>::new(n as u32 + 1);
    let mut nodes: Vec<json::Node> = bones
        .iter()
        .map(|bone| {
            let parent_head = bone
                .parent
                .and_then(|p| bones.get(usize::from(p)))
                .map_or([0.0; 3], |p| p.head);
            json::Node {
                name: Some(bone.name.to_string()),
                translation: Some(sub(bone.head, parent_head)),
                ..Default::default()
            }
        })
        .collect();
    let mut roots = Vec::new();
    for (i, bone) in bones.iter().enumerate() {
        let child = json::Index::new(i as u32);
        match bone.parent.map(usize::from) {
            Some(p) if p < i => nodes[p].children.get_or_insert_with(Vec::new).push(child),
            Some(p) => anyhow::bail!("bone {} has parent {p}, not an earlier bone", bone.name),
            None => roots.push(child),
        }
    }
    nodes.push(json::Node {
        name: Some("armature".into()),
        children: Some(roots),
        ..Default::default()
    });
    nodes.push(json::Node {
        name: Some(view.name().to_string()),
        mesh: Some(json::Index::new(0)),
        skin: Some(json::Index::new(0)),
        ..Default::default()
    });

    let mut skin_joints: Vec<json::Index<json::Node>> =
        (0..n).map(|i| json::Index::new(i as u32)).collect();
    let mut ibm: Vec<[f32; 16]> = bones
        .iter()
        .map(|bone| translation_matrix(bone.head.map(|c| -c)))
        .collect();
    if geometry.uses_armature {
        skin_joints.push(armature);
        ibm.push(translation_matrix([0.0; 3]));
    }
    let ibm = b.floats(
        bytemuck_f32(ibm.iter().flatten()),
        ibm.len(),
        json::accessor::Type::Mat4,
        None,
    );

    let frames = targets.len();
    let times: Vec<f32> = (0..frames).map(|f| f as f32 / clip.fps).collect();
    let input = b.floats(
        bytemuck_f32(&times),
        frames,
        json::accessor::Type::Scalar,
        None,
    );
    b.set_min_max(input, vec![times[0]], vec![times[frames - 1]]);
    let mut channels = Vec::with_capacity(n);
    let mut samplers = Vec::with_capacity(n);
    for (i, track) in rotations.iter().enumerate() {
        let output = b.floats(
            bytemuck_f32(track.iter().flatten()),
            frames,
            json::accessor::Type::Vec4,
            None,
        );
        samplers.push(json::animation::Sampler {
            input,
            output,
            interpolation: Valid(json::animation::Interpolation::Linear),
            extensions: None,
            extras: Default::default(),
        });
        channels.push(json::animation::Channel {
            sampler: json::Index::new(i as u32),
            target: json::animation::Target {
                node: json::Index::new(i as u32),
                path: Valid(json::animation::Property::Rotation),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        });
    }
    let joint_count = skin_joints.len();

    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("stgt host-tools {}", env!("CARGO_PKG_VERSION"))),
            version: "2.0".into(),
            copyright: None,
            extensions: None,
            extras: Default::default(),
            min_version: None,
        },
        scene: Some(json::Index::new(0)),
        scenes: vec![json::Scene {
            name: Some("signer".into()),
            nodes: vec![armature, mesh_node],
            extensions: None,
            extras: Default::default(),
        }],
        nodes,
        meshes: vec![json::Mesh {
            name: Some(view.name().to_string()),
            primitives: vec![json::mesh::Primitive {
                attributes,
                indices: Some(indices),
                material: Some(json::Index::new(0)),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
                extensions: None,
                extras: Default::default(),
            }],
            weights: None,
            extensions: None,
            extras: Default::default(),
        }],
        materials: vec![json::Material {
            name: Some("avatar".into()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(base),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.8),
                ..Default::default()
            },
            ..Default::default()
        }],
        skins: vec![json::Skin {
            name: Some("avatar bones".into()),
            joints: skin_joints,
            inverse_bind_matrices: Some(ibm),
            skeleton: Some(armature),
            extensions: None,
            extras: Default::default(),
        }],
        animations: vec![json::Animation {
            name: Some("signing".into()),
            channels,
            samplers,
            extensions: None,
            extras: Default::default(),
        }],
        ..Default::default()
    };
    let bin = b.finish(&mut root);
    let text = json::serialize::to_vec(&root).context("serialising the glTF JSON")?;
    let info = Exported {
        vertices: geometry.positions.len(),
        triangles: geometry.indices.len(),
        joints: joint_count,
        keyframes: frames,
        bytes: 0,
    };
    Ok((glb(&text, &bin)?, info))
}

/// The LOD's vertices, renumbered in first-use order, with glTF's attribute conventions.
struct Geometry {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    colors: Option<Vec<[f32; 3]>>,
    joints: Vec<[u8; 4]>,
    weights: Vec<[f32; 4]>,
    indices: Vec<[u16; 3]>,
    uses_armature: bool,
}

impl Geometry {
    fn new(mesh: &scene::SkinnedMesh, tris: &[[u16; 3]], bones: usize) -> Result<Geometry> {
        let vertices = mesh.rest.len();
        let mut new_index = vec![u16::MAX; vertices];
        let mut used = Vec::new();
        let mut indices = Vec::with_capacity(tris.len());
        for t in tris {
            let mut out = [0u16; 3];
            for (o, &v) in out.iter_mut().zip(t) {
                let slot = new_index.get_mut(usize::from(v)).with_context(|| {
                    format!("triangle index {v} outside the avatar's {vertices} vertices")
                })?;
                if *slot == u16::MAX {
                    *slot = used.len() as u16;
                    used.push(usize::from(v));
                }
                *o = *slot;
            }
            indices.push(out);
        }
        let armature =
            u8::try_from(bones).context("more than 255 bones: no room for the armature joint")?;
        let mut uses_armature = false;
        let (mut joints, mut weights) = (Vec::new(), Vec::new());
        for &v in &used {
            let (j, w) = influences(mesh.bones[v], mesh.weights[v], bones)
                .with_context(|| format!("vertex {v}"))?;
            match w {
                Some(w) => {
                    joints.push(j);
                    weights.push(w);
                }
                None => {
                    uses_armature = true;
                    joints.push([armature, 0, 0, 0]);
                    weights.push([1.0, 0.0, 0.0, 0.0]);
                }
            }
        }
        Ok(Geometry {
            positions: used.iter().map(|&v| mesh.rest[v]).collect(),
            normals: used
                .iter()
                .map(|&v| {
                    let [x, y, z] = mesh.normals[v];
                    let l = (x * x + y * y + z * z).sqrt();
                    if l.is_finite() && l > 1e-6 {
                        [x / l, y / l, z / l]
                    } else {
                        [0.0, 0.0, 1.0]
                    }
                })
                .collect(),
            colors: (!mesh.colors.is_empty())
                .then(|| used.iter().map(|&v| mesh.colors[v].map(linear)).collect()),
            joints,
            weights,
            indices,
            uses_armature,
        })
    }
}

/// One vertex's influences as glTF wants them: a joint appears once with its summed weight, the
/// weights are divided by their sum (as `stgt_core::skin` does), unused slots are joint 0 with
/// weight 0; `None` weights when all are zero.
fn influences(
    bones: [u8; 4],
    weights: [u8; 4],
    count: usize,
) -> Result<([u8; 4], Option<[f32; 4]>)> {
    let mut j = [0u8; 4];
    let mut w = [0u32; 4];
    let mut k = 0;
    for (&b, &x) in bones.iter().zip(&weights) {
        if x == 0 {
            continue;
        }
        anyhow::ensure!(usize::from(b) < count, "bone {b} of {count}");
        match j[..k].iter().position(|&e| e == b) {
            Some(p) => w[p] += u32::from(x),
            None => {
                j[k] = b;
                w[k] = u32::from(x);
                k += 1;
            }
        }
    }
    let sum: u32 = w.iter().sum();
    if sum == 0 {
        return Ok((j, None));
    }
    Ok((j, Some(w.map(|x| x as f32 / sum as f32))))
}

/// Accessors over one growing binary chunk, each in a 4-byte-aligned buffer view of its own.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<json::buffer::View>,
    accessors: Vec<json::Accessor>,
}

impl Builder {
    fn view(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        });
        json::Index::new(self.views.len() as u32 - 1)
    }

    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        count: usize,
        component: json::accessor::ComponentType,
        type_: json::accessor::Type,
        normalized: bool,
    ) -> json::Index<json::Accessor> {
        self.accessors.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min: None,
            max: None,
            name: None,
            normalized,
            sparse: None,
        });
        json::Index::new(self.accessors.len() as u32 - 1)
    }

    fn floats(
        &mut self,
        bytes: Vec<u8>,
        count: usize,
        type_: json::accessor::Type,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let v = self.view(&bytes, target);
        self.accessor(v, count, json::accessor::ComponentType::F32, type_, false)
    }

    fn vec3(
        &mut self,
        data: &[[f32; 3]],
        bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let a = self.floats(
            bytemuck_f32(data.iter().flatten()),
            data.len(),
            json::accessor::Type::Vec3,
            target,
        );
        if bounds {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in data {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            self.set_min_max(a, lo.to_vec(), hi.to_vec());
        }
        a
    }

    fn joints(&mut self, data: &[[u8; 4]]) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = data.iter().flatten().copied().collect();
        let v = self.view(&bytes, Some(json::buffer::Target::ArrayBuffer));
        self.accessor(
            v,
            data.len(),
            json::accessor::ComponentType::U8,
            json::accessor::Type::Vec4,
            false,
        )
    }

    fn indices(&mut self, tris: &[[u16; 3]]) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = tris
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let v = self.view(&bytes, Some(json::buffer::Target::ElementArrayBuffer));
        self.accessor(
            v,
            3 * tris.len(),
            json::accessor::ComponentType::U16,
            json::accessor::Type::Scalar,
            false,
        )
    }

    fn set_min_max(&mut self, a: json::Index<json::Accessor>, lo: Vec<f32>, hi: Vec<f32>) {
        let acc = &mut self.accessors[a.value()];
        acc.min = Some(json::Value::from(lo));
        acc.max = Some(json::Value::from(hi));
    }

    /// Moves the views and accessors into `root` and returns the padded binary chunk.
    fn finish(mut self, root: &mut json::Root) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        root.buffers = vec![json::Buffer {
            byte_length: USize64::from(self.bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        }];
        root.buffer_views = self.views;
        root.accessors = self.accessors;
        self.bin
    }
}

/// The GLB container (glTF 2.0 §4.4): a 12-byte header, the JSON chunk padded with spaces, the
/// binary chunk (already 4-byte aligned).
fn glb(json: &[u8], bin: &[u8]) -> Result<Vec<u8>> {
    let pad = (4 - json.len() % 4) % 4;
    let json_len = json.len() + pad;
    let total = 12 + 8 + json_len + 8 + bin.len();
    let total32 = u32::try_from(total).context("the glTF is over 4 GiB")?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.extend(std::iter::repeat_n(b' ', pad));
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    Ok(out)
}

fn bytemuck_f32<'a>(xs: impl IntoIterator<Item = &'a f32>) -> Vec<u8> {
    xs.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// An sRGB byte as a linear intensity (IEC 61966-2-1).
fn linear(c: u8) -> f32 {
    let s = f32::from(c) / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

fn unit(q: [f32; 4]) -> [f32; 4] {
    let n = dot4(&q, &q).sqrt();
    if n.is_finite() && n > 0.0 {
        q.map(|c| c / n)
    } else {
        [0.0, 0.0, 0.0, 1.0]
    }
}

fn dot4(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Column-major 4×4 translation.
fn translation_matrix(t: [f32; 3]) -> [f32; 16] {
    [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, t[0], t[1], t[2], 1.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// Posed joint anchors from the file agree with `stgt_core::ik::joint_positions` this closely,
    /// metres: both are f32 products along the same chains (up to ~10 bones from the root).
    const JOINT_TOL: f32 = 1e-5;
    /// Rest joint anchors and bone heads from the file's node translations, metres.
    const BIND_TOL: f32 = 1e-5;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// Where the tests leave their exports, so CI can run the glTF-Validator over every one.
    fn out_dir() -> PathBuf {
        let d = root().join("target/gltf-test");
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    type M4 = [[f32; 4]; 4];

    fn mul(a: &M4, b: &M4) -> M4 {
        let mut c = [[0.0; 4]; 4];
        for (j, col) in c.iter_mut().enumerate() {
            for (i, x) in col.iter_mut().enumerate() {
                *x = (0..4).map(|k| a[k][i] * b[j][k]).sum();
            }
        }
        c
    }

    fn apply(m: &M4, p: [f32; 3]) -> [f32; 3] {
        std::array::from_fn(|i| m[0][i] * p[0] + m[1][i] * p[1] + m[2][i] * p[2] + m[3][i])
    }

    /// World matrices of every node, with `rotation(node)` overriding a node's rotation.
    fn worlds(doc: &gltf::Document, rotation: &dyn Fn(usize) -> Option<[f32; 4]>) -> Vec<M4> {
        fn walk(
            n: gltf::Node<'_>,
            parent: &M4,
            rotation: &dyn Fn(usize) -> Option<[f32; 4]>,
            out: &mut [M4],
        ) {
            let (t, r, s) = n.transform().decomposed();
            let local = gltf::scene::Transform::Decomposed {
                translation: t,
                rotation: rotation(n.index()).unwrap_or(r),
                scale: s,
            }
            .matrix();
            let w = mul(parent, &local);
            out[n.index()] = w;
            for c in n.children() {
                walk(c, &w, rotation, out);
            }
        }
        let mut out = vec![[[0.0; 4]; 4]; doc.nodes().count()];
        let id = gltf::scene::Transform::Decomposed {
            translation: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
            scale: [1.0; 3],
        }
        .matrix();
        for n in doc.default_scene().unwrap().nodes() {
            walk(n, &id, rotation, &mut out);
        }
        out
    }

    fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn export_reads_back_with_the_device_ik_poses() {
        let bytes = std::fs::read(root().join("assets/avatar.stga")).unwrap();
        let view = AvatarView::parse(&bytes).unwrap();
        let clip = Clip::read(
            &root().join("tests/fixtures/lexicon/gsg/fs-sts86d87f59bbff3a98936e97b0f0f78a4c.pose"),
        )
        .unwrap();
        let lod = view.lod_count() - 1;
        let path = out_dir().join(format!("gsg_b_lod{lod}.glb"));
        let e = write(&path, &view, &clip, lod, Lift::Auto).unwrap();
        assert!(!path.with_extension("glb.partial").exists());
        let file = std::fs::read(&path).unwrap();
        assert_eq!(e.bytes, file.len());
        let g = gltf::Gltf::from_slice(&file).unwrap();
        let blob = g.blob.as_deref().unwrap();
        let bones = view.bones();
        let n = bones.len();

        // Counts: a node per bone, the armature and the mesh node; a joint per bone (and the
        // armature when used); one channel per bone, one key per frame.
        assert_eq!(g.nodes().count(), n + 2);
        let skin = g.skins().next().unwrap();
        let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
        assert_eq!(joints.len(), e.joints);
        assert!(joints.len() == n || joints.len() == n + 1);
        assert!(joints[..n].iter().enumerate().all(|(i, &j)| i == j));
        let anim = g.animations().next().unwrap();
        assert_eq!(anim.channels().count(), n);
        assert_eq!(e.keyframes, clip.frames.len());
        let prim = g.meshes().next().unwrap().primitives().next().unwrap();
        let reader = prim.reader(|_| Some(blob));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(positions.len(), e.vertices);
        let indices = reader.read_indices().unwrap().into_u32().count();
        let level = view.level(lod).unwrap();
        assert_eq!(indices, 3 * level.triangle_count());
        assert!(
            e.vertices < view.full().vertex_count(),
            "a lower LOD keeps fewer vertices"
        );
        let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
        assert!(
            weights
                .iter()
                .all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-5)
        );
        assert!(reader.read_colors(0).is_some() == level.colors().is_some());

        // Bind pose: every bone node sits at its rest head, and world × inverse bind is identity.
        let ibm: Vec<M4> = skin
            .reader(|_| Some(blob))
            .read_inverse_bind_matrices()
            .unwrap()
            .collect();
        let rest = worlds(&g.document, &|_| None);
        for (i, b) in bones.iter().enumerate() {
            assert!(
                close(apply(&rest[i], [0.0; 3]), b.head, BIND_TOL),
                "{}",
                b.name
            );
            let m = mul(&rest[i], &ibm[i]);
            let p = [0.3, -0.2, 0.1];
            assert!(close(apply(&m, p), p, BIND_TOL), "{}", b.name);
        }

        // First frame: the file's keys posed through glTF's node hierarchy give the joint
        // anchors the device's IK and FK give.
        let mut first = vec![None; n];
        let mut times = 0;
        for c in anim.channels() {
            assert_eq!(c.target().property(), gltf::animation::Property::Rotation);
            let r = c.reader(|_| Some(blob));
            times = r.read_inputs().unwrap().count();
            if let Some(gltf::animation::util::ReadOutputs::Rotations(q)) = r.read_outputs() {
                first[c.target().node().index()] = q.into_f32().next();
            }
        }
        assert_eq!(times, clip.frames.len());
        let posed = worlds(&g.document, &|i| first.get(i).copied().flatten());
        let (targets, _) = lift_clip(&view, &clip.frames, Lift::Auto);
        let mut poser = Poser::new(&view);
        poser.pose(&targets[0], &mut Vec::new()).unwrap();
        let device = poser.joints().unwrap();
        let mut worst = 0.0f32;
        for (j, a) in view.joints().iter().enumerate() {
            let Some(k) = a.bone.map(usize::from) else {
                continue;
            };
            let p = apply(&mul(&posed[k], &ibm[k]), a.rest);
            for (x, y) in p.iter().zip(&device[j]) {
                worst = worst.max((x - y).abs());
            }
            let r = apply(&mul(&rest[k], &ibm[k]), a.rest);
            assert!(close(r, a.rest, BIND_TOL), "joint {j} at bind");
        }
        eprintln!("first frame: worst joint anchor difference {worst:e} m");
        assert!(worst <= JOINT_TOL, "{worst}");
    }

    #[test]
    fn unweighted_vertices_bind_to_the_armature_and_unused_ones_are_dropped() {
        let mesh = scene::SkinnedMesh {
            rest: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0; 3]],
            normals: vec![[0.0, 0.0, 2.0]; 4],
            bones: vec![[1, 0, 0, 0]; 4],
            weights: vec![[255, 0, 0, 0], [0; 4], [100, 0, 0, 0], [255, 0, 0, 0]],
            triangles: vec![[2, 1, 0]],
            colors: Vec::new(),
        };
        let g = Geometry::new(&mesh, &mesh.triangles, 2).unwrap();
        // Vertex 3 is in no triangle; the others are renumbered in first-use order.
        assert_eq!(g.positions, [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0; 3]]);
        assert_eq!(g.indices, [[0, 1, 2]]);
        assert!(g.uses_armature);
        assert_eq!(g.joints[1], [2, 0, 0, 0]);
        assert_eq!(g.weights[0], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(g.normals[0], [0.0, 0.0, 1.0]);
        assert!(g.colors.is_none());
        let bad = scene::SkinnedMesh {
            triangles: vec![[0, 1, 9]],
            ..mesh
        };
        assert!(Geometry::new(&bad, &bad.triangles, 2).is_err());
    }

    #[test]
    fn influences_merge_duplicates_and_normalise() {
        let (j, w) = influences([3, 3, 1, 0], [100, 100, 55, 0], 4).unwrap();
        assert_eq!(j, [3, 1, 0, 0]);
        let w = w.unwrap();
        assert!((w[0] - 200.0 / 255.0).abs() < 1e-6 && w[3] == 0.0);
        assert!(influences([0; 4], [0; 4], 4).unwrap().1.is_none());
        assert!(influences([9, 0, 0, 0], [255, 0, 0, 0], 4).is_err());
    }
}
