//! The network's table (`stgt_core::model::schema`) against the bundled model files: every tensor
//! a file holds is in the table with its dtype and shape, and every tensor of the table is in the
//! file unless it is optional. The converter writes the files; the decoder binds through the table.

use std::collections::BTreeMap;

use stgt_core::model::schema::{Network, Presence, Tensor};
use stgt_weights::{DType, ModelView};

fn table(net: &Network) -> Vec<Tensor> {
    let mut out = Vec::new();
    net.tensors(&mut |t| out.push(t));
    out
}

fn check_file(path: &str) -> usize {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bytes = std::fs::read(root.join(path)).unwrap();
    let m = ModelView::parse(&bytes).unwrap();
    let net = Network::of_model(&m).unwrap();
    let table = table(&net);
    let mut file: BTreeMap<String, (DType, Vec<u32>)> = m
        .tensors()
        .map(|t| (t.name().to_string(), (t.dtype(), t.shape().to_vec())))
        .collect();
    for t in &table {
        let name = t.name.to_string();
        match file.remove(&name) {
            Some((dtype, shape)) => {
                assert_eq!(dtype, t.dtype, "{path}: {name} dtype");
                let want: Vec<u32> = t.shape.dims().iter().map(|&d| d as u32).collect();
                assert_eq!(shape, want, "{path}: {name} shape");
            }
            None => assert_eq!(
                t.presence,
                Presence::DeviceOptional,
                "{path}: {name} missing"
            ),
        }
    }
    assert!(
        file.is_empty(),
        "{path}: not in the table: {:?}",
        file.keys()
    );
    table.len()
}

#[test]
fn every_bundled_model_file_holds_exactly_the_tables_tensors() {
    for path in [
        "models/default.stgt",
        "models/multi.stgt",
        "models/stgt.stgt",
    ] {
        assert!(check_file(path) > 50, "{path}");
    }
}

#[test]
fn names_are_unique_and_the_checkpoint_holds_all_but_the_scales() {
    for variant in stgt_weights::DecoderVariant::ALL {
        let net = Network {
            variant,
            d: 16,
            heads: 2,
            ffn: 32,
            encoder_layers: 2,
            decoder_layers: 3,
            vocab: 7,
            pe_k: 4,
            max_offset: 9,
        };
        let table = table(&net);
        let mut names: Vec<String> = table.iter().map(|t| t.name.to_string()).collect();
        names.sort();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n, "{variant:?}: a name twice");
        for t in &table {
            let name = t.name.to_string();
            let scale = name.ends_with("_scale");
            assert_eq!(t.checkpoint(), !scale, "{variant:?}: {name}");
            assert!(!t.shape.dims().is_empty() && t.shape.dims().iter().all(|&d| d > 0));
        }
    }
}
