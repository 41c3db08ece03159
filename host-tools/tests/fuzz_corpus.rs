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

/// The `lexicon` target's entry point on its seeds (`data.csv`, a NUL, words): `open_all` refuses
/// or opens, and every clip path it resolves stays inside the folder.
#[test]
fn lexicon_corpus() {
    use host_tools::data::lexicon::Lexicon;
    let d = scratch("lexicon");
    let mut opened = 0;
    for (path, data) in corpus("lexicon") {
        let (csv, words) = match data.iter().position(|&b| b == 0) {
            Some(i) => (&data[..i], &data[i + 1..]),
            None => (&data[..], &[][..]),
        };
        std::fs::write(d.join("data.csv"), csv).unwrap();
        let Ok(all) = Lexicon::open_all(&d) else {
            continue;
        };
        opened += 1;
        for lex in all.values() {
            for word in String::from_utf8_lossy(words).split_whitespace() {
                for l in lex.spell(word).unwrap_or_default() {
                    if let Ok(p) = lex.clip_path(&l) {
                        assert!(p.starts_with(&d), "{}: {}", path.display(), p.display());
                    }
                }
            }
        }
    }
    assert!(opened >= 1, "the fixture lexicon opens");
}

/// The `forward_batch` seed: a valid batch of the tiny config (tokens (1, 2), inputs (1, 3, 50,
/// 3)); `STGT_WRITE_SEEDS=1` writes it, otherwise it must be current. Every committed input then
/// goes through `forward::batch` and, where accepted, the tiny model.
#[test]
fn forward_batch_corpus() {
    use candle_core::{DType, Tensor};
    use host_tools::model::config::Config;
    use host_tools::model::{Buffers, Stgt};
    let dev = Device::Cpu;
    let batch = [
        ("tokens", Tensor::new(&[[1u32, 2]], &dev).unwrap()),
        (
            "gloss_mask",
            Tensor::ones((1, 2), DType::F32, &dev).unwrap(),
        ),
        (
            "inputs",
            Tensor::zeros((1, 3, JOINTS, 3), DType::F32, &dev).unwrap(),
        ),
    ];
    let seed = safetensors::serialize(batch.iter().map(|(n, t)| (*n, t)), None).unwrap();
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/forward_batch/tiny.safetensors");
    if std::env::var_os("STGT_WRITE_SEEDS").is_some() {
        std::fs::write(&path, &seed).unwrap();
    }
    assert_eq!(
        std::fs::read(&path).unwrap(),
        seed,
        "rewrite with STGT_WRITE_SEEDS=1"
    );
    let config: Config = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/models/tiny.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let vocab = ["<pad>", "A", "B", "C"].map(String::from).to_vec();
    let buffers = Buffers::from_graph(&config.model, &dev).unwrap();
    let model = Stgt::new(&config.model, vocab, buffers, 1, &dev).unwrap();
    let mut accepted = 0;
    for (_, data) in corpus("forward_batch") {
        let Ok(tensors) = candle_core::safetensors::load_buffer(&data, &dev) else {
            continue;
        };
        let Ok(b) = host_tools::forward::batch(&tensors, model.vocab.len(), "seed") else {
            continue;
        };
        let enc = model.encode(&b.tokens, &b.mask).unwrap();
        let (joints, _) = model.forward(&enc, &b.inputs).unwrap();
        assert_eq!(joints.dims()[2..], [JOINTS, 3]);
        accepted += 1;
    }
    assert!(accepted >= 1, "the seed is a batch the check accepts");
}
