//! The `.pose` reader (v0.0, v0.1, v0.2) and the MediaPipe/OpenPose → 50-joint mapping on arbitrary
//! bytes: `Pose::parse` returns a `Pose` or an error, never panics, and never decodes a body beyond
//! `MAX_VALUES` values (run with `-rss_limit_mb=2048 -malloc_limit_mb=1024`: the largest single
//! allocation is the 256 MiB data vector, the re-encoded copy the same again).
//!
//! What it accepts must validate, re-encode (as v0.2) and parse back to the same tensors; if its
//! header maps to the 50 joints, the converted pose must validate and re-encode too.
//! Seeds: `fuzz/corpus/pose_file/` (small MediaPipe-reduced and OpenPose files of each version).
#![no_main]

use host_tools::pose::{Pose, format::MAX_VALUES, layout};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(pose) = Pose::parse(data) else {
        return;
    };
    assert!(pose.validate().is_ok());
    assert!(pose.data.len() + pose.confidence.len() <= MAX_VALUES);
    let _ = host_tools::pose::describe(&pose);
    if let Ok(bytes) = pose.to_bytes() {
        let back = Pose::parse(&bytes).expect("a re-encoded pose parses");
        assert_eq!(back.frames, pose.frames);
        assert_eq!(back.people, pose.people);
        assert_eq!(back.header.components, pose.header.components);
        assert!(bits(&back.data) == bits(&pose.data));
        assert!(bits(&back.confidence) == bits(&pose.confidence));
    }
    if layout::Mapping::for_header(&pose.header).is_ok() {
        let converted = layout::convert(&pose).expect("a mapped header converts");
        assert!(converted.validate().is_ok());
        assert_eq!(converted.points(), stgt_core::graph::JOINTS);
        assert!(converted.to_bytes().is_ok());
    }
});

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
