//! Safe dispatch: [`Kernel`] names an implementation, [`matvec`]/[`matmul`] pick the best one the
//! CPU has at run time, [`matvec_with`]/[`matmul_with`] run a named one (tests, benchmarks).
//!
//! The SIMD paths tile the product into `R × T` blocks (R weight rows × T activation rows) so each
//! loaded weight vector serves T tokens and each activation vector R rows; a matrix-vector product
//! is the `T = 1` case. Blocks at the edges use `1 × T`, `R × 1` and `1 × 1` tiles. Every output
//! goes through the same [`epilogue`] as the scalar reference.

use super::epilogue::epilogue;
use super::matrix::{Int8, QMatrix};
use super::scalar::{check_args, matmul_scalar, token};
use crate::Error;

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
}

impl Kernel {
    /// Every kernel, fastest last.
    pub const ALL: [Kernel; 3] = [Kernel::Scalar, Kernel::Avx2, Kernel::Avx512Vnni];

    /// Whether this CPU (and OS) can run the kernel. Detected once, then cached.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Scalar => true,
            #[cfg(all(target_arch = "x86_64", not(miri)))]
            Kernel::Avx2 => super::x86::avx2().is_some(),
            #[cfg(all(target_arch = "x86_64", not(miri)))]
            Kernel::Avx512Vnni => super::x86::avx512_vnni().is_some(),
            #[cfg(not(all(target_arch = "x86_64", not(miri))))]
            _ => false,
        }
    }

    /// The fastest available kernel.
    pub fn best() -> Kernel {
        Kernel::ALL
            .into_iter()
            .rev()
            .find(|k| k.is_available())
            .unwrap_or(Kernel::Scalar)
    }
}

/// `out = W x + bias` for one activation vector with the best available kernel.
///
/// `x` holds `w.cols()` int8 values with real value `x · x_scale`; `bias` (if any) and `out` hold
/// `w.rows()` values; `out[o] = acc_o · (w_scale[o] · x_scale) + bias[o]` with `acc_o` the exact i32
/// dot product. Errors: [`Error::LengthMismatch`] on any length that does not match the shape.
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
/// `[tokens × cols]` and `out` `[tokens × rows]`, row-major. Errors as [`matvec`].
pub fn matmul<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    matmul_with(Kernel::best(), w, x, tokens, x_scale, bias, out)
}

/// [`matmul`] with a named kernel; [`Error::KernelUnavailable`] if this CPU cannot run it.
pub fn matmul_with<W: Int8>(
    kernel: Kernel,
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) -> Result<(), Error> {
    match kernel {
        Kernel::Scalar => matmul_scalar(w, x, tokens, x_scale, bias, out),
        #[cfg(all(target_arch = "x86_64", not(miri)))]
        Kernel::Avx2 => {
            let k = super::x86::avx2().ok_or(Error::KernelUnavailable)?;
            check_args(w, x, tokens, bias, out)?;
            // 4 × 2 tiles: 8 accumulators + 4 weight + 2 activation vectors fit AVX2's 16 registers.
            drive::<_, _, 4, 2>(k, w, x, tokens, x_scale, bias, out);
            Ok(())
        }
        #[cfg(all(target_arch = "x86_64", not(miri)))]
        Kernel::Avx512Vnni => {
            let k = super::x86::avx512_vnni().ok_or(Error::KernelUnavailable)?;
            check_args(w, x, tokens, bias, out)?;
            // 4 × 4 tiles: 16 accumulators + 4 activation sums + 4 activation vectors of 32 registers.
            drive::<_, _, 4, 4>(k, w, x, tokens, x_scale, bias, out);
            Ok(())
        }
        #[cfg(not(all(target_arch = "x86_64", not(miri))))]
        _ => Err(Error::KernelUnavailable),
    }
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

/// Runs a checked product (`check_args` passed) in `R × T` tiles with edge tiles of one row/token.
#[allow(dead_code)] // unused on targets without SIMD kernels
fn drive<K: Tiler, W: Int8, const R: usize, const T: usize>(
    k: K,
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: f32,
    bias: Option<&[f32]>,
    out: &mut [f32],
) {
    let rows = w.rows();
    let block =
        |out: &mut [f32], o0: usize, t0: usize, nr: usize, nt: usize| match (nr == R, nt == T) {
            (true, true) => store(
                out,
                w,
                x_scale,
                bias,
                o0,
                t0,
                k.tile::<W, R, T>(rows_at(w, o0), tokens_at(x, w.cols(), t0)),
            ),
            (true, false) => {
                for t in t0..t0 + nt {
                    store(
                        out,
                        w,
                        x_scale,
                        bias,
                        o0,
                        t,
                        k.tile::<W, R, 1>(rows_at(w, o0), tokens_at(x, w.cols(), t)),
                    );
                }
            }
            (false, true) => {
                for o in o0..o0 + nr {
                    store(
                        out,
                        w,
                        x_scale,
                        bias,
                        o,
                        t0,
                        k.tile::<W, 1, T>(rows_at(w, o), tokens_at(x, w.cols(), t0)),
                    );
                }
            }
            (false, false) => {
                for t in t0..t0 + nt {
                    for o in o0..o0 + nr {
                        store(
                            out,
                            w,
                            x_scale,
                            bias,
                            o,
                            t,
                            k.tile::<W, 1, 1>(rows_at(w, o), tokens_at(x, w.cols(), t)),
                        );
                    }
                }
            }
        };
    let mut t0 = 0;
    while t0 < tokens {
        let nt = T.min(tokens - t0);
        let mut o0 = 0;
        while o0 < rows {
            let nr = R.min(rows - o0);
            block(out, o0, t0, nr, nt);
            o0 += nr;
        }
        t0 += nt;
    }
}

fn rows_at<'a, W: Int8, const R: usize>(w: &QMatrix<'a, W>, o0: usize) -> [&'a [W]; R] {
    core::array::from_fn(|r| w.row(o0 + r))
}

fn tokens_at<const T: usize>(x: &[i8], cols: usize, t0: usize) -> [&[i8]; T] {
    core::array::from_fn(|t| token(x, cols, t0 + t))
}

/// Writes a tile's outputs through the shared epilogue (`out` is `[tokens × rows]`).
fn store<W: Int8, const R: usize, const T: usize>(
    out: &mut [f32],
    w: &QMatrix<'_, W>,
    x_scale: f32,
    bias: Option<&[f32]>,
    o0: usize,
    t0: usize,
    acc: [[i32; T]; R],
) {
    for (r, acc_r) in acc.iter().enumerate() {
        let o = o0 + r;
        let (w_scale, b) = (w.scale(o), bias.and_then(|b| b.get(o).copied()));
        for (t, &a) in acc_r.iter().enumerate() {
            if let Some(y) = out.get_mut((t0 + t) * w.rows() + o) {
                *y = epilogue(a, w_scale, x_scale, b);
            }
        }
    }
}
