//! Int8 matrix-vector throughput of stgt-core's kernels (scalar reference, AVX2, AVX-512 VNNI)
//! against a plain f32 loop and candle's f32 matmul, at the decoder's layer shapes.
//!
//! Throughput is reported in elements per second with one element = one multiply-accumulate, so
//! criterion's `Gelem/s` reads as GMAC/s. Shapes are `[out × in]`; 512×2048 is the paper config's
//! second FFN layer. Run:
//! `cargo bench -p host-tools --features float --bench quant -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use candle_core::{Device, Tensor};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use stgt_core::quant::{
    Kernel, QMatrix, Scales, matmul_with, matvec_with, quantize, quantize_per_channel,
};

/// Deterministic pseudo-random values in [−1, 1) (the values do not affect integer speed).
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 40) as f32 / (1u64 << 23) as f32) - 1.0
        })
        .collect()
}

/// The plain f32 twin: one sequential sum per row, as a portable loop compiles (no reassociation,
/// so the compiler cannot vectorise the reduction).
fn matvec_f32(w: &[f32], x: &[f32], bias: &[f32], out: &mut [f32]) {
    for ((row, y), b) in w.chunks_exact(x.len()).zip(out.iter_mut()).zip(bias) {
        let mut acc = 0.0f32;
        for (a, v) in row.iter().zip(x) {
            acc += a * v;
        }
        *y = acc + b;
    }
}

struct Layer {
    rows: usize,
    cols: usize,
    wf: Vec<f32>,
    xf: Vec<f32>,
    bias: Vec<f32>,
    wq: Vec<i8>,
    ws: Vec<f32>,
    xq: Vec<i8>,
    x_scale: f32,
}

impl Layer {
    fn new(rows: usize, cols: usize, tokens: usize) -> Self {
        let wf = values(rows * cols, 1);
        let xf = values(tokens * cols, 2);
        let bias = values(rows, 3);
        let mut wq = vec![0i8; rows * cols];
        let mut ws = vec![0f32; rows];
        quantize_per_channel(&wf, rows, cols, &mut wq, &mut ws).expect("shapes match");
        let x_scale = 1.0 / 127.0;
        let mut xq = vec![0i8; xf.len()];
        quantize(&xf, x_scale, &mut xq).expect("shapes match");
        Self {
            rows,
            cols,
            wf,
            xf,
            bias,
            wq,
            ws,
            xq,
            x_scale,
        }
    }
}

fn kernels() -> Vec<Kernel> {
    let ks: Vec<Kernel> = Kernel::ALL
        .into_iter()
        // Native only: off Arm the DSP kernel is the emulated test twin, not a speed.
        .filter(|k| k.is_native())
        .collect();
    eprintln!("kernels available: {ks:?}");
    ks
}

fn bench_matvec(c: &mut Criterion) {
    let ks = kernels();
    let mut g = c.benchmark_group("matvec");
    for (rows, cols) in [(64, 64), (256, 256), (512, 2048)] {
        let l = Layer::new(rows, cols, 1);
        let shape = format!("{rows}x{cols}");
        g.throughput(Throughput::Elements((rows * cols) as u64));
        let m = QMatrix::new(&l.wq, Scales::PerChannel(&l.ws), rows, cols).expect("shape");
        let mut y = vec![0f32; rows];
        for &k in &ks {
            g.bench_function(BenchmarkId::new(format!("int8-{k:?}"), &shape), |b| {
                b.iter(|| {
                    matvec_with(k, &m, black_box(&l.xq), l.x_scale, Some(&l.bias), &mut y)
                        .expect("shapes match");
                    black_box(&y);
                })
            });
        }
        g.bench_function(BenchmarkId::new("f32-plain", &shape), |b| {
            b.iter(|| {
                matvec_f32(black_box(&l.wf), black_box(&l.xf), &l.bias, &mut y);
                black_box(&y);
            })
        });
        let dev = Device::Cpu;
        let wt = Tensor::from_slice(&l.wf, (l.rows, l.cols), &dev).expect("tensor");
        let xt = Tensor::from_slice(&l.xf, (l.cols, 1), &dev).expect("tensor");
        let bt = Tensor::from_slice(&l.bias, (l.rows, 1), &dev).expect("tensor");
        g.bench_function(BenchmarkId::new("f32-candle", &shape), |b| {
            b.iter(|| {
                black_box(
                    wt.matmul(black_box(&xt))
                        .and_then(|y| y.add(&bt))
                        .expect("matmul"),
                )
            })
        });
    }
    g.finish();
}

/// The decoder's per-frame shape: 50 joint tokens through a d=64 projection.
fn bench_matmul(c: &mut Criterion) {
    let ks = kernels();
    let mut g = c.benchmark_group("matmul-50tok");
    let (rows, cols, tokens) = (64, 64, 50);
    let l = Layer::new(rows, cols, tokens);
    let m = QMatrix::new(&l.wq, Scales::PerChannel(&l.ws), rows, cols).expect("shape");
    let mut y = vec![0f32; rows * tokens];
    g.throughput(Throughput::Elements((rows * cols * tokens) as u64));
    for &k in &ks {
        g.bench_function(BenchmarkId::new(format!("int8-{k:?}"), "64x64"), |b| {
            b.iter(|| {
                matmul_with(
                    k,
                    &m,
                    black_box(&l.xq),
                    tokens,
                    l.x_scale,
                    Some(&l.bias),
                    &mut y,
                )
                .expect("shapes match");
                black_box(&y);
            })
        });
    }
    let dev = Device::Cpu;
    let wt = Tensor::from_slice(&l.wf, (rows, cols), &dev)
        .expect("tensor")
        .t()
        .expect("t");
    let xt = Tensor::from_slice(&l.xf, (tokens, cols), &dev).expect("tensor");
    let bt = Tensor::from_slice(&l.bias, rows, &dev).expect("tensor");
    g.bench_function(BenchmarkId::new("f32-candle", "64x64"), |b| {
        b.iter(|| {
            black_box(
                xt.matmul(black_box(&wt))
                    .and_then(|y| y.broadcast_add(&bt))
                    .expect("matmul"),
            )
        })
    });
    g.finish();
}

/// Activation quantisation of one decoder frame (50 tokens × d=64), which runs before every matmul.
fn bench_quantize(c: &mut Criterion) {
    let mut g = c.benchmark_group("quantize");
    let x = values(50 * 64, 4);
    let mut q = vec![0i8; x.len()];
    g.throughput(Throughput::Elements(x.len() as u64));
    g.bench_function("50x64", |b| {
        b.iter(|| {
            quantize(black_box(&x), 1.0 / 127.0, &mut q).expect("lengths match");
            black_box(&q);
        })
    });
    g.finish();
}

criterion_group!(benches, bench_matvec, bench_matmul, bench_quantize);
criterion_main!(benches);
