//! Kernel tests: every SIMD kernel against the scalar reference (bit-identical), the reference
//! against hand-computed values and against a plain f32 twin with named tolerances (candle
//! `quantized_tests.rs` style), and the overflow bound at its limit.

use super::*;

/// Reduction lengths that hit every edge of the SIMD bodies: below, at and around 16 and 64.
const ODD_COLS: [usize; 9] = [0, 1, 3, 17, 63, 64, 65, 511, 1000];

/// Fixed-seed test inputs (over [`crate::hash::SplitMix64`]) so failures reproduce.
struct Rng(crate::hash::SplitMix64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn i8(&mut self) -> i8 {
        self.next() as i8
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    /// Uniform in [−1, 1).
    fn unit(&mut self) -> f32 {
        ((self.next() >> 40) as f32 / (1u64 << 23) as f32) - 1.0
    }
    /// Approximately standard normal (sum of four uniforms, rescaled).
    fn normal(&mut self) -> f32 {
        (self.unit() + self.unit() + self.unit() + self.unit()) * 0.866
    }
}

fn available_simd() -> Vec<Kernel> {
    let ks: Vec<Kernel> = Kernel::ALL
        .into_iter()
        .filter(|&k| k != Kernel::Scalar && k.is_available())
        .collect();
    eprintln!("SIMD kernels available here: {ks:?}");
    ks
}

#[test]
fn hand_computed_matvec() {
    // W = [[1, 2], [−3, 4]], x = [10, −20]: acc = [−30, −110]. Power-of-two scales keep it exact:
    // row 0: −30 · (0.5 · 0.125) + 1 = −0.875; row 1: −110 · (0.25 · 0.125) = −3.4375.
    let w = [1i8, 2, -3, 4];
    let s = [0.5f32, 0.25];
    let m = QMatrix::new(&w, Scales::PerChannel(&s), 2, 2).unwrap();
    for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
        let mut y = [0f32; 2];
        matvec_with(k, &m, &[10, -20], 0.125, Some(&[1.0, 0.0]), &mut y).unwrap();
        assert_eq!(y, [-0.875, -3.4375], "{k:?}");
        matvec_with(k, &m, &[10, -20], 0.125, None, &mut y).unwrap();
        assert_eq!(y, [-1.875, -3.4375], "{k:?}");
    }
}

#[test]
fn simd_matches_scalar_bit_for_bit() {
    let kernels = available_simd();
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0001));
    for &cols in &ODD_COLS {
        for _ in 0..6 {
            let rows = 1 + rng.below(13);
            let tokens = 1 + rng.below(9);
            let w: Vec<i8> = (0..rows * cols).map(|_| rng.i8()).collect();
            let x: Vec<i8> = (0..tokens * cols).map(|_| rng.i8()).collect();
            let s: Vec<f32> = (0..rows).map(|_| rng.unit().abs() * 0.01 + 1e-4).collect();
            let b: Vec<f32> = (0..rows).map(|_| rng.normal()).collect();
            let m = QMatrix::new(&w, Scales::PerChannel(&s), rows, cols).unwrap();
            let mut want = vec![0f32; tokens * rows];
            matmul_scalar(&m, &x, tokens, 0.037, Some(&b), &mut want).unwrap();
            // Integer twin of the reference itself: i64 sums, no possible overflow.
            for t in 0..tokens {
                for o in 0..rows {
                    let acc: i64 = (0..cols)
                        .map(|j| i64::from(w[o * cols + j]) * i64::from(x[t * cols + j]))
                        .sum();
                    let y = acc as i32 as f32 * (s[o] * 0.037) + b[o];
                    assert_eq!(want[t * rows + o].to_bits(), y.to_bits());
                }
            }
            // File-byte weights give the same result as i8 weights.
            let wb: Vec<u8> = w.iter().map(|&v| v as u8).collect();
            let mb = QMatrix::new(&wb, Scales::PerChannel(&s), rows, cols).unwrap();
            for &k in &kernels {
                let mut got = vec![0f32; tokens * rows];
                matmul_with(k, &m, &x, tokens, 0.037, Some(&b), &mut got).unwrap();
                let same = got
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{k:?} rows {rows} cols {cols} tokens {tokens}");
                matmul_with(k, &mb, &x, tokens, 0.037, Some(&b), &mut got).unwrap();
                let same = got
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(
                    same,
                    "{k:?} (u8 weights) rows {rows} cols {cols} tokens {tokens}"
                );
                let mut v = vec![0f32; rows];
                matvec_with(k, &m, &x[..cols], 0.037, Some(&b), &mut v).unwrap();
                let same = v.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{k:?} matvec rows {rows} cols {cols}");
            }
        }
    }
}

#[test]
fn accumulator_bound_at_max_in() {
    // The extreme dot products over MAX_IN terms: (−128)·(−128)·2^16 = 2^30 and
    // (−128)·127·2^16 = −2^30 + 2^23. Both must come out exact on every kernel.
    let w = vec![-128i8; MAX_IN];
    for (xv, acc) in [(-128i8, 1i64 << 30), (127, -(1i64 << 30) + (1 << 23))] {
        let x = vec![xv; MAX_IN];
        let m = QMatrix::new(&w, Scales::PerTensor(1.0), 1, MAX_IN).unwrap();
        for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
            let mut y = [0f32];
            matvec_with(k, &m, &x, 1.0, None, &mut y).unwrap();
            assert_eq!(y[0], acc as f32, "{k:?}");
        }
    }
}

#[test]
fn argument_errors() {
    let w = [0i8; 6];
    let m = QMatrix::new(&w, Scales::PerTensor(1.0), 2, 3).unwrap();
    for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
        let mut y = [0f32; 2];
        assert_eq!(
            matvec_with(k, &m, &[0; 2], 1.0, None, &mut y),
            Err(Error::LengthMismatch {
                expected: 3,
                actual: 2
            })
        );
        assert_eq!(
            matvec_with(k, &m, &[0; 3], 1.0, None, &mut y[..1]),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 1
            })
        );
        assert_eq!(
            matvec_with(k, &m, &[0; 3], 1.0, Some(&[0.0; 3]), &mut y),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 3
            })
        );
        let mut y4 = [0f32; 4];
        assert_eq!(
            matmul_with(k, &m, &[0; 6], 3, 1.0, None, &mut y4),
            Err(Error::LengthMismatch {
                expected: 9,
                actual: 6
            })
        );
    }
    for k in Kernel::ALL.into_iter().filter(|k| !k.is_available()) {
        let mut y = [0f32; 2];
        assert_eq!(
            matvec_with(k, &m, &[0; 3], 1.0, None, &mut y),
            Err(Error::KernelUnavailable)
        );
    }
}

/// RMS of (W8A8 − f32) over RMS of the f32 output, for N(0,1)-like weights and activations with
/// max-abs scales; measured 0.007–0.011 for `in ≥ 64` here (seeded), the bound leaves headroom.
const MATVEC_REL_RMS_TOL: f32 = 0.02;
/// Slack on the worst-case bound for f32 rounding of the reference and the epilogue.
const MATVEC_BOUND_SLACK: f32 = 1e-4;

#[test]
fn w8a8_matches_f32_twin() {
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0002));
    for &(rows, cols) in &[
        (1, 1),
        (7, 3),
        (16, 17),
        (64, 64),
        (33, 65),
        (64, 511),
        (8, 2048),
    ] {
        let wf: Vec<f32> = (0..rows * cols).map(|_| rng.normal() * 0.1).collect();
        let xf: Vec<f32> = (0..cols).map(|_| rng.normal()).collect();
        let bias: Vec<f32> = (0..rows).map(|_| rng.normal()).collect();
        let mut wq = vec![0i8; rows * cols];
        let mut ws = vec![0f32; rows];
        quantize_per_channel(&wf, rows, cols, &mut wq, &mut ws).unwrap();
        let x_scale = xf.iter().fold(0f32, |m, v| m.max(v.abs())) / 127.0;
        let mut xq = vec![0i8; cols];
        quantize(&xf, x_scale, &mut xq).unwrap();
        let m = QMatrix::new(&wq, Scales::PerChannel(&ws), rows, cols).unwrap();
        let mut y = vec![0f32; rows];
        matvec(&m, &xq, x_scale, Some(&bias), &mut y).unwrap();

        let (mut err2, mut ref2) = (0f64, 0f64);
        for o in 0..rows {
            let row = &wf[o * cols..(o + 1) * cols];
            let want: f64 = row
                .iter()
                .zip(&xf)
                .map(|(&a, &b)| f64::from(a) * f64::from(b))
                .sum::<f64>()
                + f64::from(bias[o]);
            // |Δ| ≤ Σ |w|·e_x + |x|·e_w + e_w·e_x with e = scale / 2 (round to nearest).
            let (ew, ex) = (f64::from(ws[o]) / 2.0, f64::from(x_scale) / 2.0);
            let bound: f64 = row
                .iter()
                .zip(&xf)
                .map(|(&a, &b)| f64::from(a).abs() * ex + f64::from(b).abs() * ew + ew * ex)
                .sum();
            let err = (f64::from(y[o]) - want).abs();
            let slack = f64::from(MATVEC_BOUND_SLACK) * (1.0 + want.abs());
            assert!(
                err <= bound + slack,
                "{rows}×{cols} row {o}: {err} > {bound}"
            );
            err2 += err * err;
            ref2 += (want - f64::from(bias[o])).powi(2);
        }
        let rel = (err2 / ref2.max(1e-30)).sqrt() as f32;
        eprintln!("{rows}×{cols}: relative RMS error {rel:.4}");
        if cols >= 64 {
            assert!(rel < MATVEC_REL_RMS_TOL, "{rows}×{cols}: {rel}");
        }
    }
}

/// LayerNorm, softmax, sigmoid and GELU against f64 twins.
const GLUE_ABS_TOL: f32 = 2e-6;

#[test]
fn glue_matches_f64_twins() {
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0003));
    for &n in &[1usize, 3, 17, 64, 511] {
        let x: Vec<f32> = (0..n).map(|_| rng.normal() * 3.0 + 0.5).collect();
        let g: Vec<f32> = (0..n).map(|_| 1.0 + 0.1 * rng.normal()).collect();
        let b: Vec<f32> = (0..n).map(|_| 0.1 * rng.normal()).collect();
        let mut y = vec![0f32; n];
        layer_norm(&x, &g, &b, LAYER_NORM_EPS, &mut y).unwrap();
        let mean = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
        let var = x
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        let inv = 1.0 / (var + f64::from(LAYER_NORM_EPS)).sqrt();
        for i in 0..n {
            let want = (f64::from(x[i]) - mean) * inv * f64::from(g[i]) + f64::from(b[i]);
            // Relative to the output's magnitude: |y| reaches ~√n for n = 1 outliers.
            let tol = f64::from(GLUE_ABS_TOL) * (1.0 + want.abs()) * 4.0;
            assert!((f64::from(y[i]) - want).abs() <= tol, "LN n={n} i={i}");
        }

        let mut p = x.clone();
        softmax_in_place(&mut p);
        let max = x.iter().map(|&v| f64::from(v)).fold(f64::MIN, f64::max);
        let z: f64 = x.iter().map(|&v| (f64::from(v) - max).exp()).sum();
        for i in 0..n {
            let want = (f64::from(x[i]) - max).exp() / z;
            assert!(
                (f64::from(p[i]) - want).abs() <= f64::from(GLUE_ABS_TOL),
                "softmax n={n}"
            );
        }

        for &v in &x {
            let s = 1.0 / (1.0 + (-f64::from(v)).exp());
            assert!((f64::from(sigmoid(v)) - s).abs() <= f64::from(GLUE_ABS_TOL));
            let gel = 0.5 * f64::from(v) * (1.0 + libm::erf(f64::from(v) / 2f64.sqrt()));
            let tol = f64::from(GLUE_ABS_TOL) * (1.0 + gel.abs());
            assert!((f64::from(gelu(v)) - gel).abs() <= tol, "gelu({v})");
        }
    }
}

#[test]
fn quantize_dequantize_round_trip_error() {
    // |x − deq(q(x))| ≤ scale / 2 inside the range, and saturates outside it.
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0004));
    let x: Vec<f32> = (0..1000).map(|_| rng.normal() * 2.0).collect();
    let scale = 4.0 / 127.0;
    let mut q = vec![0i8; x.len()];
    let mut back = vec![0f32; x.len()];
    quantize(&x, scale, &mut q).unwrap();
    dequantize(&q, scale, &mut back).unwrap();
    for (&a, &b) in x.iter().zip(&back) {
        if a.abs() <= 127.0 * scale {
            assert!((a - b).abs() <= scale / 2.0 * (1.0 + 1e-5), "{a} → {b}");
        } else {
            assert_eq!(b.abs(), 127.0 * scale);
        }
    }
}

/// The golden mechanism of the crate's integration tests (a committed file in `tests/goldens/`).
#[path = "../../tests/golden/mod.rs"]
mod golden;

#[test]
fn pipeline_golden_is_stable() {
    // One decoder-like step: LayerNorm → quantise → 64×64 W8A8 over 50 tokens → ReLU → gate → softmax.
    let (d, tokens) = (64, 50);
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0006));
    let x: Vec<f32> = (0..tokens * d).map(|_| rng.normal() * 2.0 + 0.3).collect();
    let wf: Vec<f32> = (0..d * d).map(|_| rng.normal() * 0.125).collect();
    let bias: Vec<f32> = (0..d).map(|_| rng.normal() * 0.1).collect();
    let (gamma, beta) = (vec![1.0f32; d], vec![0.0f32; d]);
    let mut wq = vec![0i8; d * d];
    let mut ws = vec![0f32; d];
    quantize_per_channel(&wf, d, d, &mut wq, &mut ws).unwrap();
    let m = QMatrix::new(&wq, Scales::PerChannel(&ws), d, d).unwrap();
    let mut h = vec![0f32; tokens * d];
    for (xt, ht) in x.chunks(d).zip(h.chunks_mut(d)) {
        layer_norm(xt, &gamma, &beta, LAYER_NORM_EPS, ht).unwrap();
    }
    let mut q = vec![0i8; tokens * d];
    quantize(&h, 4.0 / 127.0, &mut q).unwrap();
    // The hash must not change between debug and release, runs, kernels or targets
    // (docs/DESIGN.md §5); it changes only when a numeric rule here changes on purpose.
    let mut hashes = Vec::new();
    for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
        let mut y = vec![0f32; tokens * d];
        matmul_with(k, &m, &q, tokens, 4.0 / 127.0, Some(&bias), &mut y).unwrap();
        relu_in_place(&mut y);
        let mut g = y.clone();
        sigmoid_in_place(&mut g);
        let mut z: Vec<f32> = y.iter().zip(&g).map(|(a, b)| gelu(a * b)).collect();
        for row in z.chunks_mut(d) {
            softmax_in_place(row);
        }
        let hash = golden::hash_f32s(y.iter().copied())
            ^ golden::hash_f32s(z.iter().copied()).rotate_left(1);
        hashes.push((k, hash));
    }
    let (_, scalar) = hashes[0];
    for &(k, hash) in &hashes {
        assert_eq!(hash, scalar, "{k:?} differs from the scalar kernel");
    }
    golden::check("quant_pipeline.txt", &format!("pipeline {scalar:016x}\n"));
}

#[test]
fn accumulating_product_adds_exactly_what_the_plain_product_writes() {
    let (rows, cols, tokens) = (5, 7, 3);
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    let w: Vec<i8> = (0..rows * cols)
        .map(|i| (i * 29 % 255) as u8 as i8)
        .collect();
    let s: Vec<f32> = (0..rows).map(|r| 0.01 * (r + 1) as f32).collect();
    #[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
    let x: Vec<i8> = (0..tokens * cols)
        .map(|i| (i * 53 % 255) as u8 as i8)
        .collect();
    let m = QMatrix::new(&w, Scales::PerChannel(&s), rows, cols).unwrap();
    let mut plain = vec![0f32; rows * tokens];
    matmul_scalar(&m, &x, tokens, 0.5, None, &mut plain).unwrap();
    let start: Vec<f32> = (0..rows * tokens).map(|i| i as f32 * 0.25).collect();
    let mut acc = start.clone();
    matmul_accumulate_scalar(&m, &x, tokens, 0.5, &mut acc).unwrap();
    for ((a, p), s0) in acc.iter().zip(&plain).zip(&start) {
        assert_eq!(a.to_bits(), (s0 + p).to_bits());
    }
    assert_eq!(
        matmul_accumulate_scalar(&m, &x[1..], tokens, 0.5, &mut acc),
        Err(Error::LengthMismatch {
            expected: tokens * cols,
            actual: tokens * cols - 1
        })
    );
}

#[test]
fn every_kernel_accumulates_like_the_scalar_kernel() {
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0002));
    for &cols in &ODD_COLS {
        let (rows, tokens) = (1 + rng.below(9), 1 + rng.below(5));
        // The extremes of int8, −128 included, alongside random values.
        let w: Vec<i8> = (0..rows * cols)
            .map(|i| if i % 5 == 0 { -128 } else { rng.i8() })
            .collect();
        let x: Vec<i8> = (0..tokens * cols)
            .map(|i| match i % 7 {
                0 => -128,
                1 => 127,
                _ => rng.i8(),
            })
            .collect();
        let s: Vec<f32> = (0..rows).map(|_| rng.unit().abs() * 0.01 + 1e-4).collect();
        let m = QMatrix::new(&w, Scales::PerChannel(&s), rows, cols).unwrap();
        let start: Vec<f32> = (0..rows * tokens).map(|_| rng.normal()).collect();
        // One scale per token, as the residual pass has them.
        let xs: Vec<f32> = (0..tokens)
            .map(|_| rng.unit().abs() * 0.05 + 1e-4)
            .collect();
        let mut want = start.clone();
        matmul_accumulate_scalar(&m, &x, tokens, XScale::Token(&xs), &mut want).unwrap();
        for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
            let mut got = start.clone();
            matmul_accumulate_with(k, &m, &x, tokens, XScale::Token(&xs), &mut got).unwrap();
            let same = got
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{k:?} rows {rows} cols {cols} tokens {tokens}");
        }
    }
}

#[test]
fn per_token_scales_are_each_tokens_own_product_on_every_kernel() {
    let mut rng = Rng(crate::hash::SplitMix64::new(0x5167_0003));
    for &cols in &ODD_COLS {
        let (rows, tokens) = (1 + rng.below(11), 1 + rng.below(9));
        let w: Vec<i8> = (0..rows * cols).map(|_| rng.i8()).collect();
        let x: Vec<i8> = (0..tokens * cols)
            .map(|i| if i % 11 == 0 { -128 } else { rng.i8() })
            .collect();
        let s: Vec<f32> = (0..rows).map(|_| rng.unit().abs() * 0.01 + 1e-4).collect();
        let b: Vec<f32> = (0..rows).map(|_| rng.normal()).collect();
        let xs: Vec<f32> = (0..tokens)
            .map(|_| rng.unit().abs() * 0.05 + 1e-4)
            .collect();
        let m = QMatrix::new(&w, Scales::PerChannel(&s), rows, cols).unwrap();
        // The reference: token by token through the scalar kernel with that token's scale.
        let mut want = vec![0f32; tokens * rows];
        for t in 0..tokens {
            let (xt, yt) = (
                &x[t * cols..(t + 1) * cols],
                &mut want[t * rows..(t + 1) * rows],
            );
            matvec_scalar(&m, xt, xs[t], Some(&b), yt).unwrap();
        }
        for k in Kernel::ALL.into_iter().filter(|k| k.is_available()) {
            let mut got = vec![0f32; tokens * rows];
            matmul_with(k, &m, &x, tokens, XScale::Token(&xs), Some(&b), &mut got).unwrap();
            let same = got
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{k:?} rows {rows} cols {cols} tokens {tokens}");
            // A scale list that is not one per token is refused, never read past.
            let short = XScale::Token(&xs[1..]);
            assert_eq!(
                matmul_with(k, &m, &x, tokens, short, Some(&b), &mut got),
                Err(Error::LengthMismatch {
                    expected: tokens,
                    actual: tokens - 1
                })
            );
        }
    }
}

#[test]
fn best_is_native() {
    assert!(Kernel::best().is_native());
    assert!(Kernel::Scalar.is_native());
    // Off Arm the DSP kernel is the emulated twin the tests run, never the one chosen.
    if !cfg!(target_arch = "arm") {
        assert!(Kernel::ArmDsp.is_available() && !Kernel::ArmDsp.is_native());
    }
}
