//! Mapping recorded layouts onto the 50 joints of `stgt_core::graph`.
//!
//! Supported sources, recognised by component names:
//! - MediaPipe Holistic as pose-format writes it: `POSE_LANDMARKS` (all 33 points, or the reduced
//!   8-point upper body), `LEFT_HAND_LANDMARKS`, `RIGHT_HAND_LANDMARKS`; face and world components
//!   are ignored. MediaPipe has no neck: it is the mid-point of the shoulders, observed only where
//!   both are. The reduced layout has no nose either (its face subset lacks the nose-tip mesh
//!   points), so the nose is marked missing there.
//! - OpenPose BODY_25 + hands (`pose_keypoints_2d`, `hand_left_keypoints_2d`,
//!   `hand_right_keypoints_2d`): the layout Progressive Transformers took its joints from.
//!
//! Hands are copied by index: both tools store 21 points in the same order (wrist, thumb ×4, then
//! index, middle, ring, pinky ×4). 2D inputs get z = 0. Coordinates are copied unchanged (pixels for
//! both tools); normalisation is the data builder's job.
//!
//! Left/right: MediaPipe's `LEFT_*` body landmarks and `LEFT_HAND_LANDMARKS` are the signer's own left,
//! as OpenPose's `L*` are. Measured on a real clip (`tests/tests/pose_convert.rs`,
//! `left_hand_landmarks_are_the_signers_left_hand`): the left hand's wrist
//! lies within a few pixels of the body's left wrist and far from the right one in every frame.

use super::format::{Component, Header, Pose};
use anyhow::{Context, Result, bail, ensure};
use stgt_core::graph::{
    GraphKind, HAND_POINTS, JOINT_NAMES, JOINTS, L_ELBOW, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE,
    R_ELBOW, R_HAND, R_SHOULDER, R_WRIST, edges_of,
};

/// Name of the single component of converted files.
pub const COMPONENT: &str = "STGT_50";

/// Where one of our joints comes from, as point indices into the source's concatenated points.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    Point(usize),
    Mid(usize, usize),
    Missing,
}

/// A resolved mapping from one source header to the 50 joints.
#[derive(Debug, Clone)]
pub struct Mapping {
    /// Human-readable name of the recognised layout.
    pub layout: &'static str,
    sources: [Source; JOINTS],
}

/// Edges drawn as limbs in converted files: the graph's connectivity and motion edges (C&M of
/// `stgt_core::graph`, paper eq. 1), so a viewer shows exactly the skeleton the model uses.
pub fn limbs() -> Vec<(u16, u16)> {
    edges_of(GraphKind::CM)
        .iter()
        .map(|&(a, b)| (u16::from(a), u16::from(b)))
        .collect()
}

/// Per-point colours: body grey, signer's left hand red, right hand blue (pose-format's visualiser
/// colours points by index).
fn colors() -> Vec<[u16; 3]> {
    (0..JOINTS)
        .map(|j| {
            if (L_HAND..L_HAND + HAND_POINTS).contains(&j) {
                [220, 50, 50]
            } else if (R_HAND..R_HAND + HAND_POINTS).contains(&j) {
                [50, 90, 220]
            } else {
                [200, 200, 200]
            }
        })
        .collect()
}

/// The header of every 50-joint file we write.
pub fn header_50(width: u16, height: u16, depth: u16) -> Header {
    Header {
        version: super::format::WRITE_VERSION,
        width,
        height,
        depth,
        components: vec![Component {
            name: COMPONENT.into(),
            format: "XYZC".into(),
            points: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            limbs: limbs(),
            colors: colors(),
        }],
    }
}

fn point_in(header: &Header, component: &str, name: &str) -> Option<usize> {
    let (off, c) = header.component_offset(component)?;
    c.points.iter().position(|p| p == name).map(|i| off + i)
}

fn hand(header: &Header, component: &str) -> Result<usize> {
    let (off, c) = header
        .component_offset(component)
        .with_context(|| format!("layout has no {component} component"))?;
    ensure!(
        c.points.len() == HAND_POINTS,
        "{component} has {} points, expected {HAND_POINTS}",
        c.points.len()
    );
    Ok(off)
}

impl Mapping {
    /// Recognise the layout of `header`.
    pub fn for_header(header: &Header) -> Result<Mapping> {
        let mut s = [Source::Missing; JOINTS];
        let layout;
        let need = |c: &str, p: &str| {
            point_in(header, c, p).with_context(|| format!("{c} has no point {p}"))
        };
        if header.component_offset("POSE_LANDMARKS").is_some() {
            let c = "POSE_LANDMARKS";
            let (ls, rs) = (need(c, "LEFT_SHOULDER")?, need(c, "RIGHT_SHOULDER")?);
            s[NOSE] = point_in(header, c, "NOSE").map_or(Source::Missing, Source::Point);
            s[NECK] = Source::Mid(ls, rs);
            s[R_SHOULDER] = Source::Point(rs);
            s[R_ELBOW] = Source::Point(need(c, "RIGHT_ELBOW")?);
            s[R_WRIST] = Source::Point(need(c, "RIGHT_WRIST")?);
            s[L_SHOULDER] = Source::Point(ls);
            s[L_ELBOW] = Source::Point(need(c, "LEFT_ELBOW")?);
            s[L_WRIST] = Source::Point(need(c, "LEFT_WRIST")?);
            let (lh, rh) = (
                hand(header, "LEFT_HAND_LANDMARKS")?,
                hand(header, "RIGHT_HAND_LANDMARKS")?,
            );
            for k in 0..HAND_POINTS {
                s[L_HAND + k] = Source::Point(lh + k);
                s[R_HAND + k] = Source::Point(rh + k);
            }
            layout = if header.total_points() == 586 {
                "MediaPipe Holistic (586 points)"
            } else {
                "MediaPipe Holistic (reduced)"
            };
        } else if header.component_offset("pose_keypoints_2d").is_some() {
            let c = "pose_keypoints_2d";
            s[NOSE] = Source::Point(need(c, "Nose")?);
            s[NECK] = Source::Point(need(c, "Neck")?);
            s[R_SHOULDER] = Source::Point(need(c, "RShoulder")?);
            s[R_ELBOW] = Source::Point(need(c, "RElbow")?);
            s[R_WRIST] = Source::Point(need(c, "RWrist")?);
            s[L_SHOULDER] = Source::Point(need(c, "LShoulder")?);
            s[L_ELBOW] = Source::Point(need(c, "LElbow")?);
            s[L_WRIST] = Source::Point(need(c, "LWrist")?);
            let (lh, rh) = (
                hand(header, "hand_left_keypoints_2d")?,
                hand(header, "hand_right_keypoints_2d")?,
            );
            for k in 0..HAND_POINTS {
                s[L_HAND + k] = Source::Point(lh + k);
                s[R_HAND + k] = Source::Point(rh + k);
            }
            layout = "OpenPose BODY_25 + hands";
        } else {
            let names: Vec<&str> = header.components.iter().map(|c| c.name.as_str()).collect();
            bail!(
                "no upper body to map to 50 joints: components {names:?} (expected MediaPipe \
                 POSE_LANDMARKS + hands or OpenPose pose_keypoints_2d + hands)"
            );
        }
        Ok(Mapping { layout, sources: s })
    }

    /// Joint positions and confidences of one frame and person.
    pub fn frame(
        &self,
        pose: &Pose,
        frame: usize,
        person: usize,
    ) -> ([[f32; 3]; JOINTS], [f32; JOINTS]) {
        let dims = pose.dims().min(3);
        let get = |i: usize| {
            let mut xyz = [0.0f32; 3];
            xyz[..dims].copy_from_slice(&pose.point(frame, person, i)[..dims]);
            (xyz, pose.conf(frame, person, i))
        };
        let mut xyz = [[0.0; 3]; JOINTS];
        let mut conf = [0.0; JOINTS];
        for (j, src) in self.sources.iter().enumerate() {
            (xyz[j], conf[j]) = match *src {
                Source::Point(i) => get(i),
                Source::Mid(a, b) => {
                    let ((pa, ca), (pb, cb)) = (get(a), get(b));
                    if ca > 0.0 && cb > 0.0 {
                        let m = [0, 1, 2].map(|k| 0.5 * (pa[k] + pb[k]));
                        (m, ca.min(cb))
                    } else {
                        ([0.0; 3], 0.0)
                    }
                }
                Source::Missing => ([0.0; 3], 0.0),
            };
        }
        (xyz, conf)
    }
}

/// Map a whole recording to the 50-joint layout (every person, every frame).
pub fn convert(pose: &Pose) -> Result<Pose> {
    let m = Mapping::for_header(&pose.header)?;
    let mut data = Vec::with_capacity(pose.frames * pose.people * JOINTS * 3);
    let mut confidence = Vec::with_capacity(pose.frames * pose.people * JOINTS);
    for f in 0..pose.frames {
        for p in 0..pose.people {
            let (xyz, conf) = m.frame(pose, f, p);
            data.extend(xyz.iter().flatten());
            confidence.extend_from_slice(&conf);
        }
    }
    let h = &pose.header;
    Ok(Pose {
        header: header_50(h.width, h.height, h.depth),
        fps: pose.fps,
        frames: pose.frames,
        people: pose.people,
        data,
        confidence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limbs_are_the_graphs_c_and_m_edges_and_reach_every_joint() {
        let l = limbs();
        assert_eq!(l.len(), edges_of(GraphKind::CM).len());
        let mut touched = [false; JOINTS];
        for &(a, b) in &l {
            touched[usize::from(a)] = true;
            touched[usize::from(b)] = true;
        }
        assert!(touched.iter().all(|&t| t));
    }
}
