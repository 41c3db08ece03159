//! `.pose` reading against values pose-format 0.15 reads from the same files.
//!
//! Expected numbers were printed by pose-format's Python reader (`Pose.read(...).body.data`,
//! `.confidence`, `.header`) on each file; they are exact f32 values.

use host_tools::pose::{Pose, Version};
use std::path::PathBuf;

use stgt_tests::pose_compat as compat;

fn fixture(rel: &str) -> PathBuf {
    stgt_tests::fixtures_dir().join("lexicon").join(rel)
}

fn assert_point(p: &Pose, frame: usize, point: usize, xyz: &[f32], c: f32) {
    assert_eq!(p.point(frame, 0, point), xyz, "frame {frame} point {point}");
    assert_eq!(
        p.conf(frame, 0, point),
        c,
        "confidence frame {frame} point {point}"
    );
}

#[test]
fn openpose_v0_0() {
    let Some(f) = compat("openpose.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    assert_eq!(p.version().unwrap(), Version::V0_0);
    assert_eq!(
        (p.header.width, p.header.height, p.header.depth),
        (1000, 1000, 0)
    );
    assert_eq!(
        (p.fps, p.frames, p.people, p.points(), p.dims()),
        (24.0, 93, 1, 137, 2)
    );
    assert_eq!(p.header.components[2].name, "hand_left_keypoints_2d");
    assert_point(&p, 0, 0, &[158.329, 70.6147], 0.901064);
    assert_point(&p, 0, 4, &[89.4799, 237.563], 0.131974);
    assert_point(&p, 0, 95, &[0.0, 0.0], 0.0);
    assert_point(&p, 0, 136, &[81.917, 261.07], 0.00685055);
    assert_point(&p, 50, 95, &[206.547, 165.184], 0.43714);
    assert_eq!(p.missing_ratio(), 0.17086570912801194);
}

#[test]
fn js_example_v0_1() {
    let Some(f) = compat("js-example.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    assert_eq!(p.version().unwrap(), Version::V0_1);
    assert_eq!(
        (p.fps, p.frames, p.people, p.points(), p.dims()),
        (24.0, 66, 1, 137, 2)
    );
    assert_point(&p, 10, 1, &[779.67145, 603.8198], 0.701809);
    assert_point(&p, 10, 7, &[0.0, 0.0], 0.0);
    assert_eq!(p.missing_ratio(), 0.31143552311435524);
}

#[test]
fn mediapipe_reduced_v0_1() {
    let Some(f) = compat("mediapipe.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    assert_eq!(p.version().unwrap(), Version::V0_1);
    assert_eq!(
        (p.header.width, p.header.height, p.header.depth),
        (1250, 1250, 640)
    );
    assert_eq!(
        (p.fps, p.frames, p.people, p.points(), p.dims()),
        (24.0, 170, 1, 178, 3)
    );
    let names: Vec<_> = p
        .header
        .components
        .iter()
        .map(|c| (c.name.as_str(), c.points.len()))
        .collect();
    assert_eq!(
        names,
        [
            ("POSE_LANDMARKS", 8),
            ("FACE_LANDMARKS", 128),
            ("LEFT_HAND_LANDMARKS", 21),
            ("RIGHT_HAND_LANDMARKS", 21)
        ]
    );
    assert_point(&p, 0, 0, &[879.7185, 651.0957, 624.68604], 0.9978148);
    assert_point(&p, 169, 5, &[432.54825, 1371.1987, 624.24384], 0.7366117);
    assert_point(&p, 169, 177, &[625.0, 625.0, 625.0], 0.0);
    assert_eq!(p.missing_ratio(), 0.13532716457369465);
}

#[test]
fn hand_only_v0_1_keeps_nan_positions() {
    let Some(f) = compat("mediapipe_hand_normalized.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    assert_eq!(
        (p.header.width, p.header.height, p.header.depth),
        (223, 229, 1)
    );
    assert_eq!((p.frames, p.points(), p.dims()), (170, 21, 3));
    // pose-format reads NaN coordinates with confidence 0 here.
    assert!(p.point(3, 0, 0).iter().all(|v| v.is_nan()));
    assert_eq!(p.conf(3, 0, 20), 0.0);
    assert_eq!(p.missing_ratio(), 0.14705882352941177);
}

#[test]
fn holistic_v0_2_and_exact_byte_rewrite() {
    let Some(f) = compat("hand-6fb01565da31c5500d1ef2cd2906b06b.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    assert_eq!(p.version().unwrap(), Version::V0_2);
    assert_eq!(
        (p.header.width, p.header.height, p.header.depth),
        (640, 360, 640)
    );
    assert_eq!(
        (p.fps, p.frames, p.people, p.points(), p.dims()),
        (25.0, 5, 1, 586, 3)
    );
    assert_eq!(p.header.components[1].limbs.len(), 2564);
    assert_point(&p, 4, 15, &[468.35815, 328.08084, -1.0062671], 0.9690493);
    assert_point(&p, 4, 511, &[480.17337, 318.73517, -3.6398114e-07], 1.0);
    assert_point(
        &p,
        4,
        585,
        &[-56.73647, 257.4183, 0.04536945],
        0.00035965073,
    );
    assert_eq!(p.missing_ratio(), 0.0);
    // ASCII names: pose-format's character lengths equal our byte lengths, so rewriting a v0.2 file
    // reproduces it byte for byte.
    assert_eq!(p.to_bytes().unwrap(), std::fs::read(&f).unwrap());
}

#[test]
fn lexicon_fixture_v0_2() {
    let f = fixture("gsg/fs-sts1f3a2eb6d75b93ce23466508bd83b573.pose");
    let p = Pose::read(&f).unwrap();
    assert_eq!(p.version().unwrap(), Version::V0_2);
    assert_eq!(
        (p.header.width, p.header.height, p.header.depth),
        (500, 500, 0)
    );
    assert_eq!(
        (p.fps, p.frames, p.people, p.points(), p.dims()),
        (30.0, 26, 1, 586, 3)
    );
    assert_point(&p, 0, 0, &[246.28357, 131.63403, 248.95917], 0.9974989);
    assert_point(&p, 0, 15, &[0.0, 0.0, 0.0], 0.0);
    assert_point(&p, 25, 532, &[105.47861, 459.62628, 250.3092], 1.0);
    assert_eq!(p.missing_ratio(), 0.03754266211604096);
    for clip in std::fs::read_dir(stgt_tests::fixtures_dir().join("lexicon/gsg")).unwrap() {
        let clip = clip.unwrap().path();
        assert_eq!(
            Pose::read(&clip).unwrap().to_bytes().unwrap(),
            std::fs::read(&clip).unwrap(),
            "{}",
            clip.display()
        );
    }
}

#[test]
fn v0_1_rewritten_as_v0_2_reads_back_equal() {
    let Some(f) = compat("mediapipe.pose") else {
        return;
    };
    let p = Pose::read(&f).unwrap();
    let q = Pose::parse(&p.to_bytes().unwrap()).unwrap();
    assert_eq!(q.version().unwrap(), Version::V0_2);
    assert_eq!(
        (q.data, q.confidence, q.header.components),
        (p.data, p.confidence, p.header.components)
    );
}
