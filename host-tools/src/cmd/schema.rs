//! `host-tools schema`: the network's one table (stgt-core `model::schema`) for a config, or the
//! variant tables, for the PyTorch trainer and the scripts, which keep no tensor list of their own.

use std::path::PathBuf;

use anyhow::Result;

use crate::model::{Config, schema};

/// Arguments of `schema`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A model config (`configs/models/*.json`): list every tensor of its network.
    #[arg(long, value_name = "CONFIG", required_unless_present = "variants")]
    pub config: Option<PathBuf>,
    /// Glosses in the vocabulary, the embedding's rows (a checkpoint's `meta.json` lists them).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub vocab: u16,
    /// The variant, graph and bias-initialisation tables instead (what
    /// `train/stgt_train/network.json` holds).
    #[arg(long, conflicts_with = "config")]
    pub variants: bool,
    /// JSON on standard output instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let config = match (&args.config, args.variants) {
        (Some(path), false) => Some(Config::load(path)?),
        _ => None,
    };
    let Some(config) = config else {
        let tables = schema::tables();
        if args.json {
            println!("{}", serde_json::to_string_pretty(&tables)?);
        } else {
            for (name, row) in tables["variants"].as_object().into_iter().flatten() {
                println!(
                    "{name:<12} spatial {:<34} temporal {}",
                    row["spatial"], row["temporal"]
                );
            }
            println!("graphs: {}", tables["graphs"]);
            println!("bias_inits: {}", tables["bias_inits"]);
        }
        return Ok(());
    };
    let net = schema::network(&config.model, usize::from(args.vocab));
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&schema::tensors_json(&net))?
        );
        return Ok(());
    }
    for t in schema::tensors(&net) {
        let file = match t.presence {
            stgt_core::model::schema::Presence::Both => "",
            stgt_core::model::schema::Presence::Device => "  (int8 file only)",
            stgt_core::model::schema::Presence::DeviceOptional => "  (int8 file, optional)",
        };
        println!(
            "{:<48} {:?} {:?}{file}",
            t.name.to_string(),
            t.dtype,
            t.shape.dims()
        );
    }
    Ok(())
}
