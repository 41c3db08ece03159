//! A procedurally generated skinned arm for tests and for tuning the skin/raster loop before a real
//! avatar exists: a capped-off cylinder along +x with three bones, linear weight ramps across each
//! joint, CCW-outward triangles. Never reported as the avatar's figures.

use stgt_core::skin::{Mat3x4, rigid};

use super::scene::SkinnedMesh;

/// Bones of the arm, each `LENGTH / BONES` long, parent `k − 1`.
pub const BONES: usize = 3;
/// Arm length (world units).
pub const LENGTH: f32 = 0.6;
/// Arm radius.
pub const RADIUS: f32 = 0.05;
/// Half-width of the weight ramp across each joint.
const RAMP: f32 = 0.05;

/// Rest head of bone `k`.
pub fn head(k: usize) -> [f32; 3] {
    [k as f32 * LENGTH / BONES as f32, 0.0, 0.0]
}

/// A cylinder of `rings × segments` vertices (open ends), with exact outward rest normals.
pub fn arm(rings: usize, segments: usize) -> SkinnedMesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut mesh = SkinnedMesh::default();
    let seg_len = LENGTH / BONES as f32;
    for j in 0..rings {
        let x = LENGTH * j as f32 / (rings - 1) as f32;
        // Weights: bone k = floor(x / seg_len), ramped linearly into the neighbour within RAMP.
        let k = ((x / seg_len) as usize).min(BONES - 1);
        let next_joint = (k + 1) as f32 * seg_len;
        let prev_joint = k as f32 * seg_len;
        let (other, t) = if k + 1 < BONES && x > next_joint - RAMP {
            (k + 1, 0.5 * (x - (next_joint - RAMP)) / RAMP)
        } else if k > 0 && x < prev_joint + RAMP {
            (k - 1, 0.5 * ((prev_joint + RAMP) - x) / RAMP)
        } else {
            (k, 0.0)
        };
        let wo = (255.0 * t).round() as u8;
        for i in 0..segments {
            let a = std::f32::consts::TAU * i as f32 / segments as f32;
            let (s, c) = a.sin_cos();
            mesh.rest.push([x, RADIUS * c, RADIUS * s]);
            mesh.normals.push([0.0, c, s]);
            mesh.bones.push([k as u8, other as u8, 0, 0]);
            mesh.weights.push([255 - wo, wo, 0, 0]);
        }
    }
    let id = |j: usize, i: usize| (j * segments + i % segments) as u16;
    let mut tris = Vec::new();
    for j in 0..rings - 1 {
        for i in 0..segments {
            tris.push([id(j, i), id(j, i + 1), id(j + 1, i)]);
            tris.push([id(j, i + 1), id(j + 1, i + 1), id(j + 1, i)]);
        }
    }
    mesh.triangles = tris;
    mesh
}

/// Skinning matrices for local bends of `angles[k]` radians about z at each joint, and the posed
/// heads (bone 0's head stays at the origin).
pub fn pose(angles: [f32; BONES]) -> ([Mat3x4; BONES], [[f32; 3]; BONES]) {
    let mut m = [stgt_core::skin::IDENTITY; BONES];
    let mut heads = [[0.0f32; 3]; BONES];
    let mut global = 0.0f32;
    let mut posed_head = [0.0f32; 3];
    for k in 0..BONES {
        if k > 0 {
            // Rotations about z compose by adding angles; the parent's global angle turns its segment.
            let d = LENGTH / BONES as f32;
            posed_head = [
                posed_head[0] + d * global.cos(),
                posed_head[1] + d * global.sin(),
                0.0,
            ];
        }
        global += angles[k];
        let (s, c) = (0.5 * global).sin_cos();
        m[k] = rigid([0.0, 0.0, s, c], head(k), posed_head);
        heads[k] = posed_head;
    }
    (m, heads)
}
