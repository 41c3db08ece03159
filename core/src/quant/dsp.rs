//! Armv7E-M DSP tiles of the exact int8 dot product (Cortex-M4/M7): four int8 per 32-bit load,
//! widened in pairs by `SXTB16` (bytes 0 and 2) and `SXTB16 …, ROR #8` (bytes 1 and 3), and
//! accumulated two products at a time by `SMLAD` (CMSIS-NN's scheme: Lai, Suda and Chandra,
//! arXiv:1801.06601). Both operands are split the same way, so the two `SMLAD`s of a word add
//! `w0·x0 + w2·x2` and `w1·x1 + w3·x3`: the same four products as the scalar loop.
//!
//! Exactness: each 16 × 16 product is exact in i32 and `SMLAD` adds modulo 2^32 (it only sets the
//! sticky Q flag on overflow). The true dot product fits in i32 (module bound), so the modular sum
//! is that value and the shared epilogue makes the result bit-identical to [`super::scalar`].
//!
//! On `thumbv7em` targets (`stgt_armv7em`, set by the build script) the three instructions are
//! inline assembly. Everywhere else they are modelled in plain Rust with the instructions'
//! semantics, so the host tests run this very tiling (word loads, pair order, tails) against the
//! scalar kernel; the Cortex-M7 image checks the real instructions against the scalar kernel under
//! QEMU (`firmware-sim/m7`, "kernels agree").

#![allow(unsafe_code)]

use super::kernel::Tiler;
use super::matrix::Int8;
use super::scalar::dot;

/// The DSP kernel's token (no CPU detection: the extension is part of the architecture).
#[derive(Debug, Clone, Copy)]
pub(super) struct Dsp;

#[cfg(stgt_armv7em)]
mod insn {
    use core::arch::asm;

    /// `SXTB16 r, x`: bytes 0 and 2 of `x`, sign-extended into the low and high halfwords.
    #[inline(always)]
    pub fn sxtb16(x: u32) -> u32 {
        let r: u32;
        // SAFETY: a register-only DSP instruction of every Armv7E-M core (the build script sets
        // `stgt_armv7em` for those targets only); no memory, stack or flags are touched.
        unsafe {
            asm!("sxtb16 {r}, {x}", r = lateout(reg) r, x = in(reg) x,
                 options(pure, nomem, nostack, preserves_flags));
        }
        r
    }

    /// `SXTB16 r, x, ROR #8`: bytes 1 and 3 of `x`, sign-extended.
    #[inline(always)]
    pub fn sxtb16_ror8(x: u32) -> u32 {
        let r: u32;
        // SAFETY: as for `sxtb16`.
        unsafe {
            asm!("sxtb16 {r}, {x}, ror #8", r = lateout(reg) r, x = in(reg) x,
                 options(pure, nomem, nostack, preserves_flags));
        }
        r
    }

    /// `SMLAD r, a, b, acc`: `acc + a.lo · b.lo + a.hi · b.hi` (signed halfwords, modulo 2^32).
    #[inline(always)]
    pub fn smlad(a: u32, b: u32, acc: i32) -> i32 {
        let r: i32;
        // SAFETY: a register-only DSP instruction; it may set the sticky Q flag, which nothing
        // reads, so `preserves_flags` is not claimed.
        unsafe {
            asm!("smlad {r}, {a}, {b}, {acc}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b,
                 acc = in(reg) acc, options(pure, nomem, nostack));
        }
        r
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
}

/// Four bytes of `p` from `off`, little-endian.
///
/// # Safety
///
/// `p` points into a slice with `off + 4 ≤` its length.
#[inline(always)]
unsafe fn word(p: *const u8, off: usize) -> u32 {
    // SAFETY: the caller keeps the four bytes inside the slice; `read_unaligned` has no alignment
    // requirement (one `LDR` on the Cortex-M7, which allows unaligned word loads).
    u32::from_le(unsafe { p.add(off).cast::<u32>().read_unaligned() })
}

impl Tiler for Dsp {
    fn tile<W: Int8, const R: usize, const T: usize>(
        self,
        w: [&[W]; R],
        x: [&[i8]; T],
    ) -> [[i32; T]; R] {
        let n = w
            .iter()
            .map(|s| s.len())
            .chain(x.iter().map(|s| s.len()))
            .min()
            .unwrap_or(0);
        let body = n - n % 4;
        let wp: [*const u8; R] = w.map(|s| s.as_ptr().cast());
        let xp: [*const u8; T] = x.map(|s| s.as_ptr().cast());
        let mut acc = [[0i32; T]; R];
        for off in (0..body).step_by(4) {
            let xs: [(u32, u32); T] = xp.map(|p| {
                // SAFETY: `off + 4 ≤ body ≤ n`, the length of the shortest slice; `W` is one
                // byte (sealed `Int8`).
                let v = unsafe { word(p, off) };
                (insn::sxtb16(v), insn::sxtb16_ror8(v))
            });
            for (acc_r, &p) in acc.iter_mut().zip(&wp) {
                // SAFETY: as above.
                let v = unsafe { word(p, off) };
                let (lo, hi) = (insn::sxtb16(v), insn::sxtb16_ror8(v));
                for (a, &(xl, xh)) in acc_r.iter_mut().zip(&xs) {
                    *a = insn::smlad(hi, xh, insn::smlad(lo, xl, *a));
                }
            }
        }
        if body < n {
            for (acc_r, wr) in acc.iter_mut().zip(w) {
                for (a, xt) in acc_r.iter_mut().zip(x) {
                    let tail = dot(
                        wr.get(body..n).unwrap_or_default(),
                        xt.get(body..n).unwrap_or_default(),
                    );
                    *a = a.wrapping_add(tail);
                }
            }
        }
        acc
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
