//! The design card's `micromath` and `fixed`, counted against the core's own code on the
//! Cortex-M7 (issue 23: keep what wins). Per value, instructions under QEMU `-icount shift=0`:
//!
//! - `1 / √x` for a normal's length: `stgt_core::math::sqrt` (`VSQRT.F32`) and a division,
//!   against micromath's `invsqrt` and its `sqrt` (both approximations; their worst relative
//!   error over the inputs is printed);
//! - the four-influence blend of 3 × 4 bone matrices at the heart of skinning, in f32 (as
//!   `stgt_core::skin` does it) and in `fixed`'s I16F16 (what fixed-point skinning would do).
#![no_std]
#![no_main]

use core::fmt::Write;
use core::hint::black_box;

use fixed::types::I16F16;
use micromath::F32Ext;
use stgt_m7::cm::{self, Semihost};

stgt_m7::entry!(main);

/// Values per measurement.
const N: usize = 4096;

/// Ticks `f` takes.
fn ticks(f: impl FnOnce()) -> u32 {
    let t0 = cm::systick();
    f();
    cm::elapsed(t0, cm::systick())
}

/// The worst relative error of `got` against `want`.
fn worst(got: &[f32], want: &[f32]) -> f32 {
    got.iter()
        .zip(want)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f32::max)
}

/// The four-influence blend `Σ wᵢ Mᵢ` of 3 × 4 matrices, in any number type.
fn blend<T: Copy + core::ops::Add<Output = T> + core::ops::Mul<Output = T>>(
    m: &[[[T; 4]; 3]; 4],
    w: &[T; 4],
    zero: T,
) -> [[T; 4]; 3] {
    let mut a = [[zero; 4]; 3];
    for (mi, &wi) in m.iter().zip(w) {
        for (ar, mr) in a.iter_mut().zip(mi) {
            for (x, &v) in ar.iter_mut().zip(mr) {
                *x = *x + wi * v;
            }
        }
    }
    a
}

/// Called by the reset handler `stgt_m7::entry!` writes; the return value is the exit status.
fn main() -> i32 {
    cm::systick_start();
    let cal = ticks(|| cm::known_loop(1_000_000));
    let per = |t: u32| u64::from(t) * 2_000_000 / u64::from(cal.max(1)) / N as u64;
    let mut xs = [0f32; N];
    for (i, x) in xs.iter_mut().enumerate() {
        *x = 0.001 + i as f32 * 0.37;
    }
    let (mut exact, mut out) = ([0f32; N], [0f32; N]);
    let hardware = per(ticks(|| {
        for (o, &x) in exact.iter_mut().zip(&xs) {
            *o = 1.0 / stgt_core::math::sqrt(black_box(x));
        }
    }));
    let invsqrt = per(ticks(|| {
        for (o, &x) in out.iter_mut().zip(&xs) {
            *o = black_box(x).invsqrt();
        }
    }));
    let invsqrt_err = worst(&out, &exact);
    let sqrt = per(ticks(|| {
        for (o, &x) in out.iter_mut().zip(&xs) {
            *o = 1.0 / black_box(x).sqrt();
        }
    }));
    let sqrt_err = worst(&out, &exact);

    let m = [[[0.5f32, 0.25, -0.125, 0.01]; 3]; 4];
    let w = [0.4f32, 0.3, 0.2, 0.1];
    let (mq, wq) = (
        m.map(|b| b.map(|r| r.map(I16F16::from_num))),
        w.map(I16F16::from_num),
    );
    let float = per(ticks(|| {
        for _ in 0..N {
            black_box(blend(black_box(&m), black_box(&w), 0.0));
        }
    }));
    let fixed = per(ticks(|| {
        for _ in 0..N {
            black_box(blend(black_box(&mq), black_box(&wq), I16F16::ZERO));
        }
    }));
    let _ = writeln!(
        Semihost,
        "stgt-m7-alternatives: instructions per value: 1/sqrt with VSQRT {hardware} (exact), \
         micromath invsqrt {invsqrt} (worst relative error {invsqrt_err:.1e}), 1/micromath sqrt \
         {sqrt} ({sqrt_err:.1e}); four-influence 3x4 blend: f32 {float}, fixed I16F16 {fixed}"
    );
    0
}
