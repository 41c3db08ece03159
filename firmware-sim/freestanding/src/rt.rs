//! The runtime a libc would otherwise supply: the process entry point, the two system calls the proof
//! needs (`write`, `exit_group`), a `core::fmt::Write` over a file descriptor, and the panic handler.
//!
//! x86-64 Linux only. Everything unsafe in the binary lives here and in the shared `paint.rs`, each
//! block with its reason.
#![allow(unsafe_code)]

use core::arch::{asm, naked_asm};
use core::fmt;
use core::panic::PanicInfo;

/// Linux x86-64 system call numbers (`arch/x86/entry/syscalls/syscall_64.tbl`).
const SYS_WRITE: usize = 1;
const SYS_EXIT_GROUP: usize = 231;
/// `EINTR`, returned negated by the kernel.
const EINTR: isize = 4;

/// Exit status after a panic (the value Rust's std uses, so scripts read it the same way).
const PANIC_EXIT: i32 = 101;

/// Process entry, named `_start` because `-nostartfiles` (build.rs) leaves the linker's default entry
/// symbol to us.
///
/// The kernel jumps here with `rsp` pointing at `argc` and no return address. The System V ABI wants
/// `rsp` 16-byte aligned at a `call`, so that the callee sees `rsp + 8` aligned; the kernel already
/// aligns it, but masking costs one instruction and does not depend on that. `rbp = 0` ends the frame
/// chain for debuggers. `start_rust` never returns; `ud2` traps if it ever did.
#[unsafe(naked)]
#[unsafe(no_mangle)]
pub extern "C" fn _start() -> ! {
    naked_asm!(
        "xor ebp, ebp",
        "mov rdi, rsp",
        "and rsp, -16",
        "call {start}",
        "ud2",
        start = sym start_rust,
    )
}

/// First Rust code to run. `_stack` points at `argc`, `argv`, `envp`, auxv (unused: the proof takes no input).
extern "C" fn start_rust(_stack: *const usize) -> ! {
    exit(crate::main())
}

/// Ends every thread of the process with `code` (the low 8 bits reach the parent).
pub fn exit(code: i32) -> ! {
    // SAFETY: exit_group(2) takes one integer and does not return, matching `noreturn`; it touches no
    // memory of ours.
    unsafe {
        asm!(
            "syscall",
            in("rax") SYS_EXIT_GROUP,
            in("rdi") code as isize,
            options(noreturn, nostack),
        )
    }
}

/// One `write(2)`: bytes written, or the negated errno.
fn write(fd: usize, bytes: &[u8]) -> isize {
    let ret: isize;
    // SAFETY: write(2) only reads `bytes.len()` bytes at `bytes.as_ptr()`, which the live slice provides.
    // `syscall` clobbers rcx (return address) and r11 (flags), declared as outputs.
    unsafe {
        asm!(
            "syscall",
            inlateout("rax") SYS_WRITE => ret,
            in("rdi") fd,
            in("rsi") bytes.as_ptr(),
            in("rdx") bytes.len(),
            lateout("rcx") _,
            lateout("r11") _,
            options(nostack),
        )
    }
    ret
}

/// An open file descriptor written with `write(2)`, for `write!`.
#[derive(Debug, Clone, Copy)]
pub struct Fd(usize);

impl Fd {
    /// Standard output.
    pub fn stdout() -> Fd {
        Fd(1)
    }
    /// Standard error.
    pub fn stderr() -> Fd {
        Fd(2)
    }
}

impl fmt::Write for Fd {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let mut rest = s.as_bytes();
        // A pipe may take fewer bytes than offered, and a signal may interrupt the call: retry both.
        while !rest.is_empty() {
            let n = write(self.0, rest);
            if n == -EINTR {
                continue;
            }
            if n <= 0 {
                return Err(fmt::Error);
            }
            rest = rest.get(n.unsigned_abs()..).ok_or(fmt::Error)?;
        }
        Ok(())
    }
}

#[panic_handler]
fn panic(info: &PanicInfo<'_>) -> ! {
    // Nothing can be done if stderr is gone; the exit status still says it failed.
    let _ = fmt::Write::write_fmt(
        &mut Fd::stderr(),
        format_args!("stgt-freestanding: {info}\n"),
    );
    exit(PANIC_EXIT)
}

/// The unwinder's personality routine, which the precompiled `core` (built with `panic = "unwind"`)
/// still names in its unwind tables. Without LTO (the dev profile) those tables survive
/// `--gc-sections` and the link fails on the missing symbol. With `panic = "abort"` and no unwinder
/// linked (no `_Unwind_RaiseException` exists in this binary) nothing can ever call it; if something
/// did, stopping the process is the only honest answer.
#[unsafe(no_mangle)]
pub extern "C" fn rust_eh_personality() -> ! {
    exit(PANIC_EXIT)
}
