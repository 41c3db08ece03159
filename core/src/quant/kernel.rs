//! Safe dispatch: [`Kernel`] names an implementation, [`matvec`]/[`matmul`] pick the best one the
//! CPU has (at run time on x86-64, at compile time on Armv7E-M), [`matvec_with`]/[`matmul_with`]
//! run a named one (tests, benchmarks).
//!
//! The SIMD paths tile the product into `R × T` blocks (R weight rows × T activation rows) so each
//! loaded weight vector serves T tokens and each activation vector R rows; a matrix-vector product
//! is the `T = 1` case. Blocks at the edges use `1 × T`, `R × 1` and `1 × 1` tiles. Every output
//! goes through the same [`epilogue`] as the scalar reference.

use super::epilogue::epilogue;
use super::matrix::{Int8, QMatrix};
use super::scalar::{check_args, token};
use crate::Error;

/// The real value of one int8 step of a product's activations: one scale for every token, or one
/// per token (activations quantised row by row, [`super::row_scale`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum XScale<'a> {
    /// Every token's.
    Tensor(f32),
    /// Token `t`'s is `[t]`; as many as the product has tokens (checked).
    Token(&'a [f32]),
}

impl From<f32> for XScale<'_> {
    fn from(s: f32) -> Self {
        XScale::Tensor(s)
    }
}

impl XScale<'_> {
    /// The scale of token `t`; checked to exist by `check_args`, so the 0.0 fallback is unreachable.
    #[inline(always)]
    pub(super) fn at(self, t: usize) -> f32 {
        match self {
            XScale::Tensor(s) => s,
            XScale::Token(s) => s.get(t).copied().unwrap_or(0.0),
        }
    }
}

/// An implementation of the int8 kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Kernel {
    /// Portable loops, the reference.
    Scalar,
    /// x86-64 AVX2 (`vpmaddwd` on sign-extended i16).
    Avx2,
    /// x86-64 AVX-512 F + BW + VNNI (`vpdpbusd`).
    Avx512Vnni,
    /// Armv7E-M DSP (`SXTB16` + `SMLAD` in an assembly loop), the kernel of `thumbv7em` builds.
    /// Off Arm the same driver runs over a plain-Rust model of the instructions, so the tests check
    /// it everywhere; [`Kernel::best`] picks it only where it is [`Kernel::is_native`].
    ArmDsp,
}

impl Kernel {
    /// Every kernel; among each architecture's, fastest last.
    pub const ALL: [Kernel; 4] = [
        Kernel::Scalar,
        Kernel::ArmDsp,
        Kernel::Avx2,
        Kernel::Avx512Vnni,
    ];

    /// Whether the kernel runs its target's own instructions here (the emulated [`Kernel::ArmDsp`]
    /// off Arm does not).
    pub fn is_native(self) -> bool {
        match self {
            Kernel::ArmDsp => cfg!(stgt_armv7em),
            k => k.is_available(),
        }
    }

    /// Whether this CPU (and OS) can run the kernel. Detected once, then cached.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Scalar | Kernel::ArmDsp => true,
            #[cfg(all(target_arch = "x86_64", not(miri)))]
            Kernel::Avx2 => super::x86::avx2().is_some(),
            #[cfg(all(target_arch = "x86_64", not(miri)))]
            Kernel::Avx512Vnni => super::x86::avx512_vnni().is_some(),
            #[cfg(not(all(target_arch = "x86_64", not(miri))))]
            _ => false,
        }
    }

    /// The fastest native kernel.
    pub fn best() -> Kernel {
        Kernel::ALL
            .into_iter()
            .rev()
            .find(|k| k.is_native())
            .unwrap_or(Kernel::Scalar)
    }
}

/// `out = W x + bias` for one activation vector with the best available kernel.
///
/// `x` holds `w.cols()` int8 values with real value `x · x_scale`; `bias` (if any) and `out` hold
/// `w.rows()` values; `out[o] = acc_o · (w_scale[o] · x_scale) + bias[o]` with `acc_o` the exact i32
/// dot product. Errors: [`Error::LengthMismatch`] on any length that does not match the shape,
/// [`Error::SizeOverflow`] if the shape's element count overflows.
pub fn matvec<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    matvec_with(Kernel::best(), w, x, x_scale, bias, out)
}

/// [`matvec`] with a named kernel; [`Error::KernelUnavailable`] if this CPU cannot run it.
pub fn matvec_with<W: Int8>(
    kernel: Kernel,
    w: &QMatrix<'_, W>,
    x: &[i8],
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    matmul_with(kernel, w, x, 1, x_scale, bias, out)
}

/// `out[t] = W x[t] + bias` for `tokens` activation rows with the best available kernel: `x` is
/// `[tokens × cols]` and `out` `[tokens × rows]`, row-major. `x_scale` is one scale (an `f32`)
/// or one per token ([`XScale::Token`]). Errors as [`matvec`], and [`Error::LengthMismatch`]
/// unless a per-token list holds `tokens` values.
pub fn matmul<'s, W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    matmul_with(Kernel::best(), w, x, tokens, x_scale, bias, out)
}

/// [`matmul`] with a named kernel; [`Error::KernelUnavailable`] if this CPU cannot run it.
pub fn matmul_with<'s, W: Int8>(
    kernel: Kernel,
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    let x_scale = x_scale.into();
    check_args(w, x, tokens, x_scale, bias, out)?;
    let p = Product {
        w,
        x,
        x_scale,
        bias,
        accumulate: false,
    };
    run(kernel, &p, tokens, out)
}

/// A SIMD implementation of the exact integer tile `out[r][t] = Σ_j w[r][j] · x[t][j]` over the
/// common prefix of the slices.
pub(super) trait Tiler: Copy {
    /// One `R × T` block of exact dot products.
    fn tile<W: Int8, const R: usize, const T: usize>(
        self,
        w: [&[W]; R],
        x: [&[i8]; T],
    ) -> [[i32; T]; R];
}

/// `out[t] += W x[t]` (no bias) for `tokens` activation rows with the best native kernel: the
/// second pass of a refined Linear. Same exact integer products and epilogue rounding as
/// [`matmul`], then one f32 addition. Errors as [`matvec`].
pub fn matmul_accumulate<'s, W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    out: &mut [f32],
) -> Result<(), Error> {
    matmul_accumulate_with(Kernel::best(), w, x, tokens, x_scale, out)
}

/// [`matmul_accumulate`] with a named kernel; [`Error::KernelUnavailable`] if this CPU cannot run it.
pub fn matmul_accumulate_with<'s, W: Int8>(
    kernel: Kernel,
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: impl Into<XScale<'s>>,
    out: &mut [f32],
) -> Result<(), Error> {
    let x_scale = x_scale.into();
    check_args(w, x, tokens, x_scale, None, out)?;
    let p = Product {
        w,
        x,
        x_scale,
        bias: None,
        accumulate: true,
    };
    run(kernel, &p, tokens, out)
}

/// Runs a checked product with `kernel`.
#[inline(always)]
fn run<W: Int8>(
    kernel: Kernel,
    p: &Product<'_, '_, W>,
    tokens: usize,
    out: &mut [f32],
) -> Result<(), Error> {
    let (w, x, x_scale) = (p.w, p.x, p.x_scale);
    match kernel {
        Kernel::Scalar => {
            super::scalar::product(w, x, x_scale, p.bias, p.accumulate, out);
            Ok(())
        }
        Kernel::ArmDsp => {
            super::dsp::product(w, x, tokens, x_scale, p.bias, p.accumulate, out);
            Ok(())
        }
        #[cfg(all(target_arch = "x86_64", not(miri)))]
        Kernel::Avx2 => {
            let k = super::x86::avx2().ok_or(Error::KernelUnavailable)?;
            // 4 × 2 tiles: 8 accumulators + 4 weight + 2 activation vectors fit AVX2's 16 registers.
            drive::<_, _, 4, 2>(k, p, tokens, out);
            Ok(())
        }
        #[cfg(all(target_arch = "x86_64", not(miri)))]
        Kernel::Avx512Vnni => {
            let k = super::x86::avx512_vnni().ok_or(Error::KernelUnavailable)?;
            // 4 × 4 tiles: 16 accumulators + 4 activation sums + 4 activation vectors of 32 registers.
            drive::<_, _, 4, 4>(k, p, tokens, out);
            Ok(())
        }
        #[cfg(not(all(target_arch = "x86_64", not(miri))))]
        _ => Err(Error::KernelUnavailable),
    }
}

/// A checked product (`check_args` passed): the operands every tile reads.
struct Product<'p, 'w, W: Int8> {
    w: &'p QMatrix<'w, W>,
    x: &'p [i8],
    x_scale: XScale<'p>,
    bias: Option<&'p [f32]>,
    /// Add the products to `out` instead of writing them.
    accumulate: bool,
}

impl<W: Int8> Product<'_, '_, W> {
    /// Computes the `R × T` tile at rows `o0..`, tokens `t0..` and writes it through the epilogue
    /// into `out` (`[tokens × rows]`).
    #[inline]
    fn tile<K: Tiler, const R: usize, const T: usize>(
        &self,
        k: K,
        out: &mut [f32],
        o0: usize,
        t0: usize,
    ) {
        let (rows, cols) = (self.w.rows(), self.w.cols());
        let wr: [&[W]; R] = core::array::from_fn(|r| self.w.row(o0 + r));
        let xt: [&[i8]; T] = core::array::from_fn(|t| token(self.x, cols, t0 + t));
        let acc = k.tile(wr, xt);
        for (r, acc_r) in acc.iter().enumerate() {
            let o = o0 + r;
            let w_scale = self.w.scale(o);
            let b = self.bias.and_then(|b| b.get(o).copied());
            for (t, &a) in acc_r.iter().enumerate() {
                if let Some(y) = out.get_mut((t0 + t) * rows + o) {
                    let v = epilogue(a, w_scale, self.x_scale.at(t0 + t), b);
                    *y = if self.accumulate { *y + v } else { v };
                }
            }
        }
    }
}

/// Runs a checked product in `R × T` tiles; the edges use `R × 1`, `1 × T` and `1 × 1` tiles.
#[allow(dead_code)] // unused on targets without SIMD kernels
fn drive<K: Tiler, W: Int8, const R: usize, const T: usize>(
    k: K,
    p: &Product<'_, '_, W>,
    tokens: usize,
    out: &mut [f32],
) {
    let rows = p.w.rows();
    let (full_rows, full_tokens) = (rows - rows % R, tokens - tokens % T);
    for t0 in (0..full_tokens).step_by(T) {
        for o0 in (0..full_rows).step_by(R) {
            p.tile::<K, R, T>(k, out, o0, t0);
        }
        for o in full_rows..rows {
            p.tile::<K, 1, T>(k, out, o, t0);
        }
    }
    for t in full_tokens..tokens {
        for o0 in (0..full_rows).step_by(R) {
            p.tile::<K, R, 1>(k, out, o0, t);
        }
        for o in full_rows..rows {
            p.tile::<K, 1, 1>(k, out, o, t);
        }
    }
}
