//! x86-64 SIMD tiles of the exact int8 dot product, and run-time CPU feature detection.
//!
//! The only module of stgt-core with `unsafe`. Each tile computes an `R × T` block of exact i32
//! dot products (R weight rows against T activation rows) over the common prefix of its slices;
//! the f32 epilogue stays in shared safe code, so results are bit-identical to
//! [`super::scalar`]. Intermediate i32 lane sums wrap (SIMD adds are modular), which is harmless:
//! the true dot product fits in i32 (module bound), and arithmetic mod 2^32 then returns it exactly.
//!
//! - AVX2: sign-extend both operands to i16 (`vpmovsxbw`) and `vpmaddwd`: each pair sum is at most
//!   `2 · 128 · 128 = 2^15` and lands in i32, exact for all int8 values including −128. (The
//!   `vpmaddubsw` u8×i8 route saturates its i16 pair sums and its sign trick breaks on −128.)
//! - AVX-512 VNNI: `vpdpbusd` multiplies unsigned by signed bytes into i32 without saturation.
//!   Weights are made unsigned by flipping the sign bit, `u = w ⊕ 0x80 = w + 128 ∈ [0, 255]`, so
//!   `Σ u·x = Σ w·x + 128·Σ x`; `Σ x` is one more `vpdpbusd` against a vector of ones per
//!   activation row, shared by all R rows of the tile, and subtracted at the end. Tails shorter
//!   than 64 bytes use zero-masked loads, so the zeros they bring in contribute nothing.
//!
//! Detection: `cpuid` leaves 1 and 7 for the instruction sets and `xgetbv` for the OS having
//! enabled the register state (XCR0), cached in an atomic. `is_x86_feature_detected!` is std-only.

#![allow(unsafe_code)]

use core::arch::x86_64::{
    __cpuid, __cpuid_count, __m256i, __m512i, _mm_add_epi32, _mm_extract_epi32, _mm_loadu_si128,
    _mm256_add_epi32, _mm256_castsi256_si128, _mm256_cvtepi8_epi16, _mm256_extracti128_si256,
    _mm256_hadd_epi32, _mm256_madd_epi16, _mm256_setzero_si256, _mm512_castsi512_si256,
    _mm512_dpbusd_epi32, _mm512_extracti64x4_epi64, _mm512_loadu_si512, _mm512_maskz_loadu_epi8,
    _mm512_set1_epi8, _mm512_setzero_si512, _mm512_xor_si512, _xgetbv,
};
use core::sync::atomic::{AtomicU8, Ordering};

use super::kernel::Tiler;
use super::matrix::Int8;
use super::scalar::dot;

/// Proof that AVX2 is usable on this CPU; only [`avx2`] constructs it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2(());

/// Proof that AVX-512 F, BW and VNNI are usable on this CPU; only [`avx512_vnni`] constructs it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx512Vnni(());

const DONE: u8 = 0x80;
const HAS_AVX2: u8 = 0x01;
const HAS_VNNI: u8 = 0x02;

/// Detection result, computed once: `cpuid` traps to the hypervisor on a VM and costs microseconds.
static FEATURES: AtomicU8 = AtomicU8::new(0);

fn features() -> u8 {
    let cached = FEATURES.load(Ordering::Relaxed);
    if cached & DONE != 0 {
        return cached;
    }
    // Racing first callers compute the same value; Relaxed is enough for an idempotent cache.
    let f = detect() | DONE;
    FEATURES.store(f, Ordering::Relaxed);
    f
}

#[target_feature(enable = "xsave")]
fn xcr0() -> u64 {
    // SAFETY: `xgetbv` with ECX = 0 is valid whenever the OS enabled XSAVE (CPUID.1:ECX.OSXSAVE),
    // which the only caller checks first; the `xsave` target feature is enabled on this function.
    unsafe { _xgetbv(0) }
}

fn detect() -> u8 {
    let bit = |reg: u32, n: u32| reg & (1 << n) != 0;
    let max_leaf = __cpuid(0).eax;
    if max_leaf < 7 {
        return 0;
    }
    let l1 = __cpuid(1);
    // OSXSAVE (27) means XGETBV works; AVX (28) is required for any VEX/EVEX state.
    if !bit(l1.ecx, 27) || !bit(l1.ecx, 28) {
        return 0;
    }
    // SAFETY: OSXSAVE was just checked, which is the precondition of `xcr0` (XGETBV enabled).
    let xcr0 = unsafe { xcr0() };
    let l7 = __cpuid_count(7, 0);
    let mut f = 0;
    // XCR0 bits 1 (SSE) and 2 (AVX upper halves) must be OS-enabled for 256-bit registers.
    if bit(l7.ebx, 5) && xcr0 & 0b110 == 0b110 {
        f |= HAS_AVX2;
    }
    // AVX-512 F (ebx 16), BW (ebx 30), VNNI (ecx 11); XCR0 bits 5–7 (opmask, ZMM0–15 upper halves,
    // ZMM16–31) enabled as well.
    if bit(l7.ebx, 16) && bit(l7.ebx, 30) && bit(l7.ecx, 11) && xcr0 & 0xE6 == 0xE6 {
        f |= HAS_VNNI;
    }
    f
}

/// The AVX2 token, if this CPU and OS support it.
pub(super) fn avx2() -> Option<Avx2> {
    (features() & HAS_AVX2 != 0).then_some(Avx2(()))
}

/// The AVX-512 VNNI token, if this CPU and OS support it.
pub(super) fn avx512_vnni() -> Option<Avx512Vnni> {
    (features() & HAS_VNNI != 0).then_some(Avx512Vnni(()))
}

/// Common length of all slices of a tile: the tiles read only that prefix, which keeps them in bounds.
fn common_len<W: Int8, const R: usize, const T: usize>(w: &[&[W]; R], x: &[&[i8]; T]) -> usize {
    let n = w.iter().map(|s| s.len()).min().unwrap_or(0);
    x.iter().map(|s| s.len()).fold(n, usize::min)
}

impl Tiler for Avx2 {
    fn tile<W: Int8, const R: usize, const T: usize>(
        self,
        w: [&[W]; R],
        x: [&[i8]; T],
    ) -> [[i32; T]; R] {
        // SAFETY: the token proves AVX2 is supported and enabled (only `avx2()` makes one).
        unsafe { tile_avx2(w, x) }
    }
}

impl Tiler for Avx512Vnni {
    fn tile<W: Int8, const R: usize, const T: usize>(
        self,
        w: [&[W]; R],
        x: [&[i8]; T],
    ) -> [[i32; T]; R] {
        // SAFETY: the token proves AVX-512 F/BW/VNNI are supported and enabled.
        unsafe { tile_vnni(w, x) }
    }
}

/// The 16 int8 of `s` from `off`, sign-extended to 16 × i16.
///
/// # Safety
///
/// `off + 16 ≤ s.len()`: all 16 bytes read must lie inside `s`. (AVX2 must be available, as for
/// every `avx2` function.)
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn load16<W: Int8>(s: &[W], off: usize) -> __m256i {
    // SAFETY: the caller guarantees `off + 16 ≤ s.len()`, so the 16 bytes read lie inside `s`; `W`
    // is a one-byte integer (sealed `Int8`), and `loadu` has no alignment requirement.
    let v = unsafe { _mm_loadu_si128(s.as_ptr().add(off).cast()) };
    _mm256_cvtepi8_epi16(v)
}

/// Lane sums of four vectors at once, `[Σa, Σb, Σc, Σd]`: three `vphaddd` and one 128-bit add
/// instead of four separate shuffle trees (the reductions dominate short rows).
#[target_feature(enable = "avx2")]
#[inline]
fn hsum4_256(a: __m256i, b: __m256i, c: __m256i, d: __m256i) -> [i32; 4] {
    let h = _mm256_hadd_epi32(_mm256_hadd_epi32(a, b), _mm256_hadd_epi32(c, d));
    let s = _mm_add_epi32(_mm256_castsi256_si128(h), _mm256_extracti128_si256::<1>(h));
    [
        _mm_extract_epi32::<0>(s),
        _mm_extract_epi32::<1>(s),
        _mm_extract_epi32::<2>(s),
        _mm_extract_epi32::<3>(s),
    ]
}

/// `out[i] = Σ lanes of v[i]`, four at a time.
#[target_feature(enable = "avx2")]
#[inline]
fn hsum_all_256(v: &[__m256i], out: &mut [i32]) {
    let z = _mm256_setzero_si256();
    for (o, c) in out.chunks_mut(4).zip(v.chunks(4)) {
        let g = |i: usize| c.get(i).copied().unwrap_or(z);
        let sums = hsum4_256(g(0), g(1), g(2), g(3));
        for (y, s) in o.iter_mut().zip(sums) {
            *y = s;
        }
    }
}

/// AVX2 tile over the common length `n` of all slices.
#[target_feature(enable = "avx2")]
fn tile_avx2<W: Int8, const R: usize, const T: usize>(
    w: [&[W]; R],
    x: [&[i8]; T],
) -> [[i32; T]; R] {
    let n = common_len(&w, &x);
    let mut acc = [[_mm256_setzero_si256(); T]; R];
    let body = n - n % 16;
    let mut off = 0;
    while off < body {
        // SAFETY: `off + 16 ≤ body ≤ n`, and every slice of the tile holds at least `n`.
        let xv: [__m256i; T] = x.map(|xt| unsafe { load16(xt, off) });
        for (acc_r, wr) in acc.iter_mut().zip(&w) {
            // SAFETY: as above.
            let wv = unsafe { load16(wr, off) };
            for (a, &xt) in acc_r.iter_mut().zip(&xv) {
                *a = _mm256_add_epi32(*a, _mm256_madd_epi16(wv, xt));
            }
        }
        off += 16;
    }
    // Horizontal sums plus the scalar tail `[body, n)` (under 16 elements).
    let mut out = [[0i32; T]; R];
    hsum_all_256(acc.as_flattened(), out.as_flattened_mut());
    for (out_r, wr) in out.iter_mut().zip(&w) {
        let wt = wr.get(body..n).unwrap_or(&[]);
        for (o, xt) in out_r.iter_mut().zip(&x) {
            *o = o.wrapping_add(dot(wt, xt.get(body..n).unwrap_or(&[])));
        }
    }
    out
}

/// The `count` bytes of `s` from `off` in the low lanes, the other lanes zero (never read).
///
/// # Safety
///
/// `1 ≤ count ≤ 64` and `off + count ≤ s.len()`: every byte read must lie inside `s`. (AVX-512 F
/// and BW must be available, as for every function with those features.)
#[target_feature(enable = "avx512f,avx512bw")]
#[inline]
unsafe fn load64<W: Int8>(s: &[W], off: usize, count: usize) -> __m512i {
    let p = s.as_ptr().wrapping_add(off).cast::<i8>();
    if count == 64 {
        // SAFETY: the caller guarantees `off + 64 ≤ s.len()`, so all 64 bytes lie in `s`; `W` is
        // one byte; `loadu` has no alignment requirement.
        unsafe { _mm512_loadu_si512(p.cast()) }
    } else {
        let mask = (1u64 << count) - 1;
        // SAFETY: only the `count` low lanes are enabled and the caller guarantees
        // `off + count ≤ s.len()`; masked-off lanes are not accessed (a zero-masked `vmovdqu8`
        // suppresses their faults), so no byte outside `s` is read.
        unsafe { _mm512_maskz_loadu_epi8(mask, p) }
    }
}

/// AVX-512 VNNI tile over the common length `n` of all slices.
#[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
fn tile_vnni<W: Int8, const R: usize, const T: usize>(
    w: [&[W]; R],
    x: [&[i8]; T],
) -> [[i32; T]; R] {
    let n = common_len(&w, &x);
    let flip = _mm512_set1_epi8(i8::MIN);
    let ones = _mm512_set1_epi8(1);
    let mut acc = [[_mm512_setzero_si512(); T]; R];
    let mut xsum = [_mm512_setzero_si512(); T];
    let mut off = 0;
    while off < n {
        let count = (n - off).min(64);
        // SAFETY: `1 ≤ count ≤ 64` and `off + count ≤ n`, which every slice of the tile holds.
        let xv: [__m512i; T] = x.map(|xt| unsafe { load64(xt, off, count) });
        for (s, &xt) in xsum.iter_mut().zip(&xv) {
            *s = _mm512_dpbusd_epi32(*s, ones, xt);
        }
        for (acc_r, wr) in acc.iter_mut().zip(&w) {
            // SAFETY: as above.
            let u = _mm512_xor_si512(unsafe { load64(wr, off, count) }, flip);
            for (a, &xt) in acc_r.iter_mut().zip(&xv) {
                *a = _mm512_dpbusd_epi32(*a, u, xt);
            }
        }
        off += count;
    }
    let mut sums = [0i32; T];
    hsum_all_512(&xsum, &mut sums);
    let mut out = [[0i32; T]; R];
    hsum_all_512(acc.as_flattened(), out.as_flattened_mut());
    for out_r in &mut out {
        for (o, &s) in out_r.iter_mut().zip(&sums) {
            *o = o.wrapping_sub(s.wrapping_mul(128));
        }
    }
    out
}

/// `out[i] = Σ lanes of v[i]`: fold each 512-bit vector to 256 bits, then four at a time as AVX2.
#[target_feature(enable = "avx512f,avx512bw")]
#[inline]
fn hsum_all_512(v: &[__m512i], out: &mut [i32]) {
    let z = _mm256_setzero_si256();
    let fold =
        |x: __m512i| _mm256_add_epi32(_mm512_castsi512_si256(x), _mm512_extracti64x4_epi64::<1>(x));
    for (o, c) in out.chunks_mut(4).zip(v.chunks(4)) {
        let g = |i: usize| c.get(i).map_or(z, |&x| fold(x));
        let sums = hsum4_256(g(0), g(1), g(2), g(3));
        for (y, s) in o.iter_mut().zip(sums) {
            *y = s;
        }
    }
}
