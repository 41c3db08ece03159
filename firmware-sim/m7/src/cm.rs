//! The runtime a Cortex-M board support crate would otherwise supply: the vector table, the reset
//! handler, semihosting output and exit, and SysTick as an instruction counter.
//!
//! Everything unsafe in the image lives here (and in `stgt_firmware::paint` and
//! `stgt_firmware::reserved`), each block with its reason.
#![allow(unsafe_code)]

use core::arch::{asm, global_asm};
use core::fmt;
use core::panic::PanicInfo;

// The vector table (Armv7-M ARM B1.5.3): initial SP, then reset, then the exceptions. Symbols of
// Thumb functions carry bit 0 set in ELF, which is what the core requires of a vector. `reset` is
// the image's own, written by `entry!`.
global_asm!(
    ".section .vector_table, \"a\", %progbits",
    ".word _stack_top",
    ".word reset",
    ".rept 14",
    ".word {trap}",
    ".endr",
    trap = sym trap,
);

unsafe extern "C" {
    static mut _sbss: u32;
    static mut _ebss: u32;
    static mut _spsram: u32;
    static mut _epsram: u32;
}

/// Writes the image's reset handler around its `main` (a `fn() -> i32`): [`init`], then `main`,
/// then [`exit`] with its status. In the image itself, not in this crate, so that `main` is a
/// local function with one caller and inlines into `reset` as it would in a single-crate image.
#[macro_export]
macro_rules! entry {
    ($main:path) => {
        /// Reset, the vector table's second word (`cm`): the image's `main` after `cm::init`.
        #[allow(unsafe_code)]
        #[unsafe(no_mangle)]
        pub extern "C" fn reset() -> ! {
            // SAFETY: the reset handler is the first code to run, and runs once.
            unsafe { $crate::cm::init() };
            let main: fn() -> i32 = $main;
            $crate::cm::exit(main())
        }
    };
}

/// Zeroes the words of `[start, end)`.
///
/// # Safety
/// The range must be a word-aligned section of RAM in which no Rust object has been created yet.
unsafe fn zero(start: *mut u32, end: *mut u32) {
    let mut p = start;
    while p < end {
        // SAFETY: within the range the caller vouches for.
        unsafe { p.write_volatile(0) };
        // SAFETY: p < end, so one past it is at most `end`.
        p = unsafe { p.add(1) };
    }
}

/// Armv7-M coprocessor access control register; CP10 and CP11 are the FPU.
const CPACR: *mut u32 = 0xE000_ED88 as *mut u32;

/// What reset does before `main` ([`entry!`]): enable the FPU (the target is hard-float, so any
/// f32 before this would fault), zero `.bss` and `.psram`.
///
/// # Safety
/// Only the reset handler may call it, once and before anything else: it zeroes every static
/// that lives in `.bss` and `.psram`.
pub unsafe fn init() {
    // SAFETY: CPACR is a word-aligned system register that exists on every Armv7-M core with an
    // FPU; setting CP10/CP11 to full access is what the FPU needs. The barriers make the change
    // visible before the next instruction, as the architecture requires.
    unsafe {
        CPACR.write_volatile(CPACR.read_volatile() | (0xF << 20));
        asm!("dsb", "isb", options(nostack, preserves_flags));
    }
    // SAFETY: [_sbss, _ebss) and [_spsram, _epsram) are the .bss and .psram sections the linker
    // script lays out, word aligned; no Rust object has been created in them yet (the caller's
    // promise), so writing zeros is what initialises them.
    unsafe {
        zero(&raw mut _sbss, &raw mut _ebss);
        zero(&raw mut _spsram, &raw mut _epsram);
    }
}

/// Any other exception: a fault. Reports it and stops with a failure status.
extern "C" fn trap() -> ! {
    let _ = fmt::Write::write_str(&mut Semihost, "stgt-m7: fault exception\n");
    exit(1)
}

/// One semihosting call (Arm semihosting 2.0: `bkpt 0xAB` on M-profile, operation in r0,
/// parameter in r1).
///
/// # Safety
/// `arg` must be what operation `op` expects.
unsafe fn semihost(op: u32, arg: usize) -> u32 {
    let ret;
    // SAFETY: the debugger (QEMU) handles the breakpoint and reads only what `op` defines; the
    // caller vouches for `arg`.
    unsafe {
        asm!("bkpt 0xAB", inout("r0") op => ret, in("r1") arg, options(nostack));
    }
    ret
}

const SYS_WRITE0: u32 = 0x04;
const SYS_EXIT: u32 = 0x18;
/// `ADP_Stopped_ApplicationExit`: QEMU exits with status 0; any other reason is status 1.
const APPLICATION_EXIT: usize = 0x2_0026;
const RUNTIME_ERROR: usize = 0x2_0023;

/// Stops the machine: status 0 as success, anything else as failure.
pub fn exit(status: i32) -> ! {
    let reason = if status == 0 {
        APPLICATION_EXIT
    } else {
        RUNTIME_ERROR
    };
    loop {
        // SAFETY: SYS_EXIT on 32-bit Arm takes the reason code itself in r1.
        unsafe { semihost(SYS_EXIT, reason) };
    }
}

/// The host's console through semihosting, for `write!`.
#[derive(Debug, Clone, Copy)]
pub struct Semihost;

impl fmt::Write for Semihost {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        // SYS_WRITE0 prints a NUL-terminated string: send it in chunks with a terminator.
        let mut buf = [0u8; 129];
        for chunk in s.as_bytes().chunks(buf.len() - 1) {
            let Some(head) = buf.get_mut(..chunk.len()) else {
                return Err(fmt::Error);
            };
            head.copy_from_slice(chunk);
            if let Some(nul) = buf.get_mut(chunk.len()) {
                *nul = 0;
            }
            // SAFETY: `buf` is NUL-terminated after `chunk` and lives across the call.
            unsafe { semihost(SYS_WRITE0, buf.as_ptr() as usize) };
        }
        Ok(())
    }
}

#[panic_handler]
fn panic(info: &PanicInfo<'_>) -> ! {
    let _ = fmt::Write::write_fmt(&mut Semihost, format_args!("stgt-m7: {info}\n"));
    exit(1)
}

/// SysTick (Armv7-M ARM B3.3): control/status, reload, current value.
const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;
/// The 24-bit counter's period.
pub const PERIOD: u32 = 1 << 24;

/// Starts SysTick free-running from the processor clock, no interrupt.
pub fn systick_start() {
    // SAFETY: the SysTick registers exist on every Armv7-M core; reload first, a write to the
    // current value clears it (and COUNTFLAG), then enable with the processor clock (bit 2).
    unsafe {
        SYST_RVR.write_volatile(PERIOD - 1);
        SYST_CVR.write_volatile(0);
        SYST_CSR.write_volatile(0b101);
    }
}

/// The counter (it counts down).
pub fn systick() -> u32 {
    // SAFETY: a read of the SysTick current value register has no side effect.
    unsafe { SYST_CVR.read_volatile() }
}

/// Ticks from `then` to `now` of the down-counter, modulo its period: exact while the interval
/// is shorter than one period (the caller checks intervals against [`PERIOD`]).
pub fn elapsed(then: u32, now: u32) -> u32 {
    then.wrapping_sub(now) & (PERIOD - 1)
}

/// Runs `n` iterations of a two-instruction loop (`subs`, `bne`): a known instruction count to
/// calibrate the ticks against.
pub fn known_loop(n: u32) {
    if n == 0 {
        return;
    }
    // SAFETY: touches only the scratch register it is given and the flags.
    unsafe {
        asm!(
            "2:",
            "subs {0}, {0}, #1",
            "bne 2b",
            inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}
