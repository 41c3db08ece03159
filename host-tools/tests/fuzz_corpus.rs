//! Every committed input of the host-tools fuzz targets (`fuzz/corpus/<target>/`, seeds and any crash
//! saved there) runs through the same entry points in the normal test suite, so a crash the fuzzer
//! found stays fixed. Each must return `Ok` or an error; none may panic.

use std::path::{Path, PathBuf};

use candle_core::Device;
use host_tools::dataset::Dataset;
use host_tools::model::checkpoint;
use host_tools::pose::{Pose, layout};
use host_tools::spectral::laplacian_pe_of;
use stgt_core::graph::{JOINTS, normalized_laplacian};

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "{}: no seeds", dir.display());
    out
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stgt-corpus-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn pose_file_corpus() {
    let mut mapped = 0;
    for (path, bytes) in corpus("pose_file") {
        let Ok(pose) = Pose::parse(&bytes) else {
            continue;
        };
        pose.validate().unwrap();
        let back = Pose::parse(&pose.to_bytes().unwrap()).unwrap();
        assert_eq!(back.frames, pose.frames, "{}", path.display());
        if layout::Mapping::for_header(&pose.header).is_ok() {
            layout::convert(&pose).unwrap().validate().unwrap();
            mapped += 1;
        }
    }
    assert!(
        mapped >= 6,
        "the seeds map MediaPipe and OpenPose in every version"
    );
}

#[test]
fn graph_corpus() {
    for (_, data) in corpus("graph") {
        let (head, rest) = data.split_at(data.len().min(JOINTS + 3));
        let k = usize::from(head[0]) % 52;
        let part = |j: usize| head.get(3 + j).map_or(0, |p| p % 4);
        let mut a = [[0.0f32; JOINTS]; JOINTS];
        for e in rest.chunks_exact(3) {
            let (i, j) = (usize::from(e[0]) % JOINTS, usize::from(e[1]) % JOINTS);
            if i != j && part(i) == part(j) {
                a[i][j] = f32::from(e[2]) / 16.0;
                a[j][i] = a[i][j];
            }
        }
        let _ = laplacian_pe_of(&normalized_laplacian(&a), k, "corpus");
    }
}

#[test]
fn checkpoint_corpus() {
    let d = scratch("checkpoint");
    let mut loaded = 0;
    for (_, data) in corpus("checkpoint") {
        if data.len() < 4 {
            continue;
        }
        let c = usize::from(u16::from_le_bytes([data[0], data[1]]));
        let m = usize::from(u16::from_le_bytes([data[2], data[3]]));
        let (Some(config), Some(meta)) = (data.get(4..4 + c), data.get(4 + c..4 + c + m)) else {
            continue;
        };
        std::fs::write(d.join("config.json"), config).unwrap();
        std::fs::write(d.join("meta.json"), meta).unwrap();
        std::fs::write(d.join("model.safetensors"), &data[4 + c + m..]).unwrap();
        loaded += usize::from(checkpoint::load(&d, "model.safetensors", &Device::Cpu).is_ok());
    }
    let _ = std::fs::remove_dir_all(&d);
    assert!(loaded >= 1, "the seed checkpoint loads");
}

#[test]
fn dataset_corpus() {
    let d = scratch("dataset");
    let split = |b: &[u8]| -> (Vec<u8>, Vec<u8>) {
        match b.windows(2).position(|w| w == [0xff, 0x00]) {
            Some(i) => (b[..i].to_vec(), b[i + 2..].to_vec()),
            None => (b.to_vec(), Vec::new()),
        }
    };
    let (mut corpora, mut pt_splits) = (0, 0);
    for (_, data) in corpus("dataset") {
        let (manifest, rest) = split(&data);
        let (pose, pt) = split(&rest);
        std::fs::write(d.join("manifest.json"), manifest).unwrap();
        std::fs::write(d.join("a.pose"), pose).unwrap();
        corpora += usize::from(Dataset::load(&d).is_ok());
        let text = String::from_utf8_lossy(&pt);
        let mut files = [String::new(), String::new(), String::new()];
        for (i, line) in text.lines().enumerate() {
            files[i % 3].push_str(line);
            files[i % 3].push('\n');
        }
        for (ext, body) in ["skels", "gloss", "files"].iter().zip(&files) {
            std::fs::write(d.join(format!("train.{ext}")), body).unwrap();
        }
        pt_splits += usize::from(host_tools::data::pt::load_split(&d.join("train")).is_ok());
    }
    let _ = std::fs::remove_dir_all(&d);
    assert!(corpora >= 1 && pt_splits >= 1, "{corpora} {pt_splits}");
}
