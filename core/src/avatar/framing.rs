//! The framing stage: an orthographic camera fitted to the posed upper body, over one frame or a
//! whole clip.

use stgt_weights::avatar::{AvatarView, POSITION_BYTES};

use crate::graph::{JOINTS, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE, R_SHOULDER, R_WRIST};
use crate::math::Vec3;
use crate::raster::{Bounds, Camera};

/// The bone whose head is the chest line of [`Framing::chest_line`].
const CHEST_BONE: &str = "spine_03";

/// Whether joint `j` is one the upper-body framing keeps in view: the head (nose), neck,
/// shoulders, wrists and every hand point. Elbows are left out, so a clip with the arms low still
/// shows the hands large.
pub fn framed(j: usize) -> bool {
    is_body(j) || is_hand(j)
}

fn is_body(j: usize) -> bool {
    [NOSE, NECK, R_SHOULDER, L_SHOULDER].contains(&j)
}

fn is_hand(j: usize) -> bool {
    j >= L_HAND || [R_WRIST, L_WRIST].contains(&j)
}

/// How the camera frames the signer. The [`framed`] joints are always kept in view, and the frame
/// reaches up from the nose to the crown (the top of the rest mesh, as the nose anchor is
/// mid-face); depth spans the posed mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Framing {
    /// Margin, a fraction of each side.
    pub margin: f32,
    /// Hands count only while at or above the chest line (the head of the rig's `spine_03`, below
    /// the breastbone's middle), and the frame reaches down to that line: a lowered arm does not
    /// pull the frame down to the knees. Without that bone in the rig, every hand point counts.
    pub chest_line: bool,
    /// The frame is widened to be symmetric about the (first) nose, so the signer stands in the
    /// middle of the image.
    pub centred: bool,
}

impl Framing {
    /// The device framing of one frame (the firmware builds): every framed joint, a 6 % margin.
    pub const DEVICE: Framing = Framing {
        margin: 0.06,
        chest_line: false,
        centred: false,
    };

    /// The framing of a clip as `host-tools render` and `sign` show it: crown to chest, centred on
    /// the face, a 4 % margin, so the hands are large (the signing hand spans about 47 px at
    /// 320×240).
    pub const CLIP: Framing = Framing {
        margin: 0.04,
        chest_line: true,
        centred: true,
    };
}

/// What framing needs from the avatar, resolved once at start-up (no scan of the mesh and no
/// bone name compared per frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmarks {
    /// Top of the rest mesh (largest y), where the head ends; −∞ for a mesh without vertices.
    pub crown: f32,
    /// The head height of the rig's `spine_03`, if it has that bone: the chest line of
    /// [`Framing::chest_line`].
    pub chest: Option<f32>,
}

impl Landmarks {
    /// Reads them from `view`. The crown is found on the quantised y values: dequantisation
    /// `offset + scale · q` is monotonic in `q`, so the extreme `q` gives exactly the largest
    /// dequantised y.
    pub fn of(view: &AvatarView<'_>) -> Landmarks {
        // The full mesh's crown, so every level of detail is framed alike.
        let full = view.full();
        let (mut lo, mut hi) = (None::<i16>, None::<i16>);
        for c in full.repr().positions.chunks_exact(POSITION_BYTES) {
            if let (Some(&a), Some(&b)) = (c.get(2), c.get(3)) {
                let y = i16::from_le_bytes([a, b]);
                lo = Some(lo.map_or(y, |v| v.min(y)));
                hi = Some(hi.map_or(y, |v| v.max(y)));
            }
        }
        let (s, o) = (full.position_scale()[1], full.position_offset()[1]);
        let top = if s >= 0.0 { hi } else { lo };
        Landmarks {
            crown: top.map_or(f32::NEG_INFINITY, |q| o + s * f32::from(q)),
            chest: view
                .bones()
                .iter()
                .find(|b| b.name == CHEST_BONE)
                .map(|b| b.head[1]),
        }
    }
}

/// A camera fit accumulated frame by frame, so nothing per frame is kept: add every posed frame of
/// a clip (or just one), then ask for the [`Camera`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    framing: Framing,
    frame: Bounds,
    depth: Bounds,
    crown: f32,
    chest: Option<f32>,
    nose: Option<Vec3>,
}

impl Fit {
    /// An empty fit over an avatar's `landmarks` (`Pipeline::landmarks`).
    pub fn new(landmarks: &Landmarks, framing: Framing) -> Fit {
        Fit {
            framing,
            frame: Bounds::EMPTY,
            depth: Bounds::EMPTY,
            crown: landmarks.crown,
            chest: landmarks.chest.filter(|_| framing.chest_line),
            nose: None,
        }
    }

    /// Adds one posed frame: its joint anchors and its skinned vertices.
    pub fn add(&mut self, anchors: &[Vec3; JOINTS], posed: &[Vec3]) {
        self.add_anchors(anchors);
        self.depth = self.depth.union(&Bounds::of(posed));
    }

    /// The framing part of [`Fit::add`]: body and visible hands, the nose.
    fn add_anchors(&mut self, anchors: &[Vec3; JOINTS]) {
        for (j, p) in anchors.iter().enumerate() {
            let hand_in_view = is_hand(j) && self.chest.is_none_or(|w| p[1] >= w);
            if is_body(j) || hand_in_view {
                self.frame.include(*p);
            }
        }
        if self.nose.is_none() {
            self.nose = anchors.get(NOSE).copied();
        }
    }

    /// The camera for a `width × height` image.
    pub fn camera(&self, width: usize, height: usize) -> Camera {
        let mut frame = self.frame;
        if let Some(nose) = self.nose {
            frame.include([nose[0], self.crown, nose[2]]);
            if let Some(w) = self.chest {
                frame.include([nose[0], w, nose[2]]);
            }
            if self.framing.centred && frame.min[0] <= frame.max[0] {
                let half = (nose[0] - frame.min[0]).max(frame.max[0] - nose[0]);
                frame.include([nose[0] - half, nose[1], nose[2]]);
                frame.include([nose[0] + half, nose[1], nose[2]]);
            }
        }
        Camera::frame(&frame, &self.depth, width, height, self.framing.margin)
    }
}
