//! Joint layout: Progressive Transformers' 50 joints, so PT `.skels` data loads unchanged.
//!
//! 0 nose, 1 neck, 2–4 right shoulder/elbow/wrist, 5–7 left shoulder/elbow/wrist, 8–28 left hand,
//! 29–49 right hand. "Left" and "right" are the signer's own (OpenPose BODY_25 convention, from which
//! PT took its joints); MediaPipe's `LEFT_*` body landmarks and `LEFT_HAND_LANDMARKS` are the
//! signer's left too, measured on a real clip in `tests/tests/pose_convert.rs` (left-hand wrist
//! ≤ 20.4 px from the body's left wrist, ≥ 126.8 px from its right, in all 24 frames). Each hand is in
//! MediaPipe/OpenPose order: 0 wrist, 1–4 thumb (CMC, MCP, IP, tip), 5–8 index, 9–12 middle,
//! 13–16 ring, 17–20 pinky (MCP, PIP, DIP, tip).

/// Number of joints in a frame: the file formats' (`stgt_weights::avatar::JOINTS`), defined once.
pub use stgt_weights::avatar::JOINTS;
/// One frame of joints × (x, y, z), in shoulder widths: the decoder's output, the IK's input.
pub type Frame = [[f32; DIMS]; JOINTS];
/// Coordinates per joint.
pub const DIMS: usize = 3;
/// Values in one frame of joints.
pub const FRAME_VALUES: usize = JOINTS * DIMS;
/// Points per hand.
pub const HAND_POINTS: usize = 21;

/// Nose.
pub const NOSE: usize = 0;
/// Neck (mid-shoulder), the origin after normalisation.
pub const NECK: usize = 1;
/// Signer's right shoulder.
pub const R_SHOULDER: usize = 2;
/// Signer's right elbow.
pub const R_ELBOW: usize = 3;
/// Signer's right wrist (body estimate).
pub const R_WRIST: usize = 4;
/// Signer's left shoulder.
pub const L_SHOULDER: usize = 5;
/// Signer's left elbow.
pub const L_ELBOW: usize = 6;
/// Signer's left wrist (body estimate).
pub const L_WRIST: usize = 7;
/// First joint of the left hand (its wrist point).
pub const L_HAND: usize = 8;
/// First joint of the right hand (its wrist point).
pub const R_HAND: usize = L_HAND + HAND_POINTS;

const _: () = assert!(R_HAND + HAND_POINTS == JOINTS);

/// Short, stable names, used as `.pose` point names.
pub const JOINT_NAMES: [&str; JOINTS] = [
    "NOSE",
    "NECK",
    "R_SHOULDER",
    "R_ELBOW",
    "R_WRIST",
    "L_SHOULDER",
    "L_ELBOW",
    "L_WRIST",
    "L_WRIST_H",
    "L_THUMB_CMC",
    "L_THUMB_MCP",
    "L_THUMB_IP",
    "L_THUMB_TIP",
    "L_INDEX_MCP",
    "L_INDEX_PIP",
    "L_INDEX_DIP",
    "L_INDEX_TIP",
    "L_MIDDLE_MCP",
    "L_MIDDLE_PIP",
    "L_MIDDLE_DIP",
    "L_MIDDLE_TIP",
    "L_RING_MCP",
    "L_RING_PIP",
    "L_RING_DIP",
    "L_RING_TIP",
    "L_PINKY_MCP",
    "L_PINKY_PIP",
    "L_PINKY_DIP",
    "L_PINKY_TIP",
    "R_WRIST_H",
    "R_THUMB_CMC",
    "R_THUMB_MCP",
    "R_THUMB_IP",
    "R_THUMB_TIP",
    "R_INDEX_MCP",
    "R_INDEX_PIP",
    "R_INDEX_DIP",
    "R_INDEX_TIP",
    "R_MIDDLE_MCP",
    "R_MIDDLE_PIP",
    "R_MIDDLE_DIP",
    "R_MIDDLE_TIP",
    "R_RING_MCP",
    "R_RING_PIP",
    "R_RING_DIP",
    "R_RING_TIP",
    "R_PINKY_MCP",
    "R_PINKY_PIP",
    "R_PINKY_DIP",
    "R_PINKY_TIP",
];
