//! Stack painting, the firmware engineer's way to measure the stack a call needs, in every build
//! (`firmware-sim`, `freestanding/` and `m7/`): `core` only.
//!
//! [`peak_stack`] fills a range below the stack pointer with a pattern, runs the call, then finds
//! the lowest word it overwrote. The caller guarantees the range is mapped, unused stack: the
//! std simulator runs it on a thread with a stack far larger than the range, the freestanding
//! binary on Linux's main stack (which grows on demand), the Cortex-M7 image below its own top.
#![allow(unsafe_code)]

use core::arch::asm;

/// Left unpainted just below the stack pointer: the System V red zone is 128 bytes.
const SKIP: usize = 256;
const PATTERN: usize = 0xA5A5_A5A5_A5A5_A5A5_u64 as usize;
const WORD: usize = size_of::<usize>();

/// The stack pointer.
#[inline(always)]
fn stack_pointer() -> usize {
    let sp: usize;
    // SAFETY: copies a register; reads and writes no memory.
    #[cfg(target_arch = "x86_64")]
    unsafe {
        asm!("mov {}, rsp", out(reg) sp, options(nomem, nostack, preserves_flags))
    };
    // SAFETY: as above.
    #[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
    unsafe {
        asm!("mov {}, sp", out(reg) sp, options(nomem, nostack, preserves_flags))
    };
    sp
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "arm", target_arch = "aarch64")))]
compile_error!("stack painting reads the stack pointer on x86-64, Arm and AArch64 only");

/// Runs `f` and returns its result with the peak stack, in bytes below this function's frame, that
/// it used (its own frames and everything it calls), or `None` if it overwrote the whole painted
/// range of `paint` bytes. A word that `f` wrote with exactly the pattern would go unseen, so this
/// is exact up to such a coincidence at the very bottom. Results under 256 bytes read as 256.
///
/// The `paint` bytes below the stack pointer must be mapped stack that nothing else uses.
#[inline(never)]
pub fn peak_stack<R>(paint: usize, f: impl FnOnce() -> R) -> (R, Option<usize>) {
    let sp = stack_pointer();
    let top = (sp - SKIP) & !(WORD - 1);
    let bottom = top - paint;
    let mut p = bottom;
    while p < top {
        // SAFETY: [bottom, top) is unused stack below our frame and the red zone (the caller's
        // promise); no object lives there, and `call` below only starts using it after this loop.
        unsafe { core::ptr::write_volatile(p as *mut usize, PATTERN) };
        p += WORD;
    }
    let result = call(f);
    let mut p = bottom;
    // SAFETY: the same painted range, read back after `f` returned; nothing lives there any more.
    while p < top && unsafe { core::ptr::read_volatile(p as *const usize) } == PATTERN {
        p += WORD;
    }
    (result, (p > bottom).then_some(sp - p))
}

/// A frame boundary: without it `f` could be inlined into `peak_stack`, whose frame (allocated
/// before the painting) would then hold `f`'s locals out of sight of the measurement.
#[inline(never)]
fn call<R>(f: impl FnOnce() -> R) -> R {
    f()
}
