//! Mapping real recordings to the 50-joint layout, and the left/right convention checked on data.

use host_tools::pose::{Pose, layout};
use std::path::PathBuf;
use stgt_core::graph::{
    JOINT_NAMES, JOINTS, L_ELBOW, L_HAND, L_SHOULDER, L_WRIST, NECK, NOSE, R_HAND, R_SHOULDER,
    R_WRIST,
};

use stgt_tests::pose_compat as compat;

fn fixture(rel: &str) -> PathBuf {
    stgt_tests::fixtures_dir().join("lexicon").join(rel)
}

fn xyz(p: &Pose, f: usize, j: usize) -> [f32; 3] {
    let s = p.point(f, 0, j);
    [s[0], s[1], s[2]]
}

fn dist2d(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn holistic_586_maps_by_name_and_keeps_the_packagers_zeroed_left_side_missing() {
    let src = Pose::read(&fixture("gsg/fs-sts1f3a2eb6d75b93ce23466508bd83b573.pose")).unwrap();
    let out = layout::convert(&src).unwrap();
    assert_eq!(
        (out.frames, out.people, out.points(), out.dims(), out.fps),
        (26, 1, JOINTS, 3, 30.0)
    );
    let c = &out.header.components[0];
    assert_eq!(c.name, layout::COMPONENT);
    assert_eq!(c.points, JOINT_NAMES.map(String::from));
    assert_eq!(c.limbs, layout::limbs());
    for f in [0, 25] {
        assert_eq!(xyz(&out, f, NOSE), xyz(&src, f, 0));
        assert_eq!(xyz(&out, f, R_SHOULDER), xyz(&src, f, 12));
        assert_eq!(xyz(&out, f, L_SHOULDER), xyz(&src, f, 11));
        assert_eq!(xyz(&out, f, R_WRIST), xyz(&src, f, 16));
        // Right hand = RIGHT_HAND_LANDMARKS, which starts at 33 + 478 + 21 = 532.
        for k in 0..21 {
            assert_eq!(xyz(&out, f, R_HAND + k), xyz(&src, f, 532 + k));
        }
        // The packager zeroed the left hand and the left body wrist of every gsg clip.
        assert_eq!(out.conf(f, 0, L_WRIST), 0.0);
        assert!((0..21).all(|k| out.conf(f, 0, L_HAND + k) == 0.0));
        assert!(out.conf(f, 0, L_ELBOW) > 0.0);
    }
    // Neck = mid-shoulders: frame 0 shoulders are (349.99088, 251.35138) and (150.00912, 248.64862).
    assert_eq!(&xyz(&out, 0, NECK)[..2], &[250.0, 250.0]);
    assert_eq!(out.conf(0, 0, NECK), 0.99828255);
}

#[test]
fn openpose_v0_0_maps_to_2d_with_zero_depth() {
    let Some(f) = compat("openpose.pose") else {
        return;
    };
    let src = Pose::read(&f).unwrap();
    let out = layout::convert(&src).unwrap();
    assert_eq!((out.frames, out.dims()), (93, 3));
    // BODY_25 has its own neck (point 1); hands follow the body (25) and face (70).
    assert_eq!(xyz(&out, 0, NOSE), [158.329, 70.6147, 0.0]);
    assert_eq!(out.conf(0, 0, R_WRIST), 0.131974);
    assert_eq!(&xyz(&out, 50, L_HAND)[..2], src.point(50, 0, 95));
    assert_eq!(xyz(&out, 50, L_HAND)[2], 0.0);
    assert_eq!(out.point(0, 0, R_HAND + 20), &[81.917, 261.07, 0.0]);
    assert_eq!(xyz(&out, 0, NECK)[..2], src.point(0, 0, 1)[..]);
}

#[test]
fn reduced_mediapipe_has_no_nose_and_hand_only_is_refused() {
    if let Some(f) = compat("mediapipe.pose") {
        let out = layout::convert(&Pose::read(&f).unwrap()).unwrap();
        assert!((0..out.frames).all(|fr| out.conf(fr, 0, NOSE) == 0.0));
        // Reduced POSE_LANDMARKS: LEFT_SHOULDER is point 0, RIGHT_SHOULDER point 1.
        assert_eq!(xyz(&out, 0, L_SHOULDER), [879.7185, 651.0957, 624.68604]);
    }
    if let Some(f) = compat("mediapipe_hand_normalized.pose") {
        let e = layout::convert(&Pose::read(&f).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no upper body"), "{e}");
    }
}

/// Is MediaPipe's `LEFT_HAND_LANDMARKS` the hand at the body's `LEFT_WRIST`? Measured on the Czech
/// (cse) letter B clip, where both hands are tracked in all 24 frames (the gsg clips have their left
/// side zeroed). In pixels of the 500 × 500 canvas, shoulder width ≥ 182.6:
/// - left-hand wrist to body left wrist: at most 20.44; to body right wrist: at least 126.82;
/// - right-hand wrist to body right wrist: at most 26.77; to body left wrist: at least 135.47.
///
/// So hand and body labels agree. The body's left shoulder is on the image's right in every frame
/// (x 349.99 vs 150.01 in frame 0), as for a signer facing an unmirrored camera, so `LEFT` is the
/// signer's own left, the convention of `stgt_core::graph` (joints 5–7 and 8–28).
#[test]
fn left_hand_landmarks_are_the_signers_left_hand() {
    let src = Pose::read(&fixture("cse/fs-stsdafad7fc279aada048e3402108d3c33f.pose")).unwrap();
    let out = layout::convert(&src).unwrap();
    assert_eq!(out.frames, 24);
    let (mut same_l, mut cross_l, mut same_r, mut cross_r) = (0f32, f32::MAX, 0f32, f32::MAX);
    for f in 0..out.frames {
        for j in [L_WRIST, R_WRIST, L_HAND, R_HAND] {
            assert!(out.conf(f, 0, j) > 0.0, "frame {f} joint {j} untracked");
        }
        same_l = same_l.max(dist2d(xyz(&out, f, L_HAND), xyz(&out, f, L_WRIST)));
        cross_l = cross_l.min(dist2d(xyz(&out, f, L_HAND), xyz(&out, f, R_WRIST)));
        same_r = same_r.max(dist2d(xyz(&out, f, R_HAND), xyz(&out, f, R_WRIST)));
        cross_r = cross_r.min(dist2d(xyz(&out, f, R_HAND), xyz(&out, f, L_WRIST)));
        assert!(
            xyz(&out, f, L_SHOULDER)[0] > xyz(&out, f, R_SHOULDER)[0],
            "frame {f}"
        );
    }
    assert!((20.4..20.5).contains(&same_l), "{same_l}");
    assert!((126.8..126.9).contains(&cross_l), "{cross_l}");
    assert!((26.7..26.8).contains(&same_r), "{same_r}");
    assert!((135.4..135.5).contains(&cross_r), "{cross_r}");
}

#[test]
fn converted_file_round_trips_and_leaves_no_temporary() {
    let src = Pose::read(&fixture("gsg/fs-sts3c483cfcbfbbb68ca97f4cdf1150cd0b.pose")).unwrap();
    let out = layout::convert(&src).unwrap();
    let dir = std::env::temp_dir().join(format!("stgt-pose-convert-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("A.50.pose");
    out.write(&path).unwrap();
    assert_eq!(Pose::read(&path).unwrap(), out);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["A.50.pose"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
