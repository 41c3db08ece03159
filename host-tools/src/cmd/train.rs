//! `host-tools train`: teacher-forced training of the float STGT ([`crate::train`]).

use std::path::PathBuf;

use crate::model::Config;
use crate::process;
use crate::train::{self, Options, load_dataset};

/// Train a model on a data set directory.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Data set directory: manifest.json and train/dev/test .pose files as `host-tools data build` writes,
    /// or Progressive Transformers' {train,dev,test}.{skels,gloss,files}.
    #[arg(long)]
    pub data: PathBuf,
    /// Model and training config JSON (e.g. configs/models/default.json).
    #[arg(long)]
    pub config: PathBuf,
    /// Output checkpoint directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Total optimiser steps (overrides train.steps of the config).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Samples per step (overrides train.batch).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Seed of initialisation, batching and noise (overrides train.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Continue the run saved in --out (same config; --steps may extend it).
    #[arg(long)]
    pub resume: bool,
    /// Write the step-0 checkpoint (vocabulary, rest frame, graph buffers, seeded initial weights,
    /// zero optimiser moments) and stop: the start of a run another trainer (train/, PyTorch)
    /// continues with its --resume.
    #[arg(long, conflicts_with = "resume")]
    pub init_only: bool,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    // candle's pool busy-waits on a small CPU and glibc re-faults its buffers every step: one
    // thread and the malloc tunables train several times faster there (docs/PERFORMANCE.md,
    // "Training defaults"). Set either variable to choose otherwise.
    process::rerun_with_defaults(
        &[
            ("RAYON_NUM_THREADS", "1"),
            ("GLIBC_TUNABLES", process::MALLOC_TUNABLES),
        ],
        "train",
    )?;
    let mut config = Config::load(&args.config)?;
    if let Some(s) = args.steps {
        config.train.steps = s;
    }
    anyhow::ensure!(
        config.train.steps > 0 || args.init_only,
        "--steps 0 trains nothing, so no checkpoint would be written; --init-only writes the \
         step-0 checkpoint"
    );
    if let Some(b) = args.batch {
        anyhow::ensure!(b > 0, "--batch must be positive");
        config.train.batch = b;
    }
    if let Some(s) = args.seed {
        config.train.seed = s;
    }
    let data = load_dataset(&args.data)?;
    // Stated before the first step, so a slow run can be told why (or that it is as fast as set).
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_default();
    let tuned = std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t == process::MALLOC_TUNABLES);
    eprintln!(
        "train: RAYON_NUM_THREADS={threads}, glibc malloc {}",
        if tuned {
            "tuned for candle (GLIBC_TUNABLES)"
        } else {
            "as GLIBC_TUNABLES sets it"
        }
    );
    let state = train::train(
        &data,
        &config,
        &args.out,
        Options {
            resume: args.resume,
            stop_after: None,
            progress: true,
            init_only: args.init_only,
        },
    )?;
    if args.init_only {
        println!(
            "step-0 checkpoint of {} in {}",
            args.config.display(),
            args.out.display()
        );
        return Ok(());
    }
    let last_dev = state.dev_curve.last().map(|&(_, l)| l).unwrap_or(f32::NAN);
    println!(
        "trained {} steps in {:.0} s; dev loss {last_dev:.5} (best {:.5}); checkpoint in {}",
        state.step,
        state.seconds,
        state.best_dev.unwrap_or(f32::NAN),
        args.out.display()
    );
    Ok(())
}
