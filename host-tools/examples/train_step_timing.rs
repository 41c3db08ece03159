//! Time per training step (forward, backward, AdamW) of a config on synthetic data shaped like the
//! fingerspelling corpus. Usage:
//! `cargo run --release -p host-tools --example train_step_timing -- CONFIG FPS BATCH [STEPS]`

use std::time::Instant;

use candle_core::Device;
use host_tools::model::adam::AdamW;
use host_tools::model::{Buffers, Config, Stgt};
use host_tools::train::{
    LossWeights, batch_indices, learning_rate, loss, make_batch, synthetic, vocabulary,
};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() >= 4,
        "usage: train_step_timing CONFIG FPS BATCH [STEPS]"
    );
    let config = Config::load(std::path::Path::new(&args[1]))?;
    let fps: f32 = args[2].parse()?;
    let batch: usize = args[3].parse()?;
    let steps: usize = args.get(4).map_or(Ok(5), |s| s.parse())?;
    // Words of 5–10 letters at 0.5–1 s per letter, as the DGS corpus.
    let data = synthetic(1, 200, fps, 5..=10, 0.5..=1.0);
    let mean_frames =
        data.train.iter().map(|s| s.frames.len()).sum::<usize>() as f64 / data.train.len() as f64;
    let dev = Device::Cpu;
    let tc = &config.train;
    let model = Stgt::new(
        &config.model,
        vocabulary(&data.train),
        Buffers::from_graph(&config.model, &dev)?,
        1,
        &dev,
    )?;
    let mut adam = AdamW::new(model.store().vars(), tc.weight_decay)?;
    println!(
        "params {}  fps {fps}  mean frames {mean_frames:.1}  batch {batch}",
        model.store().count()
    );
    let mut times = Vec::new();
    for step in 0..=steps {
        let idx = batch_indices(&data.train, batch, 1, step);
        let samples: Vec<_> = idx.iter().map(|&i| &data.train[i]).collect();
        let t0 = Instant::now();
        let b = make_batch(&model, &samples, tc.max_frames, None)?;
        let (l, _) = loss(&model, &b, LossWeights::of(tc))?;
        let t1 = Instant::now();
        let grads = l.backward()?;
        adam.step(&grads, learning_rate(step, 100, 1e-3, 1e-4, 10))?;
        let t2 = Instant::now();
        let frames = samples.iter().map(|s| s.frames.len()).max().unwrap_or(0);
        println!(
            "step {step}: T {frames:3}  fwd {:.2} s  bwd+adam {:.2} s  loss {:.4}",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            l.to_scalar::<f32>()?
        );
        if step > 0 {
            times.push((t2 - t0).as_secs_f64()); // step 0 is warm-up
        }
    }
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    println!("mean step {mean:.2} s over {} steps", times.len());
    Ok(())
}
