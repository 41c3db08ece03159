//! The tensor set a checkpoint must hold for its config: exactly the parameters and buffers the float
//! model of that config registers (docs/TENSORS.md), each with its shape. The expected set is taken
//! from building the candle model itself, so this check and the trainer can never disagree.

use std::collections::{BTreeMap, HashMap};

use anyhow::Result;
use candle_core::{Device, Tensor};

use crate::model::{Buffers, ModelConfig, Stgt, checkpoint};

/// Name → shape of every tensor a checkpoint of `config` with `vocab_len` glosses must hold.
pub fn expected(config: &ModelConfig, vocab: &[String]) -> Result<BTreeMap<String, Vec<usize>>> {
    let device = Device::Cpu;
    let buffers = Buffers::from_graph(config, &device)?;
    let model = Stgt::new(config, vocab.to_vec(), buffers, 0, &device)?;
    Ok(checkpoint::named_tensors(&model)
        .into_iter()
        .map(|(n, t)| (n, t.dims().to_vec()))
        .collect())
}

/// Rejects a tensor set that is not exactly `expected`: the first missing, mis-shaped or extra tensor
/// (in name order, missing and mis-shaped first) is named with both shapes.
pub fn check(
    expected: &BTreeMap<String, Vec<usize>>,
    actual: &HashMap<String, Tensor>,
    origin: &str,
) -> Result<()> {
    for (name, shape) in expected {
        match actual.get(name) {
            None => anyhow::bail!(
                "{origin}: missing tensor {name} (expected shape {shape:?}, found none)"
            ),
            Some(t) if t.dims() != shape.as_slice() => anyhow::bail!(
                "{origin}: tensor {name} has shape {:?}, expected {shape:?}",
                t.dims()
            ),
            Some(_) => {}
        }
    }
    let mut extra: Vec<&String> = actual
        .keys()
        .filter(|n| !expected.contains_key(*n))
        .collect();
    extra.sort();
    if let Some(name) = extra.first() {
        anyhow::bail!(
            "{origin}: unexpected tensor {name} with shape {:?} (expected shape: none, the config has no such tensor)",
            actual[*name].dims()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BiasInit, GraphKind, Variant};
    use candle_core::DType;

    fn tiny() -> ModelConfig {
        ModelConfig {
            variant: Variant::StGsaGcn,
            graph: GraphKind::CM,
            d_model: 8,
            heads: 2,
            encoder_layers: 1,
            decoder_layers: 1,
            ffn: 16,
            laplacian_pe: 4,
            max_offset: 8,
            bias_init: BiasInit::Lsym,
        }
    }

    fn vocab() -> Vec<String> {
        ["<pad>", "A", "B"].map(String::from).to_vec()
    }

    fn full_set(exp: &BTreeMap<String, Vec<usize>>) -> HashMap<String, Tensor> {
        exp.iter()
            .map(|(n, s)| {
                (
                    n.clone(),
                    Tensor::zeros(s.as_slice(), DType::F32, &Device::Cpu).unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn the_expected_set_has_the_documented_shapes() {
        let exp = expected(&tiny(), &vocab()).unwrap();
        assert_eq!(exp["encoder.embed.weight"], [3, 8]);
        assert_eq!(exp["decoder.layers.0.spatial.bias"], [2, 50, 50]);
        assert_eq!(exp["decoder.layers.0.temporal.bias"], [2, 8]);
        assert_eq!(exp["decoder.layers.0.ffn.fc1.weight"], [16, 8]);
        assert_eq!(exp["decoder.joint_out.weight"], [3, 8]);
        assert_eq!(exp["buffers.laplacian_pe"], [50, 4]);
        let exp_set = full_set(&exp);
        check(&exp, &exp_set, "ckpt").unwrap();
    }

    #[test]
    fn a_missing_tensor_is_named_with_its_shape() {
        let exp = expected(&tiny(), &vocab()).unwrap();
        let mut set = full_set(&exp);
        set.remove("decoder.layers.0.ffn.fc2.weight");
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: missing tensor decoder.layers.0.ffn.fc2.weight (expected shape [8, 16], found none)"
        );
    }

    #[test]
    fn a_misshaped_tensor_is_named_with_both_shapes() {
        let exp = expected(&tiny(), &vocab()).unwrap();
        let mut set = full_set(&exp);
        set.insert(
            "decoder.layers.0.cross_attn.q.weight".into(),
            Tensor::zeros((8, 7), DType::F32, &Device::Cpu).unwrap(),
        );
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: tensor decoder.layers.0.cross_attn.q.weight has shape [8, 7], expected [8, 8]"
        );
    }

    #[test]
    fn an_extra_tensor_is_named_with_its_shape() {
        let exp = expected(&tiny(), &vocab()).unwrap();
        let mut set = full_set(&exp);
        set.insert(
            "decoder.layers.1.norm_f.weight".into(),
            Tensor::zeros(8, DType::F32, &Device::Cpu).unwrap(),
        );
        let e = check(&exp, &set, "ckpt").unwrap_err().to_string();
        assert_eq!(
            e,
            "ckpt: unexpected tensor decoder.layers.1.norm_f.weight with shape [8] (expected shape: none, the config has no such tensor)"
        );
    }
}
