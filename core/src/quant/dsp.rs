//! The Armv7E-M DSP int8 kernel (Cortex-M4/M7): four int8 per 32-bit load, widened in pairs by
//! `SXTB16` (bytes 0 and 2) and `SXTB16 …, ROR #8` (bytes 1 and 3), and accumulated two products
//! at a time by `SMLAD` (CMSIS-NN's scheme: Lai, Suda and Chandra, arXiv:1801.06601). Both operands
//! are split the same way, so the two `SMLAD`s of a word add `w0·x0 + w2·x2` and `w1·x1 + w3·x3`:
//! the same four products as the scalar loop. Three weight rows share each widened activation
//! word (20 instructions per 12 MACs in the loop).
//!
//! Exactness: each 16 × 16 product is exact in i32 and `SMLAD` adds modulo 2^32 (it only sets the
//! sticky Q flag on overflow). The true dot product fits in i32 (module bound), so the modular sum
//! is that value and the shared epilogue makes the result bit-identical to [`super::scalar`].
//!
//! On `thumbv7em` targets (`stgt_armv7em`, set by the build script) the loop is inline assembly.
//! Its word loads are unaligned wherever a row starts at an odd offset of the model file, which
//! Armv7-M allows unless the firmware sets `CCR.UNALIGN_TRP` (reset value: clear); a firmware that
//! traps unaligned accesses must leave it clear for this kernel.
//! Everywhere else the same loop runs over a plain-Rust model of the instructions' semantics, so
//! the host tests run this very driver (row groups, word loads, pair order, tails) against the
//! scalar kernel; the Cortex-M7 image checks the real instructions against the scalar kernel under
//! QEMU (`firmware-sim/m7`, "kernels agree").

#![allow(unsafe_code)]

use super::epilogue::epilogue;
use super::kernel::XScale;
use super::matrix::{Int8, QMatrix};
use super::scalar::dot;

#[cfg(stgt_armv7em)]
mod insn {
    use core::arch::asm;

    /// The body of a 3 × 1 tile: `acc[r] += Σ_j w_r[j] · x[j]` over `4 · words` bytes from each
    /// pointer, in one assembly loop (LLVM's own register allocation of the same loop spills: 12
    /// registers are live, which it does not find).
    ///
    /// # Safety
    ///
    /// Each pointer addresses at least `4 · words` readable bytes.
    #[inline(always)]
    pub unsafe fn body_3x1(w: [*const u8; 3], x: *const u8, words: usize, acc: &mut [i32; 3]) {
        if words == 0 {
            return;
        }
        let [mut a0, mut a1, mut a2] = *acc;
        // SAFETY: the caller guarantees the reads; the loop reads 4 · words bytes from each pointer
        // (word loads, unaligned where a row is: allowed on Armv7-M with `CCR.UNALIGN_TRP` clear,
        // the module doc says so) and nothing else, writes only registers, and leaves the stack
        // alone.
        unsafe {
            asm!(
                "2:",
                "ldr {xh}, [{x}], #4",
                "sxtb16 {xl}, {xh}",
                "sxtb16 {xh}, {xh}, ror #8",
                "ldr {t}, [{w0}], #4",
                "sxtb16 {u}, {t}",
                "sxtb16 {t}, {t}, ror #8",
                "smlad {a0}, {u}, {xl}, {a0}",
                "smlad {a0}, {t}, {xh}, {a0}",
                "ldr {t}, [{w1}], #4",
                "sxtb16 {u}, {t}",
                "sxtb16 {t}, {t}, ror #8",
                "smlad {a1}, {u}, {xl}, {a1}",
                "smlad {a1}, {t}, {xh}, {a1}",
                "ldr {t}, [{w2}], #4",
                "sxtb16 {u}, {t}",
                "sxtb16 {t}, {t}, ror #8",
                "smlad {a2}, {u}, {xl}, {a2}",
                "smlad {a2}, {t}, {xh}, {a2}",
                "subs {n}, {n}, #1",
                "bne 2b",
                x = inout(reg) x => _,
                w0 = inout(reg) w[0] => _,
                w1 = inout(reg) w[1] => _,
                w2 = inout(reg) w[2] => _,
                n = inout(reg) words => _,
                a0 = inout(reg) a0,
                a1 = inout(reg) a1,
                a2 = inout(reg) a2,
                xh = out(reg) _,
                xl = out(reg) _,
                t = out(reg) _,
                u = out(reg) _,
                options(nostack, readonly),
            );
        }
        *acc = [a0, a1, a2];
    }
}

#[cfg(not(stgt_armv7em))]
mod insn {
    //! The instructions' semantics (Arm ARM, A7.7.158 SMLAD, A7.7.182 SXTB16), for the host.

    #[allow(clippy::cast_possible_truncation)]
    fn halves(x: u32) -> (i32, i32) {
        (
            i32::from(x as u16 as i16),
            i32::from((x >> 16) as u16 as i16),
        )
    }

    #[allow(clippy::cast_possible_truncation)]
    pub fn sxtb16(x: u32) -> u32 {
        let lo = u32::from(i16::from(x as u8 as i8) as u16);
        let hi = u32::from(i16::from((x >> 16) as u8 as i8) as u16);
        lo | hi << 16
    }

    pub fn sxtb16_ror8(x: u32) -> u32 {
        sxtb16(x.rotate_right(8))
    }

    pub fn smlad(a: u32, b: u32, acc: i32) -> i32 {
        let ((al, ah), (bl, bh)) = (halves(a), halves(b));
        acc.wrapping_add(al * bl).wrapping_add(ah * bh)
    }

    /// Four bytes of `p` from `off`, little-endian.
    ///
    /// # Safety
    ///
    /// `p` points into a slice with `off + 4 ≤` its length.
    #[inline(always)]
    unsafe fn word(p: *const u8, off: usize) -> u32 {
        // SAFETY: the caller keeps the four bytes inside the slice; `read_unaligned` has no
        // alignment requirement.
        u32::from_le(unsafe { p.add(off).cast::<u32>().read_unaligned() })
    }

    /// The assembly loop's steps, one word of each row at a time.
    ///
    /// # Safety
    ///
    /// Each pointer addresses at least `4 · words` readable bytes.
    pub unsafe fn body_3x1(w: [*const u8; 3], x: *const u8, words: usize, acc: &mut [i32; 3]) {
        for k in 0..words {
            // SAFETY: `4k + 4 ≤ 4 · words` bytes, which the caller guarantees readable.
            let xv = unsafe { word(x, 4 * k) };
            let (xl, xh) = (sxtb16(xv), sxtb16_ror8(xv));
            for (a, &p) in acc.iter_mut().zip(&w) {
                // SAFETY: as above.
                let v = unsafe { word(p, 4 * k) };
                *a = smlad(sxtb16_ror8(v), xh, smlad(sxtb16(v), xl, *a));
            }
        }
    }
}

/// One checked product (`kernel::check_args` passed) with the DSP kernel: per activation row,
/// the weight rows three at a time through `insn::body_3x1` (one widened activation word serves
/// three rows; a last group of one or two repeats its last row and keeps only its own sums), the
/// fewer-than-four tail columns in scalar code, then the shared epilogue. Walking rows by pointer
/// keeps the per-group overhead to the epilogue: the generic tiles' slice bookkeeping cost more
/// than the products of a short row (docs/BUDGETS.md).
pub(super) fn product<W: Int8>(
    w: &QMatrix<'_, W>,
    x: &[i8],
    tokens: usize,
    x_scale: XScale<'_>,
    bias: Option<&[f32]>,
    accumulate: bool,
    out: &mut [f32],
) {
    let (rows, cols) = (w.rows(), w.cols());
    let (data, stride) = w.raw();
    if rows == 0 || data.len() < rows * stride || x.len() < tokens * cols {
        return; // unreachable for a checked product: the matrix and `check_args` ensure both
    }
    let body = cols - cols % 4;
    let base: *const u8 = data.as_ptr().cast();
    for (t, yt) in out.chunks_exact_mut(rows).take(tokens).enumerate() {
        let xt = x.get(t * cols..(t + 1) * cols).unwrap_or_default();
        let xs = x_scale.at(t);
        let mut o = 0;
        while o < rows {
            let group = (rows - o).min(3);
            let row = |r: usize| (o + r.min(group - 1)) * stride;
            let mut acc = [0i32; 3];
            // SAFETY: row `o + r < rows` starts at `(o + r) · stride` and its `cols ≥ body` bytes
            // end by `rows · stride ≤ data.len()`; `xt` holds `cols` bytes. `W` is one byte.
            unsafe {
                insn::body_3x1(
                    [0, 1, 2].map(|r| base.add(row(r))),
                    xt.as_ptr().cast(),
                    body / 4,
                    &mut acc,
                );
            }
            for (r, &a) in acc.iter().enumerate().take(group) {
                let mut sum = a;
                if body < cols {
                    let wr = data.get(row(r) + body..row(r) + cols).unwrap_or_default();
                    sum = sum.wrapping_add(dot(wr, xt.get(body..).unwrap_or_default()));
                }
                let b = bias.and_then(|b| b.get(o + r).copied());
                if let Some(y) = yt.get_mut(o + r) {
                    let v = epilogue(sum, w.scale(o + r), xs, b);
                    *y = if accumulate { *y + v } else { v };
                }
            }
            o += group;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::insn::{smlad, sxtb16, sxtb16_ror8};

    #[test]
    fn instruction_model_by_hand() {
        // Bytes (little-endian) 0x80 = −128, 0x7F = 127, 0xFF = −1, 0x01 = 1.
        let v = u32::from_le_bytes([0x80, 0x7F, 0xFF, 0x01]);
        assert_eq!(sxtb16(v), 0xFFFF_FF80); // halves −1 (byte 2) and −128 (byte 0)
        assert_eq!(sxtb16_ror8(v), 0x0001_007F); // halves 1 (byte 3) and 127 (byte 1)
        // (−128)·(−128) + (−1)·(−1) = 16385, added to 7.
        assert_eq!(smlad(sxtb16(v), sxtb16(v), 7), 16_392);
        // The sum wraps modulo 2^32 as the instruction's does.
        assert_eq!(smlad(sxtb16(v), sxtb16(v), i32::MAX), i32::MIN + 16_384);
    }
}
