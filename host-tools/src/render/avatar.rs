//! The avatar on the host: an avatar file turned into a [`SkinnedMesh`] (what the glTF export
//! writes), and a [`Poser`] over core's pose stage (`stgt_core::avatar::Poser`: IK, forward
//! kinematics, skinning matrices) for callers that want the bones without drawing.

use anyhow::{Context, Result};
use stgt_core::graph::JOINTS;
use stgt_core::math::Quat;
use stgt_core::skin::Mat3x4;
use stgt_weights::avatar::AvatarView;

use super::scene::SkinnedMesh;

/// Host copy of level of detail `lod` of the avatar (each level has its own vertices):
/// dequantised positions, rest normals (from the file, else area-weighted from the level's
/// triangles), influences, colours and triangles.
pub fn mesh_from_avatar(view: &AvatarView<'_>, lod: usize) -> Result<SkinnedMesh> {
    let level = view.level(lod).with_context(|| {
        format!(
            "level of detail {lod} requested, the avatar has {}",
            view.lod_count()
        )
    })?;
    let rest: Vec<[f32; 3]> = level.positions().collect();
    let triangles: Vec<[u16; 3]> = level.triangles().collect();
    let normals = match level.normals() {
        Some(n) => n.collect(),
        None => {
            let mut n = vec![[0.0; 3]; rest.len()];
            stgt_core::raster::vertex_normals(&rest, &triangles[..], &mut n)
                .context("deriving avatar normals")?;
            n
        }
    };
    let (bones, weights) = level.skin().unzip();
    Ok(SkinnedMesh {
        rest,
        normals,
        bones,
        weights,
        triangles,
        colors: level.colors().map(<[_]>::to_vec).unwrap_or_default(),
    })
}

/// Core's pose stage for one clip of `view`, from the rest pose.
#[derive(Debug)]
pub struct Poser<'v, 'a> {
    view: &'v AvatarView<'a>,
    poser: Box<stgt_core::avatar::Poser>,
}

impl<'v, 'a> Poser<'v, 'a> {
    /// Starts at the rest pose.
    pub fn new(view: &'v AvatarView<'a>) -> Self {
        Poser {
            view,
            poser: Box::default(),
        }
    }

    /// Solves one frame (avatar axes; NaN joints are missing) and writes one skinning matrix per
    /// bone into `out`.
    pub fn pose(&mut self, joints: &[[f32; 3]; JOINTS], out: &mut Vec<Mat3x4>) -> Result<()> {
        self.poser
            .solve(self.view, joints)
            .context("IK and forward kinematics")?;
        out.clear();
        out.extend_from_slice(self.poser.matrices());
        Ok(())
    }

    /// Each bone's local rotation `[x, y, z, w]` from the last [`Poser::pose`] (what `--gltf`
    /// keys; forward kinematics normalises it).
    pub fn local(&self) -> &[Quat] {
        self.poser.local()
    }

    /// The 50 joints' anchors on the avatar as posed by the last [`Poser::pose`].
    pub fn joints(&self) -> Result<[[f32; 3]; JOINTS]> {
        Ok(*self.poser.anchors())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use stgt_weights::avatar::{AvatarRepr, Bone, Drive, JointAnchor, Level, write};
    use stgt_weights::heapless;

    /// A three-bone arm (root, upper arm driven as a hinge by joints 2 → 3 → 4, forearm swung by
    /// 3 → 4) over a quad strip of eight vertices: every field of the format, every drive kind
    /// but the palm, in 0.6 KB.
    fn tiny_avatar() -> Vec<u8> {
        let pts: [[i16; 3]; 8] = [
            [0, 0, 0],
            [0, 100, 0],
            [300, 0, 0],
            [300, 100, 0],
            [600, 0, 0],
            [600, 100, 0],
            [900, 0, 10],
            [900, 100, 10],
        ];
        let positions: Vec<u8> = pts
            .iter()
            .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
            .collect();
        let normals: Vec<u8> = (0..8).flat_map(|_| [0u8, 0, 127]).collect();
        let quads = |step: u16| -> Vec<u8> {
            (0..3 / step)
                .flat_map(|q| {
                    let a = 2 * q * step;
                    let b = a + 2 * step;
                    [a, b, a + 1, a + 1, b, b + 1]
                })
                .flat_map(|i| i.to_le_bytes())
                .collect()
        };
        let full = quads(1);
        let bone = |name, parent, head: [f32; 3], tail: [f32; 3], drive| Bone {
            name,
            parent,
            head,
            tail,
            orientation: [
                0.0,
                0.0,
                -std::f32::consts::FRAC_1_SQRT_2,
                std::f32::consts::FRAC_1_SQRT_2,
            ],
            drive,
        };
        let mut bones = heapless::Vec::new();
        for b in [
            bone("root", None, [0.0; 3], [0.1, 0.0, 0.0], None),
            bone(
                "upperarm",
                Some(0),
                [0.1, 0.05, 0.0],
                [0.4, 0.05, 0.0],
                Some(Drive::Hinge {
                    from: 2,
                    to: 3,
                    bend: 4,
                }),
            ),
            bone(
                "forearm",
                Some(1),
                [0.4, 0.05, 0.0],
                [0.7, 0.05, 0.0],
                Some(Drive::Swing { from: 3, to: 4 }),
            ),
        ] {
            bones.push(b).unwrap();
        }
        let skin_bones: Vec<u8> = [0u8, 0, 1, 1, 1, 2, 2, 2]
            .iter()
            .flat_map(|&b| [b, if b > 0 { b - 1 } else { 0 }, 0, 0])
            .collect();
        let skin_weights: Vec<u8> = (0..8)
            .flat_map(|v| {
                if v % 2 == 0 {
                    [255, 0, 0, 0]
                } else {
                    [200, 55, 0, 0]
                }
            })
            .collect();
        let mut joints = heapless::Vec::new();
        for j in 0..JOINTS {
            let (bone, rest) = match j {
                2 => (Some(1), [0.1, 0.05, 0.0]),
                3 => (Some(2), [0.4, 0.05, 0.0]),
                4 => (Some(2), [0.7, 0.05, 0.0]),
                _ => (None, [0.0; 3]),
            };
            joints.push(JointAnchor { bone, rest }).unwrap();
        }
        // The lower level: the end quad's vertices 0, 1, 6 and 7 of the full mesh, as its own.
        let keep = [0usize, 1, 6, 7];
        let pick = |bytes: &[u8], per: usize| -> Vec<u8> {
            keep.iter()
                .flat_map(|&v| bytes[v * per..(v + 1) * per].to_vec())
                .collect()
        };
        let low_positions = pick(&positions, 6);
        let low_normals = pick(&normals, 3);
        let low_bones = pick(&skin_bones, 4);
        let low_weights = pick(&skin_weights, 4);
        let low: Vec<u8> = [0u16, 2, 1, 1, 2, 3]
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let mut levels = heapless::Vec::new();
        for level in [
            Level {
                vertex_count: 8,
                positions: &positions,
                normals: Some(&normals),
                triangles: &full,
                skin_bones: &skin_bones,
                skin_weights: &skin_weights,
                colors: None,
            },
            Level {
                vertex_count: 4,
                positions: &low_positions,
                normals: Some(&low_normals),
                triangles: &low,
                skin_bones: &low_bones,
                skin_weights: &low_weights,
                colors: None,
            },
        ] {
            levels.push(level).unwrap();
        }
        write(&AvatarRepr {
            name: "fuzz seed: three-bone arm",
            position_scale: [0.001; 3],
            position_offset: [0.0; 3],
            levels,
            bones,
            joints,
        })
        .unwrap()
    }

    /// The seeds of the `avatar_file` fuzz target are this test's output (rewritten with
    /// `STGT_WRITE_SEEDS=1`, else compared byte for byte), and the tiny avatar poses: bending the
    /// target elbow by 90° turns the forearm's tip vertex a quarter turn about the elbow.
    #[test]
    fn writes_the_avatar_fuzz_seeds() {
        let bytes = tiny_avatar();
        let view = AvatarView::parse(&bytes).unwrap();
        let mut frame = [[f32::NAN; 3]; JOINTS];
        frame[2] = [0.1, 0.05, 0.0];
        frame[3] = [0.4, 0.05, 0.0];
        frame[4] = [0.4, 0.35, 0.0];
        let mut poser = Poser::new(&view);
        let mut m = Vec::new();
        poser.pose(&frame, &mut m).unwrap();
        let mesh = mesh_from_avatar(&view, 0).unwrap();
        let mut work = super::super::scene::Work::new(mesh.rest.len());
        super::super::scene::skin(&mesh.view().unwrap(), &m, &mut work).unwrap();
        let tip = work.posed[6];
        // Rest (0.9, 0.0): 0.5 along the forearm from its head (0.4, 0.05) and 0.05 below it; a
        // quarter turn about z puts it 0.05 right of and 0.5 above the head.
        assert!(
            (tip[0] - 0.45).abs() < 1e-3 && (tip[1] - 0.55).abs() < 1e-3,
            "{tip:?}"
        );

        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/avatar_file");
        let truncated = &bytes[..bytes.len() - 1];
        for (name, seed) in [("tiny.stga", &bytes[..]), ("truncated.stga", truncated)] {
            let p = dir.join(name);
            if std::env::var_os("STGT_WRITE_SEEDS").is_some() {
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(&p, seed).unwrap();
            }
            assert_eq!(std::fs::read(&p).unwrap(), seed, "{} is stale", p.display());
        }
        // Every file there (seeds and saved fuzz crashes) parses or is rejected, and what parses
        // poses without a panic.
        for entry in std::fs::read_dir(&dir).unwrap() {
            let bytes = std::fs::read(entry.unwrap().path()).unwrap();
            if let Ok(view) = AvatarView::parse(&bytes) {
                let mut m = Vec::new();
                Poser::new(&view).pose(&frame, &mut m).unwrap();
                let mesh = mesh_from_avatar(&view, 0).unwrap();
                let mut work = super::super::scene::Work::new(mesh.rest.len());
                super::super::scene::skin(&mesh.view().unwrap(), &m, &mut work).unwrap();
            }
        }
    }
}
