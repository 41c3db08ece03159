//! `bench train`: seconds per optimiser step of candle training, on the batches a run would see.
//!
//! The model is freshly initialised from the config; steps `start..start + warmup` run untimed,
//! then `start + warmup..` are timed one by one with `Instant` (batch building, self-feeding,
//! forward, backward and AdamW: all of [`crate::train::train_step`]). The PyTorch side of the same
//! table is `python -m stgt_train.bench`, which runs the same steps of the same config.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::model::Config;
use crate::train::{initialise, load_dataset, train_step};

/// Arguments of `bench train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Data set directory (as for `train`).
    #[arg(long)]
    pub data: PathBuf,
    /// Model and training config JSON.
    #[arg(long)]
    pub config: PathBuf,
    /// First step of the run whose batch (and self-feeding share) is used.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Untimed warm-up steps.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 8)]
    pub steps: usize,
    /// Print one JSON object instead of a line.
    #[arg(long)]
    pub json: bool,
}

/// What `bench train` measured.
#[derive(Debug, Serialize)]
pub struct TrainReport {
    /// The config file.
    pub config: String,
    /// The steps timed.
    pub steps: Vec<usize>,
    /// Wall seconds of each timed step.
    pub seconds: Vec<f64>,
    /// Median of `seconds`.
    pub median: f64,
    /// Threads of candle's CPU pool (`RAYON_NUM_THREADS`).
    pub threads: usize,
}

/// Runs the benchmark.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.steps > 0, "--steps must be positive");
    let config = Config::load(&args.config)?;
    let data = load_dataset(&args.data)?;
    anyhow::ensure!(
        !data.train.is_empty(),
        "{}: no training samples",
        args.data.display()
    );
    let (model, mut adam) = initialise(&data, &config)?;
    let first = args.start + args.warmup;
    for step in args.start..first {
        train_step(&model, &mut adam, &data.train, &config.train, step)?;
    }
    let mut seconds = Vec::with_capacity(args.steps);
    for step in first..first + args.steps {
        let t = Instant::now();
        train_step(&model, &mut adam, &data.train, &config.train, step)?;
        seconds.push(t.elapsed().as_secs_f64());
    }
    let mut sorted = seconds.clone();
    sorted.sort_by(f64::total_cmp);
    let report = TrainReport {
        config: args.config.display().to_string(),
        steps: (first..first + args.steps).collect(),
        median: sorted[sorted.len() / 2],
        seconds,
        threads: candle_core::utils::get_num_threads(),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{}: candle {:.3} s per step (median of {}, steps {}..{}, {} thread(s))",
            report.config,
            report.median,
            args.steps,
            first,
            first + args.steps,
            report.threads
        );
    }
    Ok(())
}
