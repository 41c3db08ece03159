//! `bench train`: seconds per optimiser step of candle training, on the batches a run would see.
//!
//! The model is freshly initialised from the config; steps `start..start + warmup` run untimed,
//! then `start + warmup..` are timed one by one with `Instant` (batch building, self-feeding,
//! forward, backward and AdamW: all of [`crate::train::train_step`]). The PyTorch side of the same
//! table is `python -m stgt_train.bench`, which runs the same steps of the same config.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::dataset::Dataset;
use crate::model::Config;
use crate::train::{initialise, train_step};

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

/// Times `steps` optimiser steps of a fresh model of `config` (the file `config_path`) on `data`,
/// after the untimed steps `start..start + warmup`.
pub fn measure(
    data: &Dataset,
    config: &Config,
    config_path: &Path,
    start: usize,
    warmup: usize,
    steps: usize,
) -> anyhow::Result<TrainReport> {
    let (model, mut adam) = initialise(data, config)?;
    let first = start + warmup;
    for step in start..first {
        train_step(&model, &mut adam, &data.train, &config.train, step)?;
    }
    let mut seconds = Vec::with_capacity(steps);
    for step in first..first + steps {
        let t = Instant::now();
        train_step(&model, &mut adam, &data.train, &config.train, step)?;
        seconds.push(t.elapsed().as_secs_f64());
    }
    let mut sorted = seconds.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(TrainReport {
        config: config_path.display().to_string(),
        steps: (first..first + steps).collect(),
        median: sorted[sorted.len() / 2],
        seconds,
        threads: candle_core::utils::get_num_threads(),
    })
}
