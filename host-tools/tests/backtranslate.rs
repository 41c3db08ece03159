//! The Rust recogniser and metrics against PyTorch's: `tests/fixtures/backtranslate/`, written by
//! `python -m stgt_train.export_fixture` (a recogniser with small random weights, three input
//! sequences with masked, NaN and never-known joints, PyTorch's log-probabilities and letters for
//! each, and `metrics.scores` of a small corpus). Also the recogniser's refusals.

use std::path::{Path, PathBuf};

use host_tools::backtranslate::{Recogniser, metrics};
use stgt_core::graph::JOINTS;

mod common;

use common::root;

/// Log-probabilities agree with PyTorch's to this (f32 through two convolutions and a GRU).
const LOG_PROB_TOL: f32 = 1e-4;
/// The metrics are the same f64 arithmetic as Python's.
const METRIC_TOL: f64 = 1e-12;

fn fixture() -> PathBuf {
    root().join("tests/fixtures/backtranslate")
}

fn cases() -> serde_json::Value {
    let text = std::fs::read_to_string(fixture().join("cases.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

type Frame = [[f32; 3]; JOINTS];

fn frames(v: &serde_json::Value) -> Vec<Frame> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|f| {
            std::array::from_fn(|j| {
                std::array::from_fn(|d| f[j][d].as_f64().map_or(f32::NAN, |x| x as f32))
            })
        })
        .collect()
}

fn confidence(v: &serde_json::Value) -> Vec<[f32; JOINTS]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|c| std::array::from_fn(|j| c[j].as_f64().unwrap() as f32))
        .collect()
}

fn letters(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn log_probs_and_letters_agree_with_pytorch() {
    let rec = Recogniser::open(&fixture().join("recogniser")).unwrap();
    assert_eq!(rec.vocab(), ["A", "B", "C", "Ä", "ß"]);
    assert!(rec.trained_on("FIXTURE") && !rec.trained_on("Berlin"));
    let cases = cases();
    let seqs = cases["sequences"].as_array().unwrap();
    assert_eq!(seqs.len(), 3);
    let mut read = Vec::new();
    for (i, s) in seqs.iter().enumerate() {
        let (f, c) = (frames(&s["frames"]), confidence(&s["confidence"]));
        let want: Vec<Vec<f64>> = s["log_probs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect();
        let got = rec.log_probs(&f, Some(&c)).unwrap();
        assert_eq!(got.len(), f.len(), "sequence {i}: one row per frame");
        let mut worst = 0f32;
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.len(), 6, "blank + 5 letters");
            for (a, b) in g.iter().zip(w) {
                worst = worst.max((a - *b as f32).abs());
            }
        }
        assert!(worst < LOG_PROB_TOL, "sequence {i}: off by {worst}");
        let l = rec.read(&f, Some(&c)).unwrap();
        assert_eq!(l, letters(&s["letters"]), "sequence {i}");
        read.push(l.concat());
    }
    // The fixture exercises a blank-only reading, a collapsed repeat and a blank between repeats.
    assert_eq!(read, ["", "Ä", "Bßß"]);
    assert!(rec.read(&[], None).unwrap().is_empty());
}

#[test]
fn metrics_agree_with_metrics_py() {
    let cases = cases();
    let m = &cases["metrics"];
    let seqs =
        |k: &str| -> Vec<Vec<String>> { m[k].as_array().unwrap().iter().map(letters).collect() };
    let (hyps, refs) = (seqs("hypotheses"), seqs("references"));
    assert_eq!(hyps.len(), 8);
    let got = metrics::scores(&hyps, &refs).unwrap();
    let want = |k: &str| m["scores"][k].as_f64().unwrap();
    let pairs = [
        ("ler", got.ler),
        ("bleu1", got.bleu[0]),
        ("bleu2", got.bleu[1]),
        ("bleu3", got.bleu[2]),
        ("bleu4", got.bleu[3]),
        ("rouge_l", got.rouge_l),
    ];
    for (k, v) in pairs {
        assert!((v - want(k)).abs() < METRIC_TOL, "{k}: {v} vs {}", want(k));
    }
    // Not a degenerate corpus: every score strictly between its bounds.
    assert!(pairs.iter().all(|&(_, v)| v > 0.0 && v < 1.0), "{pairs:?}");
}

/// A scratch copy of the fixture recogniser, for the refusals.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stgt-bt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["config.json", "model.safetensors"] {
        std::fs::copy(fixture().join("recogniser").join(f), dir.join(f)).unwrap();
    }
    dir
}

fn refused(dir: &Path, want: &str) {
    let e = format!("{:#}", Recogniser::open(dir).unwrap_err());
    assert!(e.contains(want), "{e:?} lacks {want:?}");
}

fn edit_config(dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let p = dir.join("config.json");
    // The fixture's config has Python's bare NaN (dev_ler): the loader reads it, so must we.
    let text = std::fs::read_to_string(&p).unwrap().replace("NaN", "null");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    std::fs::write(&p, v.to_string()).unwrap();
}

#[test]
fn a_wrong_directory_or_file_is_refused_naming_it() {
    let d = scratch("refuse");
    refused(&d.join("nowhere"), "nowhere/config.json");
    // Another checkpoint's config (the float STGT's).
    std::fs::copy(
        root().join("models/default/config.json"),
        d.join("config.json"),
    )
    .unwrap();
    refused(&d, "expected a \"stgt-recogniser\" config of version 1");
    std::fs::copy(
        fixture().join("recogniser/config.json"),
        d.join("config.json"),
    )
    .unwrap();
    // A vocabulary that does not match the output layer (5 letters + blank).
    edit_config(&d, |v| v["vocab"].as_array_mut().unwrap().push("D".into()));
    refused(&d, "tensor out.weight is F32 [6, 12], expected f32 [7, 12]");
    edit_config(&d, |v| {
        v["vocab"] = serde_json::json!(["A", "B", "C", "A", "ß"]);
    });
    refused(&d, "vocabulary entry \"A\" is empty or repeated");
    edit_config(&d, |v| {
        v["vocab"] = serde_json::json!(["A", "B", "C", "Ä", "ß"]);
        v["kernel"] = 4.into();
    });
    refused(&d, "expected positive sizes and an odd kernel");
    edit_config(&d, |v| v["kernel"] = 5.into());
    refused(
        &d,
        "tensor conv.0.weight is F32 [8, 88, 3], expected f32 [8, 88, 5]",
    );
    edit_config(&d, |v| v["version"] = 2.into());
    refused(&d, "version 2");
    edit_config(&d, |v| {
        v["version"] = 1.into();
        v["kernel"] = 3.into();
    });
    Recogniser::open(&d).unwrap();
    // Weights that are not safetensors, or truncated.
    let w = std::fs::read(d.join("model.safetensors")).unwrap();
    std::fs::write(d.join("model.safetensors"), &w[..w.len() / 2]).unwrap();
    refused(&d, "model.safetensors (safetensors)");
    std::fs::remove_file(d.join("model.safetensors")).unwrap();
    refused(&d, "model.safetensors");
    let _ = std::fs::remove_dir_all(&d);
}
