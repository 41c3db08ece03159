//! The network's one table (stgt-core `model::schema`) on the host: the [`Network`] of a training
//! config, its tensors as JSON for `host-tools schema` (the PyTorch trainer and the scripts read
//! that instead of keeping their own lists), and the variant tables the trainer's config reads
//! (`train/stgt_train/network.json`, kept equal to [`tables`] by a test).

use serde_json::{Value, json};
use stgt_core::model::schema::{Network, Presence, Tensor};
use stgt_weights::DType;

use super::{BiasInit, DecoderVariant, GraphKind, ModelConfig};

/// Every bias initialisation, in the order of the enum.
pub const BIAS_INITS: [BiasInit; 3] = [BiasInit::Lsym, BiasInit::Adjacency, BiasInit::Zero];

/// The network of a training config with `vocab` glosses.
pub fn network(cfg: &ModelConfig, vocab: usize) -> Network {
    Network {
        variant: cfg.variant,
        d: cfg.d_model,
        heads: cfg.heads,
        ffn: cfg.ffn,
        encoder_layers: cfg.encoder_layers,
        decoder_layers: cfg.decoder_layers,
        vocab,
        pe_k: cfg.laplacian_pe,
        max_offset: cfg.max_offset,
    }
}

/// The network's tensors, in the table's order.
pub fn tensors(net: &Network) -> Vec<Tensor> {
    let mut out = Vec::new();
    net.tensors(&mut |t| out.push(t));
    out
}

fn dtype(d: DType) -> &'static str {
    match d {
        DType::I8 => "i8",
        DType::I32 => "i32",
        DType::F32 => "f32",
    }
}

/// `host-tools schema --config C --json`: each tensor's name, shape, int8-file dtype, whether the
/// float checkpoint holds it and whether the int8 file may go without it.
pub fn tensors_json(net: &Network) -> Value {
    let tensors: Vec<Value> = tensors(net)
        .iter()
        .map(|t| {
            json!({
                "name": t.name.to_string(),
                "shape": t.shape.dims(),
                "dtype": dtype(t.dtype),
                "checkpoint": t.checkpoint(),
                "optional": t.presence == Presence::DeviceOptional,
            })
        })
        .collect();
    json!({ "variant": net.variant.name(), "tensors": tensors })
}

/// `host-tools schema --variants --json`: each decoder variant's branches, the graphs and the
/// bias initialisations, by the names configs use.
pub fn tables() -> Value {
    let branches = |b: Option<stgt_weights::Branches>| {
        b.map_or(
            Value::Null,
            |b| json!({ "attention": b.attention, "gcn": b.gcn }),
        )
    };
    let variants: serde_json::Map<String, Value> = DecoderVariant::ALL
        .iter()
        .map(|v| {
            let row = json!({
                "joint_tokens": v.joint_tokens(),
                "spatial": branches(v.spatial()),
                "temporal": branches(v.temporal()),
            });
            (v.name().to_string(), row)
        })
        .collect();
    let bias_inits: Vec<Value> = BIAS_INITS
        .iter()
        .map(|b| serde_json::to_value(b).unwrap_or(Value::Null))
        .collect();
    json!({
        "variants": variants,
        "graphs": GraphKind::ALL.iter().map(|g| g.name()).collect::<Vec<_>>(),
        "bias_inits": bias_inits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::tiny;

    /// The trainer's copy of the tables is the export, byte for byte (regenerate it with
    /// `host-tools schema --variants --json > train/stgt_train/network.json`).
    #[test]
    fn the_trainers_network_json_is_the_export() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../train/stgt_train/network.json"
        );
        let committed = std::fs::read_to_string(path).unwrap();
        let export = serde_json::to_string_pretty(&tables()).unwrap() + "\n";
        assert_eq!(committed, export, "regenerate {path}");
    }

    #[test]
    fn every_bias_init_is_listed() {
        for b in BIAS_INITS {
            // A new variant fails to compile here until it is added to BIAS_INITS.
            match b {
                BiasInit::Lsym | BiasInit::Adjacency | BiasInit::Zero => {}
            }
        }
        assert_eq!(tables()["bias_inits"], json!(["lsym", "adjacency", "zero"]));
    }

    /// The candle model holds exactly the table's checkpoint tensors, for every variant.
    #[test]
    fn the_candle_model_holds_the_tables_checkpoint_tensors() {
        for v in DecoderVariant::ALL {
            let m = crate::model::tests::model(v);
            let mut have: Vec<(String, Vec<usize>)> = crate::model::checkpoint::named_tensors(&m)
                .into_iter()
                .map(|(n, t)| (n, t.dims().to_vec()))
                .collect();
            have.sort();
            let mut want: Vec<(String, Vec<usize>)> = tensors(&network(&tiny(v), m.vocab.len()))
                .iter()
                .filter(|t| t.checkpoint())
                .map(|t| (t.name.to_string(), t.shape.dims().to_vec()))
                .collect();
            want.sort();
            assert_eq!(have, want, "{v:?}");
        }
    }
}
